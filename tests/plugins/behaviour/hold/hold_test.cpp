#include <gtest/gtest.h>

#include "support/plugin_component.hpp"

namespace handeye {
namespace {

ComponentPtr make() { return test::make_component("hold"); }

JointLayout layout() {
  return JointLayout({{"J1", -1, 1, 1}, {"J2", -1, 1, 1}, {"pan", -1, 1, 1}});
}

TEST(Hold, HoldsTheJointsItOwnsWhereTheyWereAtActivation) {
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
  EXPECT_DOUBLE_EQ(target[0], 9) << "joints it does not own are left alone";
  EXPECT_DOUBLE_EQ(target[1], 0.2);
  EXPECT_DOUBLE_EQ(target[2], 9);
}

TEST(Hold, AllJointsByDefaultAndUnknownJointRefused) {
  ComponentPtr c = make();
  Params p("p");
  ASSERT_TRUE(c->on_configure(p).ok());
  const JointLayout l = layout();
  ASSERT_TRUE(c->as_behaviour()->bind(l).ok());
  const JointState measured[3] = {{0.1, 0}, {0.2, 0}, {0.3, 0}};
  c->as_behaviour()->reseed(measured);
  double target[3] = {};
  ASSERT_EQ(c->as_behaviour()->update({0, 1, 0}, measured, target), ReturnType::ok);
  EXPECT_DOUBLE_EQ(target[2], 0.3);

  ComponentPtr d = make();
  Params q("p");
  q.add_sequence("joints", {"elbow"}, "f:1");
  ASSERT_TRUE(d->on_configure(q).ok());
  Result r = d->as_behaviour()->bind(l);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message(), "joints: no joint named 'elbow'");
}

}  // namespace
}  // namespace handeye
