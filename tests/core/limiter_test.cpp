#include "limiter.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <vector>

namespace handeye {
namespace {

// Three joints, limits [-1, 1], 2 rad/s; dt 0.01 s: at most 0.02 rad a cycle.
struct Case {
  std::vector<double> min{-1, -1, -1}, max{1, 1, 1}, vmax{2, 2, 2};
  LimitCounts run(const std::vector<double>& target, std::vector<double>& command,
                  double dt = 0.01) const {
    return limit(target, min, max, vmax, dt, command);
  }
};

TEST(Limiter, ATargetWithinReachAndLimitsPassesUnchanged) {
  Case c;
  std::vector<double> cmd{0.0, 0.5, -0.5};
  const LimitCounts n = c.run({0.01, 0.49, -0.52}, cmd);
  EXPECT_EQ(cmd, (std::vector<double>{0.01, 0.49, -0.52}));
  EXPECT_EQ(n.position, 0u);
  EXPECT_EQ(n.velocity, 0u);
}

TEST(Limiter, AStepIsBoundedByTheVelocityLimitAndCounted) {
  Case c;
  std::vector<double> cmd{0.0, 0.0, 0.0};
  const LimitCounts n = c.run({0.5, -0.5, 0.0}, cmd);
  EXPECT_DOUBLE_EQ(cmd[0], 0.02);
  EXPECT_DOUBLE_EQ(cmd[1], -0.02);
  EXPECT_DOUBLE_EQ(cmd[2], 0.0);
  EXPECT_EQ(n.velocity, 2u);
  EXPECT_EQ(n.position, 0u);
}

TEST(Limiter, ATargetOutsideTheLimitsStopsAtTheLimit) {
  Case c;
  std::vector<double> cmd{0.99, -0.995, 0.0};
  for (int i = 0; i < 10; ++i) c.run({5.0, -1e9, 0.0}, cmd);
  EXPECT_DOUBLE_EQ(cmd[0], 1.0);
  EXPECT_DOUBLE_EQ(cmd[1], -1.0);
  const LimitCounts n = c.run({5.0, -1e9, 0.0}, cmd);
  EXPECT_EQ(n.position, 2u);
  EXPECT_EQ(n.velocity, 0u) << "at the limit, no step is left to bound";
  const double inf = std::numeric_limits<double>::infinity();
  c.run({inf, -inf, inf}, cmd);
  EXPECT_DOUBLE_EQ(cmd[0], 1.0);
  EXPECT_DOUBLE_EQ(cmd[1], -1.0);
  EXPECT_DOUBLE_EQ(cmd[2], 0.02);
}

TEST(Limiter, ANanTargetHoldsTheLastCommand) {
  Case c;
  std::vector<double> cmd{0.3, -0.2, 0.1};
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const LimitCounts n = c.run({nan, nan, 0.1}, cmd);
  EXPECT_EQ(cmd, (std::vector<double>{0.3, -0.2, 0.1}));
  EXPECT_EQ(n.position + n.velocity, 0u);
}

TEST(Limiter, ACommandOutsideItsLimitsComesBackAtTheVelocityLimit) {
  // A joint seeded where it stood, outside a tightened limit, is not
  // snapped back in one cycle.
  Case c;
  std::vector<double> cmd{1.5, 0.0, 0.0};
  c.run({1.5, 0.0, 0.0}, cmd);
  EXPECT_DOUBLE_EQ(cmd[0], 1.48);
  for (int i = 0; i < 100; ++i) c.run({1.5, 0.0, 0.0}, cmd);
  EXPECT_DOUBLE_EQ(cmd[0], 1.0);
}

TEST(Limiter, NoTimeMeansNoMotion) {
  Case c;
  std::vector<double> cmd{0.1, 0.2, 0.3};
  c.run({0.9, -0.9, 0.3}, cmd, 0.0);
  EXPECT_EQ(cmd, (std::vector<double>{0.1, 0.2, 0.3}));
}

}  // namespace
}  // namespace handeye
