#include "control_loop.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <cstdio>
#include <string>
#include <vector>
#include <limits>

namespace handeye {
namespace {

class FakeClock final : public Clock {
 public:
  std::int64_t now_ns() noexcept override { return t; }
  void sleep_until(std::int64_t d) noexcept override { t = std::max(t, d); }
  std::int64_t t = 0;
};

// Two joints, limits [-1, 1], 10 rad/s; records every write.
class FakeArm final : public Hardware {
 public:
  explicit FakeArm(std::string prefix) {
    joints_ = {{prefix + "0", -1.0, 1.0, 10.0}, {prefix + "1", -1.0, 1.0, 10.0}};
  }
  Result on_configure(Params&) override { return Result::success(); }
  std::span<const JointInfo> joints() const noexcept override { return joints_; }
  ReturnType read(const CycleContext&, std::span<JointState> s) noexcept override {
    ++reads;
    if (fail_read_at == reads) return ReturnType::error;
    for (std::size_t i = 0; i < s.size(); ++i) s[i].position = position[i];
    return ReturnType::ok;
  }
  ReturnType write(const CycleContext& ctx, std::span<const double> t) noexcept override {
    for (std::size_t i = 0; i < t.size(); ++i) position[i] = t[i];
    writes.push_back({ctx.cycle, t[0], t[1]});
    return ReturnType::ok;
  }
  struct Write {
    std::uint64_t cycle;
    double j0, j1;
  };
  std::vector<Write> writes;
  double position[2] = {0.3, -0.2};
  int reads = 0;
  int fail_read_at = -1;

 private:
  std::vector<JointInfo> joints_;
};

// Asks every joint for `goal` (NaN: leave the targets alone).
class Aim final : public Behaviour {
 public:
  Result on_configure(Params&) override { return Result::success(); }
  Result bind(const JointLayout& l) override {
    n = l.size();
    return Result::success();
  }
  void reseed(std::span<const JointState> m) noexcept override {
    ++reseeds;
    seeded_from = m[0].position;
  }
  ReturnType update(const CycleContext& ctx, std::span<const JointState>,
                    std::span<double> target) noexcept override {
    ++updates;
    last_cycle = ctx.cycle;
    if (!std::isnan(goal)) {
      for (double& t : target) t = goal;
    }
    if (cancel_others_next && host != nullptr) {
      cancel_others_next = false;
      host->cancel_others("a reflex");
    }
    if (hand_on_next && host != nullptr) {
      hand_on_next = false;
      handed_on = host->request(hand_on);
      busy = false;
    }
    if (fail_at == updates) return ReturnType::error;
    return ReturnType::ok;
  }
  // Goals: takes the kinds in `takes`, is busy from a goal until `busy` is
  // cleared, and can hand a goal on from its next update.
  Result attach(BehaviourHost& h) override {
    host = &h;
    return Result::success();
  }
  bool accepts(GoalKind k) const noexcept override {
    return (takes & (1u << static_cast<int>(k))) != 0;
  }
  const char* on_goal(const handeye::Goal& g) noexcept override {
    if (refuse != nullptr) return refuse;
    got.push_back(g);
    ticket = g.ticket;
    busy = true;
    return nullptr;
  }
  void cancel(const char* why) noexcept override {
    cancelled = why;
    busy = false;
    if (emit_on_cancel && host != nullptr) {
      Event e;
      e.kind = EventKind::goal_failed;
      e.ticket = ticket;
      e.set_text(why);
      (void)host->emit(e);
    }
  }
  BehaviourStatus status() const noexcept override { return {busy, "working", 0.5}; }
  bool reflex() const noexcept override { return is_reflex; }
  bool is_reflex = false;  // read at build
  BehaviourHost* host = nullptr;
  std::uint32_t takes = 0;
  bool busy = false, hand_on_next = false, handed_on = false;
  bool cancel_others_next = false, emit_on_cancel = false;
  const char* refuse = nullptr;
  std::string cancelled;
  std::vector<handeye::Goal> got;
  handeye::Goal hand_on;
  GoalTicket ticket;  // the last goal's
  std::size_t n = 0;
  double goal = std::numeric_limits<double>::quiet_NaN();
  int reseeds = 0, updates = 0, fail_at = -1;
  std::uint64_t last_cycle = 0;
  double seeded_from = 0;
};

struct Rig {
  FakeClock clock;
  Executive exec{1'000'000, clock};
  std::shared_ptr<FakeArm> arm = std::make_shared<FakeArm>("a");
  std::shared_ptr<FakeArm> head = std::make_shared<FakeArm>("h");
  std::shared_ptr<Aim> goal = std::make_shared<Aim>();
  std::shared_ptr<Aim> head_goal = std::make_shared<Aim>();
  std::vector<std::unique_ptr<ManagedComponent>> mcs;
  std::unique_ptr<ControlLoop> loop;

