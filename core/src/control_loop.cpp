#include "control_loop.hpp"

#include <algorithm>
#include <thread>

namespace handeye {

class ControlLoop::ReadTask final : public RtTask {
 public:
  explicit ReadTask(ControlLoop& l) : loop_(l) {}
  void run(const CycleContext& ctx) noexcept override { loop_.read(ctx); }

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
    const std::vector<ManagedComponent*>& behaviours) {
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
    loop->behaviour_slots_.push_back(loop->slots_.size());
    loop->slots_.push_back(std::move(slot));
  }
  // Dependencies: each slot lists its direct dependents.
  for (std::size_t i = 0; i < loop->slots_.size(); ++i) {
    const ComponentSpec& spec = loop->slots_[i]->mc->spec();
    std::vector<std::size_t> needs;
    if (spec.depends_on_given) {
      for (const std::string& name : spec.depends_on) {
        auto s = loop->slot_of(name);
        if (!s) continue;  // vision/learner dependencies are not on the RT path
        needs.push_back(*s);
      }
    } else if (loop->slots_[i]->beh != nullptr) {
      needs = loop->hardware_slots_;
    }
    for (std::size_t n : needs) {
      if (n != i) loop->slots_[n]->dependents.push_back(i);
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
  loop->layout_ = std::make_unique<JointLayout>(std::move(joints));
  return loop;
}

void ControlLoop::attach(Executive& executive) {
  tasks_.push_back(std::make_unique<ReadTask>(*this));
  executive.add_task("hardware_read", *tasks_.back(), 1);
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
  }
}

void ControlLoop::update(std::size_t si, const CycleContext& ctx) noexcept {
  Slot& s = *slots_[si];
  if (!s.enabled.load(std::memory_order_acquire)) {
    s.seeded = false;
    return;
  }
  if (!s.seeded) {
    s.beh->reseed(state_);
    s.seeded = true;
  }
  const ReturnType rc = s.beh->update(ctx, state_, target_);
  if (rc != ReturnType::ok) {
    rt_disable(si,
               rc == ReturnType::error ? FaultReason::failed : FaultReason::requested_deactivate);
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
  std::uint64_t pos_clamps = 0, vel_clamps = 0;
  for (std::size_t si : hardware_slots_) {
    Slot& s = *slots_[si];
    if (!s.seeded || !s.enabled.load(std::memory_order_acquire)) continue;
    for (std::size_t j = s.first; j < s.first + s.count; ++j) {
      double t = estop ? command_[j] : target_[j];
      if (!(t == t)) t = command_[j];  // NaN from a behaviour: hold
      const double clamped = std::clamp(t, min_[j], max_[j]);
      if (clamped != t) ++pos_clamps;
      const double step = max_velocity_[j] * dt;
      const double limited = std::clamp(clamped, command_[j] - step, command_[j] + step);
      if (limited != clamped) ++vel_clamps;
      command_[j] = limited;
    }
    const std::span<const double> command(command_.data() + s.first, s.count);
    const ReturnType rc = s.hw->write(ctx, command);
    if (rc != ReturnType::ok) {
      rt_disable(si,
                 rc == ReturnType::error ? FaultReason::failed : FaultReason::requested_deactivate);
    }
  }
  if (pos_clamps != 0) position_clamps_.fetch_add(pos_clamps, std::memory_order_relaxed);
  if (vel_clamps != 0) velocity_clamps_.fetch_add(vel_clamps, std::memory_order_relaxed);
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
}

}  // namespace handeye
