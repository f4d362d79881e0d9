// The head's readings by time: interpolation between cycles, the ends of
// the history, and a reader beside a writer that laps it (under
// ThreadSanitizer in tools/test) never seeing a torn entry.
#include "head_history.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <memory>
#include <thread>

namespace handeye {
namespace {

TEST(HeadHistory, InterpolatesBetweenTheCyclesAroundAFramesTime) {
  auto h = std::make_unique<HeadHistory>();
  double pan = 0, tilt = 0;
  EXPECT_FALSE(h->at(0, pan, tilt)) << "nothing recorded";
  // 1 ms cycles, the head panning at 1 rad/s and tilting at -0.5 rad/s.
  for (int i = 0; i < 100; ++i) h->record(1'000'000LL * i, 0.001 * i, -0.0005 * i);
  ASSERT_TRUE(h->at(42'250'000, pan, tilt));
  EXPECT_NEAR(pan, 0.04225, 1e-12);
  EXPECT_NEAR(tilt, -0.021125, 1e-12);
  ASSERT_TRUE(h->at(10'000'000, pan, tilt));
  EXPECT_NEAR(pan, 0.010, 1e-12) << "on a cycle";
  ASSERT_TRUE(h->at(500'000'000, pan, tilt));
  EXPECT_NEAR(pan, 0.099, 1e-12) << "newer than every reading: the newest";
  ASSERT_TRUE(h->at(-5, pan, tilt));
  EXPECT_NEAR(pan, 0.0, 1e-12) << "older than every reading: the oldest";
}

TEST(HeadHistory, KeepsTheLastCyclesAfterWrappingAround) {
  auto h = std::make_unique<HeadHistory>();
  const int n = 3 * static_cast<int>(HeadHistory::kSize) + 17;
  for (int i = 0; i < n; ++i) h->record(1'000'000LL * i, i, 2.0 * i);
  double pan = 0, tilt = 0;
  ASSERT_TRUE(h->at(1'000'000LL * (n - 10) + 500'000, pan, tilt));
  EXPECT_NEAR(pan, n - 9.5, 1e-9);
  EXPECT_NEAR(tilt, 2.0 * (n - 9.5), 1e-9);
  ASSERT_TRUE(h->at(0, pan, tilt));
  EXPECT_GE(pan, n - static_cast<double>(HeadHistory::kSize)) << "the oldest kept, not a lapped entry";
}

TEST(HeadHistory, AReaderBesideTheWriterSeesOnlyWholeEntries) {
  auto h = std::make_unique<HeadHistory>();
  std::atomic<bool> done{false};
  std::atomic<long> bad{0}, answered{0};
  std::atomic<std::int64_t> newest{0};
  // Every entry has tilt = 2 pan and pan = its stamp in ms: a torn or
  // mixed-up entry breaks either. The writer goes on until the reader has
  // asked many times, about the oldest entries, the ones being overwritten.
  std::thread writer([&] {
    std::int64_t i = 0;
    for (; i < 50'000'000 && (answered.load() < 20'000 || i < 4 * static_cast<std::int64_t>(HeadHistory::kSize)); ++i) {
      h->record(1'000'000LL * i, static_cast<double>(i), 2.0 * static_cast<double>(i));
      newest.store(i, std::memory_order_relaxed);
    }
    done = true;
  });
  std::thread reader([&] {
    std::int64_t k = 0;
    while (!done) {
      const std::int64_t n = newest.load(std::memory_order_relaxed);
      const std::int64_t t = n - static_cast<std::int64_t>(HeadHistory::kSize) + (k++ % 64);
      double pan = 0, tilt = 0;
      if (!h->at(t * 1'000'000LL + 250'000, pan, tilt)) continue;
      ++answered;
      if (std::fabs(tilt - 2 * pan) > 1e-6) ++bad;
    }
  });
  writer.join();
  reader.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_GT(answered.load(), 0);
}

}  // namespace
}  // namespace handeye