  ManagedComponent* add(const std::string& name, ComponentPtr c, PluginKind kind,
                        std::vector<std::string> deps = {}, bool deps_given = false,
                        std::uint32_t every = 1) {
    ComponentSpec s;
    s.name = name;
    s.kind = kind;
    s.every = every;
    s.depends_on = std::move(deps);
    s.depends_on_given = deps_given;
    mcs.push_back(std::make_unique<ManagedComponent>(s, std::move(c), std::chrono::seconds(5)));
    return mcs.back().get();
  }

  explicit Rig(std::uint32_t goal_every = 1, bool head_goal_reflex = false) {
    head_goal->is_reflex = head_goal_reflex;
    auto* a = add("arm", arm, PluginKind::hardware);
    auto* h = add("head", head, PluginKind::hardware);
    auto* g = add("goal", goal, PluginKind::behaviour, {}, false, goal_every);
    auto* hg = add("head_goal", head_goal, PluginKind::behaviour, {"head"}, true);
    EXPECT_TRUE(a->configure().ok());
    EXPECT_TRUE(h->configure().ok());
    auto built = ControlLoop::build({a, h}, {g, hg});
    EXPECT_TRUE(built.ok());
    loop = std::move(built.value());
    g->set_layout(&loop->layout());
    hg->set_layout(&loop->layout());
    g->set_host(&loop->host(*loop->slot_of("goal")));
    hg->set_host(&loop->host(*loop->slot_of("head_goal")));
    EXPECT_TRUE(g->configure().ok());
    EXPECT_TRUE(hg->configure().ok());
    loop->attach(exec);
  }
  void activate(const std::string& name) {
    auto slot = loop->slot_of(name);
    ASSERT_TRUE(slot.has_value());
    ASSERT_TRUE(loop->slot_component(*slot).activate().ok());
    loop->enable(*slot);
  }
  void activate_all() {
    for (const char* n : {"arm", "head", "goal", "head_goal"}) activate(n);
  }
};

TEST(ControlLoop, LayoutConcatenatesHardwareJoints) {
  Rig r;
  ASSERT_EQ(r.loop->layout().size(), 4u);
  EXPECT_EQ(r.loop->layout().joints()[2].name, "h0");
  EXPECT_EQ(r.loop->layout().index_of("a1"), 1u);
  EXPECT_FALSE(r.loop->layout().index_of("x").has_value());
}

TEST(ControlLoop, NothingReachesHardwareUnlessActive) {
  Rig r;
  r.exec.run_cycles(5);
  EXPECT_EQ(r.arm->reads, 0);
  EXPECT_TRUE(r.arm->writes.empty());
  r.activate("arm");
  r.exec.run_cycles(1);
  EXPECT_EQ(r.arm->writes.size(), 1u);
  EXPECT_TRUE(r.head->writes.empty());
}

TEST(ControlLoop, FirstCommandIsTheMeasuredPosition) {
  Rig r;
  r.activate("arm");
  r.exec.run_cycles(1);
  ASSERT_EQ(r.arm->writes.size(), 1u);
  EXPECT_DOUBLE_EQ(r.arm->writes[0].j0, 0.3);
  EXPECT_DOUBLE_EQ(r.arm->writes[0].j1, -0.2);
}

TEST(ControlLoop, ReactivationReseedsFromMeasuredStateWithoutAJump) {
  Rig r;
  r.activate_all();
  r.goal->goal = 0.5;
  r.exec.run_cycles(100);
  EXPECT_DOUBLE_EQ(r.arm->position[0], 0.5);
  // Deactivate the arm; while it is off, the joint is moved by hand.
  auto slot = *r.loop->slot_of("arm");
  r.loop->disable(slot);
  ASSERT_TRUE(r.loop->slot_component(slot).deactivate().ok());
  r.exec.run_cycles(3);
  r.arm->position[0] = -0.4;
  r.arm->position[1] = 0.1;
  r.goal->goal = std::numeric_limits<double>::quiet_NaN();  // the behaviour asks nothing
  const std::size_t before = r.arm->writes.size();
  r.activate("arm");
  r.exec.run_cycles(1);
  ASSERT_EQ(r.arm->writes.size(), before + 1);
  EXPECT_DOUBLE_EQ(r.arm->writes.back().j0, -0.4) << "the old target (0.5) must not come back";
  EXPECT_DOUBLE_EQ(r.arm->writes.back().j1, 0.1);
}

TEST(ControlLoop, BehaviourIsReseededOnEveryActivation) {
  Rig r;
  r.activate_all();
  r.exec.run_cycles(2);
  EXPECT_EQ(r.goal->reseeds, 1);
  EXPECT_DOUBLE_EQ(r.goal->seeded_from, 0.3);
  auto slot = *r.loop->slot_of("goal");
  r.loop->disable(slot);
  r.exec.run_cycles(2);
  r.loop->enable(slot);
  r.exec.run_cycles(2);
  EXPECT_EQ(r.goal->reseeds, 2);
}

TEST(ControlLoop, FailureDisablesComponentAndDependentsInTheSameCycle) {
  Rig r;
  r.activate_all();
  r.exec.run_cycles(10);
  const int goal_updates = r.goal->updates;
  const std::size_t arm_writes = r.arm->writes.size();
  r.arm->fail_read_at = r.arm->reads + 1;
  r.exec.run_cycles(1);  // the failing cycle
  EXPECT_EQ(r.goal->updates, goal_updates) << "a dependent must not run in the failing cycle";
  EXPECT_EQ(r.arm->writes.size(), arm_writes) << "no write to a failed device";
  EXPECT_FALSE(r.loop->enabled(*r.loop->slot_of("arm")));
  EXPECT_FALSE(r.loop->enabled(*r.loop->slot_of("goal")));
  EXPECT_TRUE(r.loop->enabled(*r.loop->slot_of("head"))) << "the head does not depend on the arm";
  EXPECT_TRUE(r.loop->enabled(*r.loop->slot_of("head_goal")))
      << "head_goal depends only on the head";
  const auto faults = r.loop->take_faults();
  ASSERT_EQ(faults.size(), 2u);
  EXPECT_EQ(faults[0].slot, *r.loop->slot_of("arm"));
  EXPECT_EQ(faults[0].reason, FaultReason::failed);
  EXPECT_EQ(faults[1].slot, *r.loop->slot_of("goal"));
  EXPECT_EQ(faults[1].reason, FaultReason::dependency);
  EXPECT_EQ(faults[1].cause, *r.loop->slot_of("arm"));
  EXPECT_TRUE(r.loop->take_faults().empty());
  const std::size_t head_writes = r.head->writes.size();
  r.exec.run_cycles(5);
  EXPECT_EQ(r.arm->writes.size(), arm_writes);
  EXPECT_EQ(r.head->writes.size(), head_writes + 5);
}

TEST(ControlLoop, BehaviourFailureStopsOnlyIt) {
  Rig r;
  r.activate_all();
  r.goal->fail_at = 3;
  r.exec.run_cycles(5);
  EXPECT_FALSE(r.loop->enabled(*r.loop->slot_of("goal")));
  EXPECT_TRUE(r.loop->enabled(*r.loop->slot_of("arm")));
  EXPECT_EQ(r.goal->updates, 3);
  const auto faults = r.loop->take_faults();
  ASSERT_EQ(faults.size(), 1u);
  EXPECT_EQ(faults[0].reason, FaultReason::failed);
}

TEST(ControlLoop, LimiterHoldsPositionAndVelocityLimits) {
  Rig r;
  r.activate_all();
  r.goal->goal = 5.0;  // beyond the +1 limit
  r.exec.run_cycles(1);
  // 10 rad/s at 1 ms: at most 0.01 rad per cycle from 0.3.
  EXPECT_NEAR(r.arm->writes.back().j0, 0.31, 1e-12);
  r.exec.run_cycles(200);
  EXPECT_DOUBLE_EQ(r.arm->writes.back().j0, 1.0);
  EXPECT_GT(r.loop->position_clamps(), 0u);
  EXPECT_GT(r.loop->velocity_clamps(), 0u);
  for (const auto& w : r.arm->writes) {
    EXPECT_LE(w.j0, 1.0);
    EXPECT_GE(w.j1, -1.0);
  }
}

TEST(ControlLoop, NanTargetHoldsTheLastCommand) {
  // A behaviour that writes NaN into the targets.
  class NanWriter final : public Behaviour {
   public:
    Result on_configure(Params&) override { return Result::success(); }
    Result bind(const JointLayout&) override { return Result::success(); }
    void reseed(std::span<const JointState>) noexcept override {}
    ReturnType update(const CycleContext&, std::span<const JointState>,
                      std::span<double> t) noexcept override {
      t[0] = std::nan("");
      return ReturnType::ok;
    }
  };
  FakeClock clock;
  Executive exec(1'000'000, clock);
  auto arm = std::make_shared<FakeArm>("a");
  ComponentSpec hs, bs;
  hs.name = "arm";
  bs.name = "nan";
  bs.kind = PluginKind::behaviour;
  ManagedComponent ha(hs, arm, std::chrono::seconds(1));
  ManagedComponent nb(bs, std::make_shared<NanWriter>(), std::chrono::seconds(1));
  ASSERT_TRUE(ha.configure().ok());
  auto built = ControlLoop::build({&ha}, {&nb});
  ASSERT_TRUE(built.ok());
  auto& loop = *built.value();
  nb.set_layout(&loop.layout());
  ASSERT_TRUE(nb.configure().ok());
  loop.attach(exec);
  loop.enable(0);
  loop.enable(1);
  exec.run_cycles(3);
  ASSERT_EQ(arm->writes.size(), 3u);
  EXPECT_DOUBLE_EQ(arm->writes.back().j0, 0.3) << "a NaN target holds the last command";
}

TEST(ControlLoop, EstopHoldsAndCancelsTargets) {
  Rig r;
  r.activate_all();
  r.goal->goal = 0.9;
  r.exec.run_cycles(10);
  const double held = r.arm->writes.back().j0;
  r.loop->estop(true);
  r.exec.run_cycles(20);
  EXPECT_DOUBLE_EQ(r.arm->writes.back().j0, held) << "nothing moves while e-stopped";
  r.goal->goal = std::nan("");
  r.loop->estop(false);
  r.exec.run_cycles(5);
  EXPECT_DOUBLE_EQ(r.arm->writes.back().j0, held)
      << "the target from before the e-stop is cancelled, not resumed";
}

TEST(ControlLoop, AReflexDisabledWhileEngagedNoLongerSuspendsTheOthers) {
  Rig r(1, /*head_goal_reflex=*/true);
  r.activate_all();
  r.exec.run_cycles(3);
  const int before = r.goal->updates;
  EXPECT_EQ(before, 3);
  r.head_goal->busy = true;  // the reflex engages (stop_to_fixate on a touch)
  r.exec.run_cycles(10);     // the report is written every 10 cycles
  EXPECT_LE(r.goal->updates, before + 1) << "suspended while the reflex is engaged";
  const int suspended_at = r.goal->updates;
  BehaviourReport report;
  ASSERT_TRUE(r.loop->behaviour_report().try_read(report));
  ASSERT_EQ(report.count, 2u);
  EXPECT_TRUE(report.entries[0].suspended);
  // The manager switches the reflex off while it is engaged (its hardware
  // failed, or a reload): the others run again from the next cycle.
  r.loop->disable(*r.loop->slot_of("head_goal"));
  r.exec.run_cycles(10);
  EXPECT_EQ(r.goal->updates, suspended_at + 10);
  EXPECT_GE(r.goal->reseeds, 2) << "reseeded from the measured state when it resumes";
  ASSERT_TRUE(r.loop->behaviour_report().try_read(report));
  EXPECT_FALSE(report.entries[0].suspended);
  EXPECT_FALSE(report.entries[1].busy);
}

handeye::Goal make_goal(GoalKind kind, std::uint64_t id) {
  handeye::Goal g;
  g.kind = kind;
  std::snprintf(g.ticket.client, sizeof g.ticket.client, "%s", "client");
  g.ticket.request_id = id;
  return g;
}

std::vector<Event> drain(ControlLoop& loop) {
  std::vector<Event> out;
  Event e;
  while (loop.pop_event(e)) out.push_back(e);
  return out;
}

constexpr std::uint32_t bit(GoalKind k) { return 1u << static_cast<int>(k); }

TEST(ControlLoop, GoalsGoToTheBehaviourThatTakesThemAndConflictsAreRefused) {
  Rig r;
  r.goal->takes = bit(GoalKind::reach);
  r.head_goal->takes = bit(GoalKind::look);
  r.activate_all();
  EXPECT_TRUE(r.loop->handles(GoalKind::reach));
  EXPECT_TRUE(r.loop->handles(GoalKind::stop));
  EXPECT_FALSE(r.loop->handles(GoalKind::grasp));
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 1)));
  r.exec.run_cycles(1);
  auto ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, EventKind::goal_accepted);
  EXPECT_EQ(ev[0].ticket.request_id, 1u);
  EXPECT_STREQ(ev[0].text, "reach: accepted by goal");
  EXPECT_STREQ(ev[0].source, "goal") << "the taker answers";
  ASSERT_EQ(r.goal->got.size(), 1u);

  // While it is busy, a goal for the other behaviour is refused by name.
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::look, 2)));
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::grasp, 3)));
  r.exec.run_cycles(1);
  ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, EventKind::goal_rejected);
  EXPECT_STREQ(ev[0].text, "look: goal owns the arm (working)");
  EXPECT_STREQ(ev[1].text, "grasp: no active behaviour takes it");
  EXPECT_STREQ(ev[1].source, "control_loop") << "no behaviour decided: the loop answers";
  EXPECT_TRUE(r.head_goal->got.empty());

  // stop cancels it; then the other behaviour takes its goal. This
  // behaviour says nothing when cancelled: the loop ends its goal for it,
  // with the reason it was cancelled with.
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::stop, 4)));
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::look, 5)));
  r.exec.run_cycles(1);
  ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 3u);
  EXPECT_EQ(ev[0].kind, EventKind::goal_failed);
  EXPECT_EQ(ev[0].ticket.request_id, 1u);
  EXPECT_STREQ(ev[0].text, "reach: stopped");
  EXPECT_STREQ(ev[0].source, "goal");
  EXPECT_EQ(ev[1].kind, EventKind::goal_done);
  EXPECT_STREQ(ev[1].text, "stop: stopped goal") << "the reply names what it stopped";
  EXPECT_EQ(r.goal->cancelled, "stopped");
  EXPECT_EQ(ev[2].kind, EventKind::goal_accepted);
  EXPECT_STREQ(ev[2].text, "look: accepted by head_goal");
}

