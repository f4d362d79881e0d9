#include <gtest/gtest.h>

#include "support/plugin_component.hpp"

namespace handeye {
namespace {

ComponentPtr make() { return test::make_component("mock_hardware"); }

Params params(std::vector<std::string> initial = {"0.5", "-3"}) {
  Params p("components.arm.params", "f.yaml:1");
  p.add_sequence("joints", {"J1", "J2"}, "f.yaml:2");
  p.add_sequence("min_position", {"-1", "-2"}, "f.yaml:3");
  p.add_sequence("max_position", {"1", "2"}, "f.yaml:4");
  p.add_sequence("max_velocity", {"1", "1"}, "f.yaml:5");
  p.add_sequence("initial_position", std::move(initial), "f.yaml:6");
  return p;
}

TEST(MockHardware, JointsFromParamsAndInitialPositionClamped) {
  ComponentPtr c = make();
  Params p = params();
  ASSERT_TRUE(c->on_configure(p).ok());
  Hardware* hw = c->as_hardware();
  ASSERT_NE(hw, nullptr);
  ASSERT_EQ(hw->joints().size(), 2u);
  EXPECT_EQ(hw->joints()[1].name, "J2");
  EXPECT_DOUBLE_EQ(hw->joints()[1].min_position, -2);
  JointState s[2];
  const CycleContext ctx{0, 1'000'000, 0};
  ASSERT_EQ(hw->read(ctx, s), ReturnType::ok);
  EXPECT_DOUBLE_EQ(s[0].position, 0.5);
  EXPECT_DOUBLE_EQ(s[1].position, -2) << "initial position held to the limits";
}

TEST(MockHardware, FollowsCommandsWithinLimitsAndReportsVelocity) {
  ComponentPtr c = make();
  Params p = params({"0", "0"});
  ASSERT_TRUE(c->on_configure(p).ok());
  Hardware* hw = c->as_hardware();
  JointState s[2];
  const CycleContext ctx{0, 1'000'000, 0};
  ASSERT_EQ(hw->read(ctx, s), ReturnType::ok);
  const double cmd[2] = {0.001, 5.0};
  ASSERT_EQ(hw->write(ctx, cmd), ReturnType::ok);
  ASSERT_EQ(hw->read(ctx, s), ReturnType::ok);
  EXPECT_DOUBLE_EQ(s[0].position, 0.001);
  EXPECT_NEAR(s[0].velocity, 1.0, 1e-9);
  EXPECT_DOUBLE_EQ(s[1].position, 2.0) << "the device never leaves its limits";
}

TEST(MockHardware, InjectedFaultOnTheNthReadAfterActivation) {
  ComponentPtr c = make();
  Params p = params();
  p.add_scalar("fault_after_reads", "3", "f.yaml:7");
  ASSERT_TRUE(c->on_configure(p).ok());
  ASSERT_TRUE(c->on_activate().ok());
  Hardware* hw = c->as_hardware();
  JointState s[2];
  const CycleContext ctx{0, 1'000'000, 0};
  EXPECT_EQ(hw->read(ctx, s), ReturnType::ok);
  EXPECT_EQ(hw->read(ctx, s), ReturnType::ok);
  EXPECT_EQ(hw->read(ctx, s), ReturnType::error);
  EXPECT_EQ(hw->read(ctx, s), ReturnType::ok);
  ASSERT_TRUE(c->on_activate().ok());
  EXPECT_EQ(hw->read(ctx, s), ReturnType::ok);
}

TEST(MockHardware, BadParamsAreNamed) {
  ComponentPtr c = make();
  Params p("components.arm.params", "f.yaml:1");
  p.add_sequence("joints", {"J1", "J2"}, "f.yaml:2");
  p.add_sequence("min_position", {"-1"}, "f.yaml:3");
  p.add_sequence("max_position", {"1", "2"}, "f.yaml:4");
  p.add_sequence("max_velocity", {"1", "-1"}, "f.yaml:5");
  p.add_scalar("speed", "3", "f.yaml:6");
  Result r = c->on_configure(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("f.yaml:3: components.arm.params.min_position: needs one value per joint (2)"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("f.yaml:5: components.arm.params.max_velocity: item 1: must be in [0,"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("f.yaml:6: components.arm.params.speed: unknown key"), std::string::npos) << r.message();
}

}  // namespace
}  // namespace handeye
