#include "demand.hpp"
#include "control_loop.hpp"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <thread>

#include "limiter.hpp"
#include "trainer.hpp"

namespace handeye {

namespace {
constexpr std::string_view kLoopSource = "control_loop";  // the loop's own answers
}  // namespace

/// One behaviour's view of the loop: its calls are the loop's services, and
/// what it emits carries its name (no shared "whose call is running" state).
class ControlLoop::SlotHost final : public BehaviourHost {
 public:
  SlotHost(ControlLoop& loop, std::string name) : loop_(loop), name_(std::move(name)) {}
  int find_network(std::string_view name) const override { return loop_.find_network(name); }
  bool network_shape(int network, int& inputs, int& outputs) const override {
    return loop_.network_shape(network, inputs, outputs);
  }
  const StereoModel* stereo_model() const override {
    return loop_.stereo_model_.load(std::memory_order_acquire);
  }
  const PerceptSet& percepts() const noexcept override { return loop_.percepts_; }
  const TouchState& touch() const noexcept override { return loop_.touch_; }
  const ObstacleSet& obstacles() const noexcept override { return loop_.obstacles_; }
  const LearnedMap* map(int network) const noexcept override { return loop_.map(network); }
  bool submit(int network, std::span<const double> x, std::span<const double> y) noexcept override {
    return loop_.submit(network, x, y);
  }
  bool emit(Event& event) noexcept override { return loop_.push_event(name_, event); }
  void cancel_others(const char* why) noexcept override { loop_.cancel_others(why); }
  void gripper(bool close) noexcept override { loop_.gripper(close); }
  bool gripper_closed() const noexcept override { return loop_.gripper_closed(); }
  bool request(const Goal& goal) noexcept override { return loop_.request(goal); }
  bool learned_saccades(const SaccadeMap& map) noexcept override {
    loop_.saccades_out_.write(map);
    return true;
  }

 private:
  ControlLoop& loop_;
  const std::string name_;  // fixed at build: the slot's component name
};

ControlLoop::~ControlLoop() = default;

BehaviourHost& ControlLoop::host(std::size_t slot) noexcept {
  HANDEYE_DEMAND(slot < slots_.size() && slots_[slot]->host != nullptr, "the slot is a behaviour's");
  return *slots_[slot]->host;
}

class ControlLoop::ReadTask final : public RtTask {
 public:
  explicit ReadTask(ControlLoop& l) : loop_(l) {}
  void run(const CycleContext& ctx) noexcept override { loop_.read(ctx); }

 private:
  ControlLoop& loop_;
};

class ControlLoop::GoalTask final : public RtTask {
 public:
  explicit GoalTask(ControlLoop& l) : loop_(l) {}
  void run(const CycleContext& ctx) noexcept override { loop_.arbitrate(ctx); }

 private:
  ControlLoop& loop_;
};

class ControlLoop::BehaviourTask final : public RtTask {
 public:
  BehaviourTask(ControlLoop& l, std::size_t slot) : loop_(l), slot_(slot) {}
  void run(const CycleContext& ctx) noexcept override { loop_.update(slot_, ctx); }

 private:
  ControlLoop& loop_;
  std::size_t slot_;
};

class ControlLoop::WriteTask final : public RtTask {
 public:
  explicit WriteTask(ControlLoop& l) : loop_(l) {}
  void run(const CycleContext& ctx) noexcept override { loop_.write(ctx); }

