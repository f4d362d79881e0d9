#include "histogram.hpp"

#include <gtest/gtest.h>

namespace handeye {
namespace {

TEST(Histogram, PercentilesAtMicrosecondResolution) {
  Histogram h(1000);
  // 1000 samples: 1..1000 us, so p50 = 500, p99 = 990, p99.9 = 999.
  for (int us = 1; us <= 1000; ++us) h.record(static_cast<std::int64_t>(us) * 1000 + 300);
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.count, 1000u);
  EXPECT_EQ(s.p50_us, 500);
  EXPECT_EQ(s.p99_us, 990);
  EXPECT_EQ(s.p999_us, 999);
  EXPECT_DOUBLE_EQ(s.max_us, 1000.3);  // beyond the range: the exact max
}

TEST(Histogram, OverflowReportsMaximum) {
  Histogram h(10);
  for (int i = 0; i < 99; ++i) h.record(1000);
  h.record(50'000'000);
  const LatencySummary s = h.summary();
  EXPECT_EQ(s.p50_us, 1);
  EXPECT_DOUBLE_EQ(s.max_us, 50000);
  EXPECT_DOUBLE_EQ(s.p999_us, 50000);
  h.reset();
  EXPECT_EQ(h.summary().count, 0u);
}

TEST(Histogram, NegativeIsZero) {
  Histogram h(10);
  h.record(-5);
  EXPECT_EQ(h.summary().p50_us, 0);
}

}  // namespace
}  // namespace handeye