TEST(ControlLoop, ABlindEyeEndsAndRefusesTheGoalsThatNeedVisionOnly) {
  Rig r;
  r.goal->takes = bit(GoalKind::track) | bit(GoalKind::reach);
  r.head_goal->takes = bit(GoalKind::look);
  r.activate_all();
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::track, 1)));
  r.exec.run_cycles(1);
  ASSERT_EQ(drain(*r.loop).size(), 1u);
  ASSERT_TRUE(r.goal->busy);
  r.loop->set_blind("eyes: right camera /dev/video1: no frame for 2.0 s (stall_s)");
  r.exec.run_cycles(1);
  EXPECT_FALSE(r.goal->busy) << "tracking needs the eye";
  EXPECT_EQ(r.goal->cancelled, "the eye is blind: eyes: right camera /dev/video1: no frame for 2.0 s (stall_s)");
  // While blind: vision goals are refused with the reason, others go on.
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::track, 2)));
  r.exec.run_cycles(1);
  auto ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, EventKind::goal_failed) << "the loop ends the silent behaviour's goal";
  EXPECT_EQ(ev[0].ticket.request_id, 1u);
  EXPECT_STREQ(ev[0].text, "track: the eye is blind: eyes: right camera /dev/video1: no frame for 2.0 s (stall_s)");
  EXPECT_EQ(ev[1].kind, EventKind::goal_rejected);
  EXPECT_STREQ(ev[1].text, "track: the eye is blind: eyes: right camera /dev/video1: no frame for 2.0 s (stall_s)");
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 3)));
  r.exec.run_cycles(1);
  ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, EventKind::goal_accepted) << "a reach to a given point needs no eye";
  // A reach in progress is not given up when the eye goes blind.
  r.loop->set_blind(nullptr);
  r.exec.run_cycles(1);
  r.loop->set_blind("again");
  r.exec.run_cycles(1);
  EXPECT_TRUE(r.goal->busy);
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::stop, 4)));
  r.exec.run_cycles(1);
  r.loop->set_blind(nullptr);
  r.exec.run_cycles(1);
  drain(*r.loop);
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::track, 5)));
  r.exec.run_cycles(1);
  ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, EventKind::goal_accepted) << "it sees again";
}