 private:
  ControlLoop& loop_;
};

Expected<std::unique_ptr<ControlLoop>> ControlLoop::build(
    const std::vector<ManagedComponent*>& hardware,
    const std::vector<ManagedComponent*>& behaviours, const std::vector<NetworkSpec>& networks) {
  std::unique_ptr<ControlLoop> loop(new ControlLoop());
  std::vector<JointInfo> joints;
  for (ManagedComponent* mc : hardware) {
    auto slot = std::make_unique<Slot>();
    slot->mc = mc;
    slot->hw = mc->component() != nullptr ? mc->component()->as_hardware() : nullptr;
    if (slot->hw == nullptr) {
      return Error{"component '" + mc->name() + "' is not a hardware component"};
    }
    slot->first = joints.size();
    if (mc->state() == LifecycleState::inactive || mc->state() == LifecycleState::active) {
      for (const JointInfo& j : slot->hw->joints()) {
        for (const JointInfo& other : joints) {
          if (other.name == j.name) {
            return Error{"joint '" + j.name + "' of component '" + mc->name() +
                         "' is provided twice"};
          }
        }
        if (!(j.max_position >= j.min_position) || !(j.max_velocity > 0)) {
          return Error{"joint '" + j.name + "' of component '" + mc->name() +
                       "' has invalid limits"};
        }
        joints.push_back(j);
      }
    }
    slot->count = joints.size() - slot->first;
    loop->hardware_slots_.push_back(loop->slots_.size());
    loop->slots_.push_back(std::move(slot));
  }
  for (ManagedComponent* mc : behaviours) {
    auto slot = std::make_unique<Slot>();
    slot->mc = mc;
    slot->beh = mc->component() != nullptr ? mc->component()->as_behaviour() : nullptr;
    if (slot->beh == nullptr) {
      return Error{"component '" + mc->name() + "' is not a behaviour component"};
    }
    slot->every = mc->spec().every;
    slot->reflex = slot->beh->reflex();
    slot->host = std::make_unique<SlotHost>(*loop, mc->name());
    loop->behaviour_slots_.push_back(loop->slots_.size());
    loop->slots_.push_back(std::move(slot));
  }
  // Reflexes run after the others, in configuration order among themselves.
  std::stable_partition(loop->behaviour_slots_.begin(), loop->behaviour_slots_.end(),
                        [&](std::size_t s) { return !loop->slots_[s]->reflex; });
  for (const NetworkSpec& n : networks) {
    auto port = std::make_unique<NetworkPort>();
    port->name = n.name;
    port->inputs = n.inputs;
    port->outputs = n.outputs;
    loop->networks_.push_back(std::move(port));
  }
  // Dependencies: each slot lists its direct dependents.
  std::vector<std::string> hardware_names;
  hardware_names.reserve(hardware.size());
  for (ManagedComponent* mc : hardware) hardware_names.push_back(mc->name());
  for (std::size_t i = 0; i < loop->slots_.size(); ++i) {
    for (const std::string& name : dependencies_of(loop->slots_[i]->mc->spec(), hardware_names)) {
      auto n = loop->slot_of(name);
      if (!n) continue;  // vision/learner dependencies are not on the RT path
      if (*n != i) loop->slots_[*n]->dependents.push_back(i);
    }
  }
  loop->cascade_.reserve(loop->slots_.size());
  const std::size_t n = joints.size();
  for (const JointInfo& j : joints) {
    loop->min_.push_back(j.min_position);
    loop->max_.push_back(j.max_position);
    loop->max_velocity_.push_back(j.max_velocity);
  }
  loop->state_.assign(n, JointState{});
  loop->target_.assign(n, 0.0);
  loop->command_.assign(n, 0.0);
  std::optional<std::size_t> pan, tilt;
  for (std::size_t j = 0; j < n; ++j) {
    if (joints[j].role == JointRole::head_pan && !pan) pan = j;
    if (joints[j].role == JointRole::head_tilt && !tilt) tilt = j;
  }
  if (pan || tilt) {
    // A head with one of the two joints reads 0 for the other.
    loop->head_ = std::make_unique<HeadHistory>();
    loop->head_pan_ = pan.value_or(n);
    loop->head_tilt_ = tilt.value_or(n);
  }
  loop->layout_ = std::make_unique<JointLayout>(std::move(joints));
  return loop;
}

void ControlLoop::attach(Executive& executive) {
  tasks_.push_back(std::make_unique<ReadTask>(*this));
  executive.add_task("hardware_read", *tasks_.back(), 1);
  tasks_.push_back(std::make_unique<GoalTask>(*this));
  executive.add_task("goals", *tasks_.back(), 1);
  for (std::size_t s : behaviour_slots_) {
    tasks_.push_back(std::make_unique<BehaviourTask>(*this, s));
    executive.add_task(slots_[s]->mc->name(), *tasks_.back(), slots_[s]->every);
  }
  tasks_.push_back(std::make_unique<WriteTask>(*this));
  executive.add_task("limiter_write", *tasks_.back(), 1);
}

std::optional<std::size_t> ControlLoop::slot_of(const std::string& name) const {
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    if (slots_[i]->mc->name() == name) return i;
  }
  return std::nullopt;
}

