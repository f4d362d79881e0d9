#include "handeye/params.hpp"

#include <gtest/gtest.h>

namespace handeye {
namespace {

Params sample() {
  Params p("components.arm.params", "f.yaml:3");
  p.add_scalar("speed", "1.5", "f.yaml:4");
  p.add_scalar("count", "7", "f.yaml:5");
  p.add_scalar("enabled", "true", "f.yaml:6");
  p.add_sequence("limits", {"0.1", "0.2"}, "f.yaml:7");
  p.add_scalar("port", "/dev/ttyUSB0", "f.yaml:8");
  return p;
}

TEST(Params, ReadsTypedValues) {
  Params p = sample();
  EXPECT_DOUBLE_EQ(p.number("speed", 0), 1.5);
  EXPECT_EQ(p.integer("count", 0), 7);
  EXPECT_TRUE(p.boolean("enabled", false));
  EXPECT_EQ(p.numbers("limits", {}), (std::vector<double>{0.1, 0.2}));
  EXPECT_EQ(p.string("port", ""), "/dev/ttyUSB0");
  EXPECT_DOUBLE_EQ(p.number("absent", 4.0), 4.0);
  EXPECT_TRUE(p.finish().ok());
}

TEST(Params, ErrorsNameFileLineAndKey) {
  Params p = sample();
  (void)p.number("speed", 0, 0, 1);
  (void)p.integer("port", 0);
  (void)p.boolean("count", false);
  (void)p.number("limits", 0);
  Result r = p.finish();
  ASSERT_FALSE(r.ok());
  const std::string& m = r.message();
  EXPECT_NE(m.find("f.yaml:4: components.arm.params.speed: must be in [0, 1], got 1.5"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("f.yaml:8: components.arm.params.port: expected a whole number"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("f.yaml:5: components.arm.params.count: expected true or false"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("f.yaml:7: components.arm.params.limits: expected a number"), std::string::npos)
      << m;
  EXPECT_NE(m.find("f.yaml:6: components.arm.params.enabled: unknown key"), std::string::npos)
      << "a key never read is reported: " << m;
}

TEST(Params, RejectsNonFiniteAndTrailingText) {
  Params p("x");
  p.add_scalar("a", "nan", "f:1");
  p.add_scalar("b", "1.0abc", "f:2");
  p.add_scalar("c", "inf", "f:3");
  EXPECT_DOUBLE_EQ(p.number("a", 9), 9);
  EXPECT_DOUBLE_EQ(p.number("b", 9), 9);
  EXPECT_DOUBLE_EQ(p.number("c", 9), 9);
  EXPECT_EQ(p.errors().size(), 3u);
}

TEST(Params, FailNamesAbsentKeyAtTheMap) {
  Params p("components.arm.params", "f.yaml:3");
  p.fail("joints", "at least one joint is needed");
  Result r = p.finish();
  EXPECT_EQ(r.message(), "f.yaml:3: components.arm.params.joints: at least one joint is needed");
}

}  // namespace
}  // namespace handeye

namespace handeye {
namespace {

TEST(Params, OneNumberOrASequenceOfThem) {
  Params p("components.c.params");
  p.add_scalar("one", "50", "f.yaml:2");
  p.add_sequence("many", {"50", "0", "0", "50"}, "f.yaml:3");
  p.add_scalar("low", "-1", "f.yaml:4");
  EXPECT_EQ(p.number_or_numbers("one", {}), (std::vector<double>{50}));
  EXPECT_EQ(p.number_or_numbers("many", {}), (std::vector<double>{50, 0, 0, 50}));
  EXPECT_EQ(p.number_or_numbers("absent", {7}), (std::vector<double>{7}));
  EXPECT_EQ(p.number_or_numbers("low", {1}, 0.0), (std::vector<double>{1}));
  const Result r = p.finish();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message(), "f.yaml:4: components.c.params.low: must be in [0, inf], got -1");
}

}  // namespace
}  // namespace handeye