TEST(ControlLoop, EachBehavioursEventsCarryItsOwnNameWhoeverCalls) {
  // The reflex cancels the other behaviour from its own update: the event
  // the cancelled one emits is its own, not the caller's.
  Rig r(1, /*head_goal_reflex=*/true);
  r.goal->takes = bit(GoalKind::reach);
  r.goal->emit_on_cancel = true;
  r.activate_all();
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 1)));
  r.exec.run_cycles(1);
  ASSERT_EQ(drain(*r.loop).size(), 1u);
  r.head_goal->cancel_others_next = true;
  r.exec.run_cycles(1);
  auto ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, EventKind::goal_failed);
  EXPECT_STREQ(ev[0].text, "a reflex");
  EXPECT_STREQ(ev[0].source, "goal");
  EXPECT_EQ(r.goal->cancelled, "a reflex");
  // And a behaviour's host is its own: its emit names it from any context.
  Event e;
  ASSERT_TRUE(r.loop->host(*r.loop->slot_of("head_goal")).emit(e));
  ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_STREQ(ev[0].source, "head_goal");
}

TEST(ControlLoop, AHandedOnGoalIsServedNextCycleToItsTicket) {
  Rig r;
  r.goal->takes = bit(GoalKind::confirm);
  r.head_goal->takes = bit(GoalKind::reach);
  r.activate_all();
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::confirm, 9)));
  r.exec.run_cycles(1);
  r.goal->hand_on = make_goal(GoalKind::reach, 9);
  r.goal->hand_on.target[0] = 0.25;
  r.goal->hand_on_next = true;
  r.exec.run_cycles(1);  // the request is made in this cycle's update
  EXPECT_TRUE(r.goal->handed_on);
  EXPECT_TRUE(r.head_goal->got.empty()) << "served at the next cycle's start, not at once";
  r.exec.run_cycles(1);
  ASSERT_EQ(r.head_goal->got.size(), 1u);
  EXPECT_DOUBLE_EQ(r.head_goal->got[0].target[0], 0.25);
  const auto ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_STREQ(ev[0].text, "confirm: accepted by goal");
  EXPECT_EQ(ev[1].ticket.request_id, 9u);
  EXPECT_STREQ(ev[1].text, "reach: accepted by head_goal");
}