Result ControlLoop::rebind(std::size_t slot) {
  Slot& s = *slots_[slot];
  if (s.enabled.load()) return Result::failure("slot is enabled");
  Component* c = s.mc->component();
  if (s.hw != nullptr || (c != nullptr && c->as_hardware() != nullptr)) {
    Hardware* hw = c != nullptr ? c->as_hardware() : nullptr;
    if (hw == nullptr) return Result::failure("'" + s.mc->name() + "' is no longer hardware");
    auto joints = hw->joints();
    if (joints.size() != s.count) {
      return Result::failure("'" + s.mc->name() + "' now provides " +
                             std::to_string(joints.size()) + " joints, was " +
                             std::to_string(s.count));
    }
    for (std::size_t j = 0; j < s.count; ++j) {
      if (joints[j].name != layout_->joints()[s.first + j].name) {
        return Result::failure("'" + s.mc->name() + "' joint " + std::to_string(j) + " is now '" +
                               joints[j].name + "', was '" + layout_->joints()[s.first + j].name +
                               "'");
      }
    }
    s.hw = hw;
  } else {
    Behaviour* b = c != nullptr ? c->as_behaviour() : nullptr;
    if (b == nullptr) return Result::failure("'" + s.mc->name() + "' is no longer a behaviour");
    s.beh = b;
  }
  return Result::success();
}

void ControlLoop::enable(std::size_t slot) noexcept {
  if (Behaviour* b = slots_[slot]->beh) {
    std::uint32_t bits = 0;
    for (int k = 0; k < kGoalKinds; ++k) {
      if (b->accepts(static_cast<GoalKind>(k))) bits |= 1u << k;
    }
    slots_[slot]->accepts.store(bits, std::memory_order_relaxed);
  }
  // The status may point into a plugin since reloaded: cleared before the
  // RT thread sees the slot again.
  slots_[slot]->status = {};  // (`live` and `open` are the RT thread's: it clears them itself)
  slots_[slot]->fault.store(0, std::memory_order_relaxed);
  slots_[slot]->enabled.store(true, std::memory_order_release);
}

void ControlLoop::disable(std::size_t slot) noexcept {
  slots_[slot]->enabled.store(false, std::memory_order_release);
}

std::vector<Fault> ControlLoop::take_faults() {
  std::vector<Fault> out;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    const int f = slots_[i]->fault.exchange(0, std::memory_order_acq_rel);
    if (f != 0) {
      out.push_back({i, static_cast<FaultReason>(f), slots_[i]->cause.load()});
    }
  }
  return out;
}

