// The obstacle map: contacts join the estimate they fall within or start
// one, an estimate grows with its contacts, the file is read back to the
// bit, and each way a file can be wrong is an error naming the file and the
// line, leaving the map untouched.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>

#include "obstacle_map.hpp"

namespace handeye {
namespace {

TEST(ObstacleMap, AFirstContactIsASphereOfTheMargin) {
  ObstacleMap m;
  EXPECT_EQ(m.add({0.3, 0.05, 0.1}, 100, "touch"), 0);
  ASSERT_EQ(m.estimates().size(), 1u);
  const ObstacleEstimate& e = m.estimates()[0];
  EXPECT_EQ(e.kind, "touch");
  EXPECT_EQ(e.contacts, 1u);
  EXPECT_EQ(e.a, e.b);
  EXPECT_DOUBLE_EQ(e.radius, 0.03);
  EXPECT_EQ(e.first_ns, 100);
}

TEST(ObstacleMap, ANearContactGrowsItsEstimateAndAFarOneStartsAnother) {
  ObstacleMap m;
  const std::uint64_t r0 = m.revision();
  m.add({0.3, 0.05, 0.10}, 1, "touch");
  // 5 cm away: within radius 0.03 + join 0.03 of the first.
  EXPECT_EQ(m.add({0.3, 0.05, 0.15}, 2, "stall"), 0);
  ASSERT_EQ(m.estimates().size(), 1u);
  const ObstacleEstimate& e = m.estimates()[0];
  EXPECT_EQ(e.contacts, 2u);
  EXPECT_EQ(e.kind, "touch") << "the first contact's";
  EXPECT_DOUBLE_EQ(e.radius, 0.04) << "the margin grows with each contact";
  EXPECT_DOUBLE_EQ(distance_to_segment({0.3, 0.05, 0.125}, e.a, e.b), 0.0) << "the segment spans both";
  EXPECT_EQ(e.last_ns, 2);
  // Beyond the ends' pair: the segment lengthens to the new point.
  m.add({0.3, 0.05, 0.20}, 3, "touch");
  EXPECT_DOUBLE_EQ(distance_to_segment({0.3, 0.05, 0.10}, m.estimates()[0].a, m.estimates()[0].b), 0.0);
  EXPECT_DOUBLE_EQ(distance_to_segment({0.3, 0.05, 0.20}, m.estimates()[0].a, m.estimates()[0].b), 0.0);
  // 20 cm away: another.
  EXPECT_EQ(m.add({0.1, -0.15, 0.10}, 4, "stall"), 1);
  EXPECT_EQ(m.estimates().size(), 2u);
  EXPECT_EQ(m.estimates()[1].kind, "stall");
  EXPECT_GT(m.revision(), r0);
}

TEST(ObstacleMap, AStalledLinksSegmentIsACapsuleAndJoinsByEitherEndOrItsMiddle) {
  ObstacleMap m;
  EXPECT_EQ(m.add_segment({0.2, 0.0, 0.3}, {0.3, 0.0, 0.3}, 1, "stall"), 0);
  ASSERT_EQ(m.estimates().size(), 1u);
  EXPECT_EQ(m.estimates()[0].a, (std::array<double, 3>{0.2, 0.0, 0.3}));
  EXPECT_EQ(m.estimates()[0].b, (std::array<double, 3>{0.3, 0.0, 0.3}));
  EXPECT_DOUBLE_EQ(m.estimates()[0].radius, 0.03);
  // A touch 4 cm above its middle joins it (within radius + join) and
  // leaves its ends: no new end makes a longer pair.
  EXPECT_EQ(m.add({0.25, 0.0, 0.34}, 2, "touch"), 0);
  EXPECT_EQ(m.estimates()[0].contacts, 2u);
  EXPECT_EQ(m.estimates()[0].a, (std::array<double, 3>{0.2, 0.0, 0.3}));
  EXPECT_EQ(m.estimates()[0].b, (std::array<double, 3>{0.3, 0.0, 0.3}));
  // A segment crossing it only at its middle joins it too, and the longest
  // pair of the four ends becomes the estimate.
  EXPECT_EQ(m.add_segment({0.25, -0.2, 0.3}, {0.25, 0.2, 0.3}, 3, "stall"), 0);
  ASSERT_EQ(m.estimates().size(), 1u);
  EXPECT_EQ(m.estimates()[0].a, (std::array<double, 3>{0.25, -0.2, 0.3}));
  EXPECT_EQ(m.estimates()[0].b, (std::array<double, 3>{0.25, 0.2, 0.3}));
  EXPECT_EQ(m.estimates()[0].kind, "stall");
  // Non-finite ends are refused.
  EXPECT_EQ(m.add_segment({0.1, 0.1, 0.1}, {NAN, 0, 0}, 4, "stall"), -1);
  EXPECT_EQ(m.estimates().size(), 1u);
}

TEST(ObstacleMap, TheRadiusStopsAtItsMaximumAndTheOldestGoesBeyondTheCount) {
  ObstacleOptions o;
  o.max_estimates = 3;
  ObstacleMap m(o);
  for (int i = 0; i < 20; ++i) m.add({0.3, 0, 0.1}, i, "touch");
  EXPECT_DOUBLE_EQ(m.estimates()[0].radius, o.max_radius_m);
  EXPECT_EQ(m.estimates()[0].contacts, 20u);
  for (int i = 1; i <= 3; ++i) m.add({0.3, 0.5 * i, 0.1}, 100 + i, "touch");
  ASSERT_EQ(m.estimates().size(), 3u);
  EXPECT_EQ(m.estimates()[0].first_ns, 101) << "the oldest went";
}

TEST(ObstacleMap, ANonFiniteContactIsRefusedAndClearEmptiesIt) {
  ObstacleMap m;
  EXPECT_EQ(m.add({0.3, NAN, 0.1}, 1, "touch"), -1);
  EXPECT_TRUE(m.estimates().empty());
  m.add({0.3, 0, 0.1}, 1, "touch");
  const std::uint64_t r = m.revision();
  m.clear();
  EXPECT_TRUE(m.estimates().empty());
  EXPECT_GT(m.revision(), r);
}

TEST(ObstacleFile, WhatIsWrittenIsReadBackToTheBit) {
  ObstacleMap m;
  m.add({0.1 / 3, 0.05, 0.1 + 1e-17}, 123456789012345, "touch");
  m.add({0.1 / 3, 0.08, 0.1}, 223456789012345, "stall");
  m.add({-0.2, 0.3, 0.4}, -5, "stall");
  ObstacleMap back;
  ASSERT_TRUE(parse_obstacles(format_obstacles(m), "obstacles", back).ok());
  ASSERT_EQ(back.estimates().size(), m.estimates().size());
  for (std::size_t i = 0; i < m.estimates().size(); ++i) {
    const ObstacleEstimate &x = m.estimates()[i], &y = back.estimates()[i];
    EXPECT_EQ(x.kind, y.kind);
    EXPECT_EQ(x.contacts, y.contacts);
    EXPECT_EQ(x.a, y.a);
    EXPECT_EQ(x.b, y.b);
    EXPECT_EQ(x.radius, y.radius);
    EXPECT_EQ(x.first_ns, y.first_ns);
    EXPECT_EQ(x.last_ns, y.last_ns);
  }
  ObstacleMap empty;
  ASSERT_TRUE(parse_obstacles(format_obstacles(ObstacleMap{}), "obstacles", empty).ok());
  EXPECT_TRUE(empty.estimates().empty());
}

TEST(ObstacleFile, EachErrorNamesTheFileAndLineAndLeavesTheMapAlone) {
  const std::string good = "format 1\nestimate touch 1 0 0 0 0 0 0 0.03 1 2\n";
  struct Case {
    std::string text, where, what;
  } cases[] = {
      {"", "obs: empty", "format 1"},
      {"estimate touch 1 0 0 0 0 0 0 0.03 1 2\n", "obs:1:", "first line must be 'format 1'"},
      {"format 2\n", "obs:1:", "only 1"},
      {"format 1\nestimate box 1 0 0 0 0 0 0 0.03 1 2\n", "obs:2:", "'box' is not touch or stall"},
      {"format 1\nestimate touch 1 0 0 0 0 0 0 0.03 1\n", "obs:2:", "needs KIND"},
      {"format 1\n# c\nestimate touch 1 0 nan 0 0 0 0 0.03 1 2\n", "obs:3:", "'nan' is not a finite"},
      {"format 1\nestimate touch 0 0 0 0 0 0 0 0.03 1 2\n", "obs:2:", "contacts"},
      {"format 1\nestimate touch 1.5 0 0 0 0 0 0 0.03 1 2\n", "obs:2:", "contacts"},
      {"format 1\nestimate touch 1 0 0 0 0 0 0 -0.03 1 2\n", "obs:2:", "radius"},
      {"format 1\nestimate touch 1 0 0 1e9 0 0 0 0.03 1 2\n", "obs:2:", "beyond 100 m"},
      {"format 1\nestimate touch 1 0 0 0 0 0 0 0.03 1x 2\n", "obs:2:", "FIRST_NS '1x'"},
      {"format 1\nsphere 1\n", "obs:2:", "unknown key 'sphere'"},
  };
  for (const Case& c : cases) {
    ObstacleMap m;
    ASSERT_TRUE(parse_obstacles(good, "obs", m).ok());
    const Result r = parse_obstacles(c.text, "obs", m);
    ASSERT_FALSE(r.ok()) << c.text;
    EXPECT_NE(r.message().find(c.where), std::string::npos) << r.message();
    EXPECT_NE(r.message().find(c.what), std::string::npos) << r.message();
    EXPECT_EQ(m.estimates().size(), 1u) << "untouched: " << c.text;
  }
  ObstacleMap m;
  const Result r = read_obstacles("/nonexistent/obstacles", m);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("/nonexistent/obstacles"), std::string::npos) << r.message();
}

}  // namespace
}  // namespace handeye