TEST(ControlLoop, HandedOnGoalsAreBoundedAndRefusedDuringTheEstop) {
  Rig r;
  r.goal->takes = bit(GoalKind::confirm);
  r.head_goal->takes = bit(GoalKind::reach);
  r.activate_all();
  int accepted = 0;
  for (int i = 0; i < 6; ++i) accepted += r.loop->host(*r.loop->slot_of("goal")).request(make_goal(GoalKind::reach, 20)) ? 1 : 0;
  EXPECT_EQ(accepted, 4) << "the host keeps four";
  r.loop->estop(true);
  r.exec.run_cycles(1);
  const auto ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 4u);
  for (const Event& e : ev) {
    EXPECT_EQ(e.kind, EventKind::goal_rejected);
    EXPECT_STREQ(e.text, "reach: the e-stop is on (estop release ends it)");
  }
  EXPECT_TRUE(r.head_goal->got.empty());
}

TEST(ControlLoop, BehaviourRunsAtItsRate) {
  Rig r(4);
  r.activate_all();
  r.exec.run_cycles(20);
  EXPECT_EQ(r.goal->updates, 5);
  EXPECT_EQ(r.head_goal->updates, 20);
}

TEST(ControlLoop, DuplicateJointNamesAreRefused) {
  auto a = std::make_shared<FakeArm>("x");
  auto b = std::make_shared<FakeArm>("x");
  ComponentSpec s1, s2;
  s1.name = "a";
  s2.name = "b";
  ManagedComponent ma(s1, a, std::chrono::seconds(1)), mb(s2, b, std::chrono::seconds(1));
  ASSERT_TRUE(ma.configure().ok());
  ASSERT_TRUE(mb.configure().ok());
  auto built = ControlLoop::build({&ma, &mb}, {});
  ASSERT_FALSE(built.ok());
  EXPECT_EQ(built.error(), "joint 'x0' of component 'b' is provided twice");
}