bool ControlLoop::quiesce(const Executive& executive, std::chrono::milliseconds timeout) const {
  if (!executive.running()) return true;
  // A cycle that started before the disable may still be in flight: wait
  // until two more cycles have completed.
  const std::uint64_t seen = executive.cycles();
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (executive.cycles() < seen + 2) {
    if (!executive.running()) return true;
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return true;
}

std::vector<std::size_t> ControlLoop::dependents_of(std::size_t slot) const {
  std::vector<std::size_t> out;
  std::vector<std::size_t> todo{slot};
  while (!todo.empty()) {
    const std::size_t s = todo.back();
    todo.pop_back();
    for (std::size_t d : slots_[s]->dependents) {
      if (std::find(out.begin(), out.end(), d) == out.end() && d != slot) {
        out.push_back(d);
        todo.push_back(d);
      }
    }
  }
  return out;
}

void ControlLoop::rt_disable(std::size_t slot, FaultReason reason) noexcept {
  // Iterative cascade over the dependency graph, no allocation: cascade_ has
  // capacity for every slot and each slot enters it at most once (it is only
  // pushed while still enabled, and disabled as it is pushed).
  cascade_.clear();
  Slot& first = *slots_[slot];
  end_goal(slot, "it failed");
  first.cause.store(slot, std::memory_order_relaxed);
  first.fault.store(static_cast<int>(reason), std::memory_order_release);
  first.enabled.store(false, std::memory_order_release);
  first.seeded = false;
  cascade_.push_back(slot);
  while (!cascade_.empty()) {
    const std::size_t s = cascade_.back();
    cascade_.pop_back();
    for (std::size_t d : slots_[s]->dependents) {
      Slot& dep = *slots_[d];
      if (!dep.enabled.load(std::memory_order_acquire)) continue;
      end_goal(d, "a component it depends on failed");
      dep.cause.store(slot, std::memory_order_relaxed);
      dep.fault.store(static_cast<int>(FaultReason::dependency), std::memory_order_release);
      dep.enabled.store(false, std::memory_order_release);
      dep.seeded = false;
      cascade_.push_back(d);
    }
  }
}

void ControlLoop::read(const CycleContext& ctx) noexcept {
  for (std::size_t si : hardware_slots_) {
    Slot& s = *slots_[si];
    if (!s.enabled.load(std::memory_order_acquire)) {
      s.seeded = false;
      continue;
    }
    const std::span<JointState> state(state_.data() + s.first, s.count);
    const ReturnType rc = s.hw->read(ctx, state);
    if (rc != ReturnType::ok) {
      rt_disable(si,
                 rc == ReturnType::error ? FaultReason::failed : FaultReason::requested_deactivate);
      continue;
    }
    if (!s.seeded) {
      // First cycle after (re)activation: command where the joints are.
      for (std::size_t j = s.first; j < s.first + s.count; ++j) {
        target_[j] = state_[j].position;
        command_[j] = state_[j].position;
      }
      s.seeded = true;
    }
    if (TouchSensor* t = s.hw->touch_sensor()) touch_ = t->touch();
  }
  if (head_) {
    const std::size_t n = state_.size();
    head_->record(ctx.now_ns, head_pan_ < n ? state_[head_pan_].position : 0.0,
                  head_tilt_ < n ? state_[head_tilt_].position : 0.0);
  }
  // What behaviours see this cycle: the newest percepts, obstacles and snapshots.
  (void)obstacles_in_.try_read(obstacles_);
  if (Latest<PerceptSet>* p = percepts_source_.load(std::memory_order_acquire)) {
    if (p->try_read(percepts_)) percepts_out_.write(percepts_);
  }
  for (auto& n : networks_) {
    Trainer* t = n->trainer.load(std::memory_order_acquire);
    n->current = t != nullptr ? t->channel().acquire() : nullptr;
  }
}

void ControlLoop::arbitrate(const CycleContext& ctx) noexcept {
  last_now_ns_ = ctx.now_ns;
  const bool estop = estop_.load(std::memory_order_acquire);
  if (estop && !estop_seen_) cancel_all("e-stop");
  estop_seen_ = estop;
  const bool blind = blind_.load(std::memory_order_acquire);
  if (blind && !blind_seen_) {
    for (std::size_t si : behaviour_slots_) {
      Slot& s = *slots_[si];
      if (!s.enabled.load(std::memory_order_acquire) || !s.status.busy || !needs_vision(s.goal)) continue;
      s.beh->cancel(blind_why());
      s.status = s.beh->status();
      settle(si, blind_why());
    }
  }
  blind_seen_ = blind;
  // Goals the behaviours handed on last cycle first: their requester has
  // let go of the arm since.
  // (Copied out first: serving one may hand on another, for next cycle.)
  const int handed_on = request_count_;
  const std::array<Goal, kRequests> waiting = requests_;
  request_count_ = 0;
  for (int i = 0; i < handed_on; ++i) serve(waiting[static_cast<std::size_t>(i)], estop);
  Goal g;
  while (goals_.try_pop(g)) serve(g, estop);
  Cancel c;
  while (cancels_.try_pop(c)) cancel_ticket(c);
  // Derived every cycle from what is enabled: a reflex that was disabled
  // while engaged (by the manager, or by a fault) no longer holds the
  // others.
  reflex_engaged_ = reflex_engaged();
}

bool ControlLoop::reflex_engaged() const noexcept {
  for (std::size_t b : behaviour_slots_) {
    const Slot& r = *slots_[b];
    // acquire: the status read below is the one enable() reset, or newer.
    if (r.reflex && r.enabled.load(std::memory_order_acquire) && r.status.busy) return true;
  }
  return false;
}

void ControlLoop::end_goal(std::size_t si, const char* why) noexcept {
  // A behaviour that leaves the RT path with a goal ends it, so that its
  // client hears how it ended (cancel() answers the goal's ticket). On the
  // RT thread, before the slot's release to the manager.
  Slot& s = *slots_[si];
  if (s.beh != nullptr && s.live && s.status.busy) s.beh->cancel(why);
  s.live = false;
  s.status = {};
  settle(si, why, true);
}

void ControlLoop::settle(std::size_t si, const char* why, bool leaving) noexcept {
  Slot& s = *slots_[si];
  if (s.open.empty() || (s.status.busy && !leaving)) return;
  // Copied out first: answering closes them.
  const OpenGoals left = s.open;
  s.open.clear();
  for (std::size_t i = 0; i < left.size(); ++i) {
    Goal g;
    g.kind = left[i].kind;
    g.ticket = left[i].ticket;
    if (why != nullptr) {
      answer(s.mc->name(), g, EventKind::goal_failed, why);
    } else {
      answer(s.mc->name(), g, EventKind::goal_failed, s.mc->name(),
             " ended it without a final answer");
    }
  }
}

void ControlLoop::update(std::size_t si, const CycleContext& ctx) noexcept {
  Slot& s = *slots_[si];
  if (!s.enabled.load(std::memory_order_acquire)) {
    // The first cycle after the manager disabled it (deactivation, a
    // reload): quiesce() waits for this cycle before on_deactivate.
    if (s.live || !s.open.empty()) end_goal(si, "deactivated");
    s.seeded = false;
    return;
  }
  s.live = true;
  if (!s.reflex && reflex_engaged_) {
    // Suspended by a reflex: reseeded from where the joints are when it
    // lets go.
    s.seeded = false;
    return;
  }
  if (!s.seeded) {
    s.beh->reseed(state_);
    s.seeded = true;
  }
  const ReturnType rc = s.beh->update(ctx, state_, target_);
  if (rc != ReturnType::ok) {
    s.status = s.beh->status();  // rt_disable ends its goal, and clears this before the release
    rt_disable(si,
               rc == ReturnType::error ? FaultReason::failed : FaultReason::requested_deactivate);
  } else {
    s.status = s.beh->status();
    settle(si);
  }
}

void ControlLoop::write(const CycleContext& ctx) noexcept {
  const bool estop = estop_.load(std::memory_order_acquire);
  if (estop) {
    // Whatever was asked for before or during the e-stop is cancelled: every
    // joint holds its last command, and stays there after the release until
    // a behaviour asks anew.
    for (std::size_t j = 0; j < target_.size(); ++j) target_[j] = command_[j];
  }
  const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
  LimitCounts clamps;
  for (std::size_t si : hardware_slots_) {
    Slot& s = *slots_[si];
    if (!s.seeded || !s.enabled.load(std::memory_order_acquire)) continue;
    clamps += limit({target_.data() + s.first, s.count}, {min_.data() + s.first, s.count},
                    {max_.data() + s.first, s.count}, {max_velocity_.data() + s.first, s.count},
                    dt, {command_.data() + s.first, s.count});
    const std::span<const double> command(command_.data() + s.first, s.count);
    const ReturnType rc = s.hw->write(ctx, command);
    if (rc != ReturnType::ok) {
      rt_disable(si,
                 rc == ReturnType::error ? FaultReason::failed : FaultReason::requested_deactivate);
    }
  }
  if (clamps.position != 0) position_clamps_.fetch_add(clamps.position, std::memory_order_relaxed);
  if (clamps.velocity != 0) velocity_clamps_.fetch_add(clamps.velocity, std::memory_order_relaxed);
  // The joint states for whoever reads them (the DDS bridge): a copy into a
  // triple buffer, never waiting.
  JointSnapshot& snap = snapshot_;
  snap.cycle = ctx.cycle;
  snap.stamp_ns = ctx.now_ns;
  snap.count =
      static_cast<std::uint32_t>(std::min<std::size_t>(state_.size(), JointSnapshot::kMax));
  for (std::size_t j = 0; j < snap.count; ++j) {
    snap.position[j] = state_[j].position;
    snap.velocity[j] = state_[j].velocity;
    snap.command[j] = command_[j];
  }
  snap.estopped = estop;
  joints_.write(snap);
  if (ctx.cycle % 10 == 0) report(ctx);
}

// ---- What the behaviours' hosts serve ----------------------------------------

void ControlLoop::set_network(const std::string& name, Trainer* trainer) noexcept {
  for (auto& n : networks_) {
    if (n->name == name) n->trainer.store(trainer, std::memory_order_release);
  }
}

int ControlLoop::find_network(std::string_view name) const {
  for (std::size_t i = 0; i < networks_.size(); ++i) {
    if (networks_[i]->name == name) return static_cast<int>(i);
  }
  return -1;
}

bool ControlLoop::network_shape(int network, int& inputs, int& outputs) const {
  if (network < 0 || static_cast<std::size_t>(network) >= networks_.size()) return false;
  const NetworkPort& n = *networks_[static_cast<std::size_t>(network)];
  if (n.inputs < 0 || n.outputs < 0) return false;
  inputs = n.inputs;
  outputs = n.outputs;
  return true;
}

const LearnedMap* ControlLoop::map(int network) const noexcept {
  if (network < 0 || static_cast<std::size_t>(network) >= networks_.size()) return nullptr;
  return networks_[static_cast<std::size_t>(network)]->current;
}

bool ControlLoop::submit(int network, std::span<const double> x,
                         std::span<const double> y) noexcept {
  if (network < 0 || static_cast<std::size_t>(network) >= networks_.size()) return false;
  Trainer* t = networks_[static_cast<std::size_t>(network)]->trainer.load(std::memory_order_acquire);
  if (t == nullptr || x.size() != static_cast<std::size_t>(t->inputs()) ||
      y.size() != static_cast<std::size_t>(t->outputs())) {
    return false;
  }
  return t->submit(x.data(), y.data());
}

bool ControlLoop::push_event(std::string_view source, Event& event) noexcept {
  const std::size_t n = std::min(source.size(), sizeof event.source - 1);
  if (n != 0) std::memcpy(event.source, source.data(), n);
  event.source[n] = '\0';
  if (event.stamp_ns == 0) event.stamp_ns = last_now_ns_;
  if (!events_.try_push(event)) {
    events_lost_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  // A final answer that went closes its goal; one lost to a full queue
  // leaves it open, to be answered again when its behaviour is idle.
  if ((event.kind == EventKind::goal_done || event.kind == EventKind::goal_failed ||
       event.kind == EventKind::goal_rejected) &&
      OpenGoals::has_client(event.ticket)) {
    for (std::size_t si : behaviour_slots_) (void)slots_[si]->open.close(event.ticket);
    last_final_ = event.ticket;
  }
  return true;
}

void ControlLoop::gripper(bool close) noexcept {
  for (std::size_t si : hardware_slots_) {
    Slot& s = *slots_[si];
    if (!s.enabled.load(std::memory_order_acquire)) continue;
    if (Gripper* g = s.hw->gripper()) g->command_gripper(close);
  }
}

bool ControlLoop::gripper_closed() const noexcept {
  for (std::size_t si : hardware_slots_) {
    Slot& s = *slots_[si];
    if (!s.enabled.load(std::memory_order_acquire)) continue;
    if (Gripper* g = s.hw->gripper()) return g->gripper_closed();
  }
  return false;
}

bool ControlLoop::request(const Goal& goal) noexcept {
  if (request_count_ >= kRequests) return false;
  requests_[static_cast<std::size_t>(request_count_++)] = goal;
  // The goal's answers are now the taker's to give: its ticket goes with it.
  for (std::size_t si : behaviour_slots_) (void)slots_[si]->open.close(goal.ticket);
  return true;
}

bool ControlLoop::handed_on(const GoalTicket& ticket) const noexcept {
  for (int i = 0; i < request_count_; ++i) {
    if (OpenGoals::same(requests_[static_cast<std::size_t>(i)].ticket, ticket)) return true;
  }
  return false;
}

bool ControlLoop::push_goal(const Goal& goal) noexcept {
  const std::lock_guard<std::mutex> lock(goal_push_mutex_);
  return goals_.try_push(goal);
}

bool ControlLoop::handles(GoalKind kind) const noexcept {
  if (kind == GoalKind::stop) return true;
  for (std::size_t si : behaviour_slots_) {
    const Slot& s = *slots_[si];
    if (s.enabled.load(std::memory_order_acquire) &&
        (s.accepts.load(std::memory_order_relaxed) & (1u << static_cast<int>(kind))) != 0) {
      return true;
    }
  }
  return false;
}

void ControlLoop::answer(std::string_view source, const Goal& goal, EventKind kind,
                         std::string_view text, std::string_view more, std::string_view more2,
                         std::string_view more3) noexcept {
  Event e;
  e.kind = kind;
  e.ticket = goal.ticket;
  e.set_text(goal_name(goal.kind));
  e.add_text(": ");
  e.add_text(text);
  e.add_text(more);
  e.add_text(more2);
  e.add_text(more3);
  (void)push_event(source, e);
}

void ControlLoop::cancel_others(const char* why) noexcept {
  for (std::size_t si : behaviour_slots_) {
    Slot& s = *slots_[si];
    if (s.reflex || !s.enabled.load(std::memory_order_acquire) || !s.status.busy) continue;
    s.beh->cancel(why);
    s.status = s.beh->status();
    settle(si, why);
  }
}

bool needs_vision(GoalKind kind) noexcept {
  switch (kind) {
    case GoalKind::reach_object:
    case GoalKind::babble:
    case GoalKind::explore:
    case GoalKind::confirm:
    case GoalKind::track:
    case GoalKind::calibrate_saccades: return true;
    default: return false;
  }
}

void ControlLoop::set_blind(const char* why) noexcept {
  if (why == nullptr) {
    blind_.store(false, std::memory_order_release);
    return;
  }
  if (blind_.load(std::memory_order_acquire)) return;  // the first reason stands until it sees again
  // Into the buffer the RT thread is not reading (it may still read the
  // other, of the last time, this cycle).
  const int next = 1 - blind_buffer_.load(std::memory_order_relaxed);
  std::snprintf(blind_why_[next], sizeof blind_why_[next], "the eye is blind: %s", why);
  blind_buffer_.store(next, std::memory_order_relaxed);
  blind_.store(true, std::memory_order_release);
}

void ControlLoop::cancel_all(const char* why) noexcept {
  for (std::size_t si : behaviour_slots_) {
    Slot& s = *slots_[si];
    if (!s.enabled.load(std::memory_order_acquire) || !s.status.busy) continue;
    s.beh->cancel(why);
    s.status = s.beh->status();
    settle(si, why);
  }
  reflex_engaged_ = false;
}

void ControlLoop::serve(const Goal& g, bool estop) noexcept {
  if (estop) {
    answer(kLoopSource, g, EventKind::goal_rejected, "the e-stop is on (estop release ends it)");
    return;
  }
  if (g.kind == GoalKind::stop) {
    // The reply names what it stopped (fixed buffer: no allocation).
    char stopped[64] = {};
    std::size_t len = 0;
    for (std::size_t si : behaviour_slots_) {
      const Slot& s = *slots_[si];
      if (!s.enabled.load(std::memory_order_acquire) || !s.status.busy) continue;
      const std::string& name = s.mc->name();
      const std::size_t sep = len > 0 ? 2 : 0;
      if (len + sep + name.size() >= sizeof stopped) break;
      if (sep != 0) {
        stopped[len++] = ',';
        stopped[len++] = ' ';
      }
      for (const char c : name) stopped[len++] = c;
      stopped[len] = '\0';
    }
    cancel_all(kStoppedReason);
    answer(kLoopSource, g, EventKind::goal_done, len == 0 ? "nothing was running" : "stopped ", stopped);
    return;
  }
  if (blind_seen_ && needs_vision(g.kind)) {
    answer(kLoopSource, g, EventKind::goal_rejected, blind_why());
    return;
  }
  const std::uint32_t bit = 1u << static_cast<int>(g.kind);
  std::size_t taker = slots_.size(), owner = slots_.size();
  for (std::size_t si : behaviour_slots_) {
    const Slot& s = *slots_[si];
    if (!s.enabled.load(std::memory_order_acquire)) continue;
    if (taker == slots_.size() && (s.accepts.load(std::memory_order_relaxed) & bit) != 0) {
      taker = si;
    }
  }
  for (std::size_t si : behaviour_slots_) {
    const Slot& s = *slots_[si];
    if (s.enabled.load(std::memory_order_acquire) && s.status.busy && si != taker) owner = si;
  }
  if (taker == slots_.size()) {
    answer(kLoopSource, g, EventKind::goal_rejected, "no active behaviour takes it");
  } else if (owner != slots_.size()) {
    const Slot& o = *slots_[owner];
    answer(kLoopSource, g, EventKind::goal_rejected, o.mc->name(),
           o.reflex ? " is engaged (" : " owns the arm (",
           o.status.phase != nullptr ? o.status.phase : "", ")");
  } else {
    Slot& t = *slots_[taker];
    last_final_ = GoalTicket{};
    if (const char* why = t.beh->on_goal(g)) {
      answer(t.mc->name(), g, EventKind::goal_rejected, why);
    } else {
      t.status = t.beh->status();
      t.goal = g.kind;
      answer(t.mc->name(), g, EventKind::goal_accepted, "accepted by ", t.mc->name());
      // Open until its final answer, unless it was handed on at once (a
      // confirm, as a reach: the taker answers it).
      OpenGoals::Entry evicted;
      const bool answered = OpenGoals::same(last_final_, g.ticket);  // within on_goal
      if (!answered && !handed_on(g.ticket) && t.open.add(g, evicted)) {
        Goal old;
        old.kind = evicted.kind;
        old.ticket = evicted.ticket;
        answer(t.mc->name(), old, EventKind::goal_failed, t.mc->name(),
               " holds too many goals open; the oldest is ended");
      }
      settle(taker);
    }
  }
}

void ControlLoop::cancel_ticket(const Cancel& c) noexcept {
  for (std::size_t si : behaviour_slots_) {
    Slot& s = *slots_[si];
    if (!s.enabled.load(std::memory_order_acquire) || !s.status.busy || !s.open.contains(c.ticket)) continue;
    s.beh->cancel(c.why);
    s.status = s.beh->status();
    settle(si, c.why);
  }
  // A goal handed on and not served yet goes too.
  int kept = 0;
  for (int i = 0; i < request_count_; ++i) {
    const Goal& r = requests_[static_cast<std::size_t>(i)];
    if (OpenGoals::same(r.ticket, c.ticket)) {
      answer(kLoopSource, r, EventKind::goal_failed, c.why);
    } else {
      requests_[static_cast<std::size_t>(kept++)] = r;
    }
  }
  request_count_ = kept;
}

void ControlLoop::report(const CycleContext& ctx) noexcept {
  BehaviourReport& r = report_scratch_;
  const bool engaged = reflex_engaged();  // as the next cycle will see it
  r.cycle = ctx.cycle;
  r.count = 0;
  for (std::size_t si : behaviour_slots_) {
    if (r.count >= BehaviourReport::kMax) break;
    const Slot& s = *slots_[si];
    BehaviourReport::Entry& e = r.entries[r.count++];
    const std::string& name = s.mc->name();
    const std::size_t n = std::min(name.size(), sizeof e.name - 1);
    std::memcpy(e.name, name.data(), n);
    e.name[n] = '\0';
    // acquire: pairs with enable()'s release, after which the status is the
    // RT thread's.
    e.enabled = s.enabled.load(std::memory_order_acquire);
    e.busy = e.enabled && s.status.busy;
    e.reflex = s.reflex;
    e.suspended = e.enabled && !s.reflex && engaged;
    e.progress = e.enabled ? s.status.progress : 0.0;  // a disabled slot's status is the manager's
    const char* phase = e.enabled ? (s.status.phase != nullptr ? s.status.phase : "") : "inactive";
    std::strncpy(e.phase, phase, sizeof e.phase - 1);
    e.phase[sizeof e.phase - 1] = '\0';
  }
  report_.write(r);
}

}  // namespace handeye
