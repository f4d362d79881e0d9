#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "handeye/devices.hpp"
#include "support/plugin_component.hpp"

namespace handeye {
namespace {

ComponentPtr make() { return test::make_component("hold"); }

JointLayout layout() {
  return JointLayout({{"J1", -1, 1, 1}, {"J2", -1, 1, 1}, {"pan", -1, 1, 1}});
}

TEST(Hold, IdleItWritesNoTargetAndTheLoopKeepsTheLast) {
  // Idle, hold leaves every target as it is: the loop keeps the joints at
  // their last targets, so hold beside behaviours that move the arm never
  // pulls it back to where it was at activation.
  ComponentPtr c = make();
  Params p("p");
  p.add_sequence("joints", {"J2"}, "f:1");
  ASSERT_TRUE(c->on_configure(p).ok());
  Behaviour* b = c->as_behaviour();
  ASSERT_NE(b, nullptr);
  const JointLayout l = layout();
  ASSERT_TRUE(b->bind(l).ok());
  const JointState measured[3] = {{0.1, 0}, {0.2, 0}, {0.3, 0}};
  b->reseed(measured);
  double target[3] = {9, 9, 9};
  const CycleContext ctx{0, 1'000'000, 0};
  ASSERT_EQ(b->update(ctx, measured, target), ReturnType::ok);
  EXPECT_DOUBLE_EQ(target[0], 9);
  EXPECT_DOUBLE_EQ(target[1], 9);
  EXPECT_DOUBLE_EQ(target[2], 9);
  EXPECT_FALSE(b->status().busy);
  EXPECT_STREQ(b->status().phase, "holding");
}

TEST(Hold, AllJointsByDefaultAndUnknownJointRefused) {
  ComponentPtr c = make();
  Params p("p");
  ASSERT_TRUE(c->on_configure(p).ok());
  const JointLayout l = layout();
  ASSERT_TRUE(c->as_behaviour()->bind(l).ok());
  Goal g;
  g.kind = GoalKind::move;
  g.joint_count = 1;
  g.joint[0] = 2;
  g.position[0] = 0.1;
  EXPECT_EQ(c->as_behaviour()->on_goal(g), nullptr) << "pan is held by default";

  ComponentPtr d = make();
  Params q("p");
  q.add_sequence("joints", {"elbow"}, "f:1");
  ASSERT_TRUE(d->on_configure(q).ok());
  Result r = d->as_behaviour()->bind(l);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message(), "joints: no joint named 'elbow'");
}

// A host that keeps what the behaviour emits.
class Host final : public BehaviourHost {
 public:
  int find_network(std::string_view) const override { return -1; }
  const StereoModel* stereo_model() const override { return nullptr; }
  const PerceptSet& percepts() const noexcept override { return percepts_; }
  const TouchState& touch() const noexcept override { return touch_; }
  const LearnedMap* map(int) const noexcept override { return nullptr; }
  bool submit(int, std::span<const double>, std::span<const double>) noexcept override { return false; }
  bool emit(Event& e) noexcept override {
    events.push_back(e);
    return true;
  }
  void cancel_others(const char*) noexcept override {}
  void gripper(bool) noexcept override {}
  bool gripper_closed() const noexcept override { return false; }
  bool request(const Goal&) noexcept override { return false; }
  std::vector<Event> events;