TEST(ControlLoop, ABehaviourLeavingTheRtPathEndsItsGoal) {
  // Disabled by the manager (a deactivation, a reload): cancelled in the
  // next cycle, before quiesce() lets on_deactivate run.
  Rig r;
  r.goal->takes = bit(GoalKind::reach);
  r.activate_all();
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 1)));
  r.exec.run_cycles(2);
  ASSERT_TRUE(r.goal->busy);
  r.loop->disable(*r.loop->slot_of("goal"));
  r.exec.run_cycles(2);
  EXPECT_EQ(r.goal->cancelled, "deactivated");
  EXPECT_FALSE(r.goal->busy);

  // Disabled with its hardware (the arm fails mid-motion): cancelled in the
  // same cycle.
  Rig f;
  f.goal->takes = bit(GoalKind::reach);
  f.activate_all();
  ASSERT_TRUE(f.loop->push_goal(make_goal(GoalKind::reach, 2)));
  f.exec.run_cycles(2);
  ASSERT_TRUE(f.goal->busy);
  f.arm->fail_read_at = f.arm->reads + 1;
  f.exec.run_cycles(1);
  EXPECT_EQ(f.goal->cancelled, "a component it depends on failed");
  EXPECT_FALSE(f.loop->enabled(*f.loop->slot_of("goal")));
  // An idle behaviour is not cancelled.
  EXPECT_TRUE(f.head_goal->cancelled.empty());
}

TEST(ControlLoop, EveryAcceptedGoalGetsExactlyOneFinalAnswerWhateverTheBehaviourDoes) {
  Rig r;
  r.goal->takes = bit(GoalKind::reach) | bit(GoalKind::confirm);
  r.head_goal->takes = bit(GoalKind::look);
  r.activate_all();
  const auto finals = [](const std::vector<Event>& ev, std::uint64_t id) {
    int n = 0;
    for (const Event& e : ev) {
      const bool final = e.kind == EventKind::goal_done || e.kind == EventKind::goal_failed ||
                         e.kind == EventKind::goal_rejected;
      if (final && e.ticket.request_id == id) ++n;
    }
    return n;
  };
  // A behaviour that goes idle without a word: the loop answers for it.
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 1)));
  r.exec.run_cycles(1);
  r.goal->busy = false;
  r.exec.run_cycles(2);
  auto ev = drain(*r.loop);
  ASSERT_EQ(finals(ev, 1), 1);
  EXPECT_EQ(ev.back().kind, EventKind::goal_failed);
  EXPECT_STREQ(ev.back().text, "reach: goal ended it without a final answer");
  EXPECT_STREQ(ev.back().source, "goal");

  // One that answers itself is not answered again.
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 2)));
  r.exec.run_cycles(1);
  Event done;
  done.kind = EventKind::goal_done;
  done.ticket = r.goal->ticket;
  ASSERT_TRUE(r.loop->host(*r.loop->slot_of("goal")).emit(done));
  r.goal->busy = false;
  r.exec.run_cycles(3);
  EXPECT_EQ(finals(drain(*r.loop), 2), 1);

  // A behaviour that takes a second goal while busy and drops the first
  // (it keeps busy with the second): the first is still owed its answer,
  // given when it goes idle with both open.
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 3)));
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 4)));
  r.exec.run_cycles(1);
  r.goal->busy = false;
  r.exec.run_cycles(1);
  ev = drain(*r.loop);
  EXPECT_EQ(finals(ev, 3), 1);
  EXPECT_EQ(finals(ev, 4), 1);

  // A goal handed on is the taker's to answer, not the requester's.
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::confirm, 5)));
  r.exec.run_cycles(1);
  r.goal->hand_on = make_goal(GoalKind::look, 5);
  r.goal->hand_on_next = true;
  r.exec.run_cycles(3);  // the goal goes idle as it hands on; head_goal takes the look
  ev = drain(*r.loop);
  EXPECT_EQ(finals(ev, 5), 0) << "the look runs on under ticket 5";
  ASSERT_EQ(r.head_goal->got.size(), 1u);

  // A slot that leaves the RT path ends what it holds.
  r.loop->disable(*r.loop->slot_of("head_goal"));
  r.exec.run_cycles(2);
  ev = drain(*r.loop);
  ASSERT_EQ(finals(ev, 5), 1);
  EXPECT_STREQ(ev.back().text, "look: deactivated");
}