 private:
  PerceptSet percepts_;
  TouchState touch_;
};

struct Mover {
  ComponentPtr c = make();
  Behaviour* b = nullptr;
  Host host;
  JointLayout l = layout();
  JointState measured[3] = {{0.1, 0}, {0.2, 0}, {0.3, 0}};
  double target[3] = {0.1, 0.2, 0.3};  // the loop seeds them from the measured joints
  std::uint64_t cycle = 0;
  Mover() {
    Params p("p");
    EXPECT_TRUE(c->on_configure(p).ok());
    b = c->as_behaviour();
    EXPECT_TRUE(b->bind(l).ok());
    EXPECT_TRUE(b->attach(host).ok());
    b->reseed(measured);
  }
  // One 1 ms cycle; the joints follow the targets exactly when `follow`.
  void step(bool follow = true) {
    ASSERT_EQ(b->update({0, 1'000'000, cycle++}, measured, target), ReturnType::ok);
    if (follow) {
      for (int j = 0; j < 3; ++j) measured[j].position = target[j];
    }
  }
};

Goal move_goal(std::initializer_list<std::pair<std::uint32_t, double>> joints, double timeout_s = 0) {
  Goal g;
  g.kind = GoalKind::move;
  g.ticket.request_id = 5;
  g.timeout_s = timeout_s;
  for (auto [j, p] : joints) {
    g.joint[g.joint_count] = j;
    g.position[g.joint_count++] = p;
  }
  return g;
}

TEST(Hold, AMoveIsAMinimumJerkProfileAtASafeSpeedThenHeld) {
  Mover m;
  ASSERT_TRUE(m.b->accepts(GoalKind::move));
  // J2 from 0.2 to 0.7: 0.5 rad at peak 0.5 rad/s takes 1.875 s.
  ASSERT_EQ(m.b->on_goal(move_goal({{1, 0.7}})), nullptr);
  EXPECT_TRUE(m.b->status().busy);
  double peak = 0, last = 0.2;
  int cycles = 0;
  while (m.b->status().busy && cycles < 5000) {
    m.step();
    peak = std::max(peak, (m.target[1] - last) / 1e-3);
    last = m.target[1];
    EXPECT_DOUBLE_EQ(m.target[0], 0.1) << "the other joints hold";
    ++cycles;
  }
  EXPECT_NEAR(cycles, 1875, 2);
  EXPECT_NEAR(peak, 0.5, 0.005) << "the peak speed is move_speed";
  EXPECT_NEAR(m.target[1], 0.7, 1e-12);
  ASSERT_EQ(m.host.events.size(), 1u);
  EXPECT_EQ(m.host.events[0].kind, EventKind::goal_done);
  EXPECT_STREQ(m.host.events[0].text, "move: arrived");
  EXPECT_EQ(m.host.events[0].ticket.request_id, 5u);
  for (int i = 0; i < 100; ++i) m.step();
  EXPECT_DOUBLE_EQ(m.target[1], 0.7) << "then held there";
}

TEST(Hold, AJointThatDoesNotArriveFailsTheMoveWithHowFarOff) {
  Mover m;
  ASSERT_EQ(m.b->on_goal(move_goal({{2, 0.5}}, 0.5)), nullptr);
  for (int i = 0; i < 700 && m.b->status().busy; ++i) m.step(false);  // the joint is stuck
  EXPECT_FALSE(m.b->status().busy);
  ASSERT_EQ(m.host.events.size(), 1u);
  EXPECT_EQ(m.host.events[0].kind, EventKind::goal_failed);
  EXPECT_STREQ(m.host.events[0].text, "move: pan did not arrive in time (0.200 rad off)");
}

TEST(Hold, AStoppedMoveHoldsWhereItGotTo) {
  Mover m;
  ASSERT_EQ(m.b->on_goal(move_goal({{0, -0.9}})), nullptr);
  for (int i = 0; i < 500; ++i) m.step();
  const double at = m.target[0];
  m.b->cancel(kStoppedReason);
  ASSERT_EQ(m.host.events.size(), 1u);
  EXPECT_EQ(m.host.events[0].kind, EventKind::goal_failed);
  EXPECT_STREQ(m.host.events[0].text, "move: stopped");
  for (int i = 0; i < 10; ++i) m.step();
  EXPECT_DOUBLE_EQ(m.target[0], at);
}

TEST(Hold, ANewMoveReplacesTheOneUnderWayWhichEndsSayingByWhom) {
  Mover m;
  Goal first = move_goal({{0, 0.9}});
  std::strcpy(first.ticket.client, "A");
  first.ticket.request_id = 1;
  ASSERT_EQ(m.b->on_goal(first), nullptr);
  for (int i = 0; i < 150; ++i) m.step();
  const double j1 = m.target[0];
  EXPECT_GT(j1, 0.1);
  Goal second = move_goal({{1, -0.3}});
  std::strcpy(second.ticket.client, "B");
  second.ticket.request_id = 18446744073709551615ull;
  ASSERT_EQ(m.b->on_goal(second), nullptr);
  ASSERT_EQ(m.host.events.size(), 1u) << "the first move's end, at once";
  EXPECT_EQ(m.host.events[0].kind, EventKind::goal_failed);
  EXPECT_STREQ(m.host.events[0].ticket.client, "A");
  EXPECT_EQ(m.host.events[0].ticket.request_id, 1u);
  EXPECT_STREQ(m.host.events[0].text, "move: preempted by B's move (request 18446744073709551615)");
  for (int i = 0; i < 5000 && m.b->status().busy; ++i) m.step();
  ASSERT_EQ(m.host.events.size(), 2u);
  EXPECT_EQ(m.host.events[1].kind, EventKind::goal_done);
  EXPECT_STREQ(m.host.events[1].ticket.client, "B");
  EXPECT_DOUBLE_EQ(m.target[0], j1) << "J1 stays where the first move had got it";
  EXPECT_NEAR(m.target[1], -0.3, 1e-12);
}

TEST(Hold, AMoveOfAJointItDoesNotHoldIsRefused) {
  ComponentPtr c = make();
  Params p("p");
  p.add_sequence("joints", {"J2"}, "f:1");
  ASSERT_TRUE(c->on_configure(p).ok());
  const JointLayout l = layout();
  ASSERT_TRUE(c->as_behaviour()->bind(l).ok());
  EXPECT_STREQ(c->as_behaviour()->on_goal(move_goal({{0, 0.1}})), "a joint it does not hold");
}

}  // namespace
}  // namespace handeye