TEST(ControlLoop, AGoalTakenBeforeItsBehavioursFirstUpdateIsStillEndedWhenItLeaves) {
  // The goal behaviour updates every 4th cycle: enabled after cycle 0, it
  // takes a goal in cycle 1 and is disabled before its first update.
  Rig r(4);
  r.goal->takes = bit(GoalKind::reach);
  for (const char* n : {"arm", "head", "head_goal"}) r.activate(n);
  r.exec.run_cycles(1);
  r.activate("goal");
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 8)));
  r.exec.run_cycles(1);
  ASSERT_EQ(r.goal->got.size(), 1u);
  EXPECT_EQ(r.goal->updates, 0);
  r.loop->disable(*r.loop->slot_of("goal"));
  r.exec.run_cycles(4);
  const auto ev = drain(*r.loop);
  ASSERT_FALSE(ev.empty());
  EXPECT_EQ(ev.back().kind, EventKind::goal_failed);
  EXPECT_EQ(ev.back().ticket.request_id, 8u);
  EXPECT_STREQ(ev.back().text, "reach: deactivated");
}

TEST(ControlLoop, AGoalIsCancelledByItsTicketWhereverItRunsOrWaits) {
  Rig r;
  r.goal->takes = bit(GoalKind::reach);
  r.head_goal->takes = bit(GoalKind::look);
  r.activate_all();
  ASSERT_TRUE(r.loop->push_goal(make_goal(GoalKind::reach, 1)));
  r.exec.run_cycles(1);
  drain(*r.loop);
  ControlLoop::Cancel other;
  other.ticket = make_goal(GoalKind::reach, 2).ticket;
  std::strcpy(other.why, "not this one");
  ASSERT_TRUE(r.loop->push_cancel(other));
  r.exec.run_cycles(1);
  EXPECT_TRUE(r.goal->busy) << "another ticket's cancel leaves it";
  EXPECT_TRUE(drain(*r.loop).empty());
  ControlLoop::Cancel c;
  c.ticket = make_goal(GoalKind::reach, 1).ticket;
  std::strcpy(c.why, "its client left the domain");
  ASSERT_TRUE(r.loop->push_cancel(c));
  r.exec.run_cycles(1);
  EXPECT_FALSE(r.goal->busy);
  EXPECT_EQ(r.goal->cancelled, "its client left the domain");
  const auto ev = drain(*r.loop);
  ASSERT_EQ(ev.size(), 1u);
  EXPECT_EQ(ev[0].kind, EventKind::goal_failed);
  EXPECT_STREQ(ev[0].text, "reach: its client left the domain");
}

}  // namespace
}  // namespace handeye
