#include "handeye/channel.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdint>
#include <thread>

namespace handeye {
namespace {

TEST(SpscQueue, KeepsOrderAndRefusesWhenFull) {
  SpscQueue<int, 4> q;
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(q.try_push(i));
  EXPECT_FALSE(q.try_push(99)) << "a full queue must refuse, not grow";
  int v = -1;
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(q.try_pop(v));
    EXPECT_EQ(v, i);
  }
  EXPECT_FALSE(q.try_pop(v));
}

TEST(SpscQueue, TwoThreadsLoseAndReorderNothing) {
  SpscQueue<std::uint64_t, 64> q;
  constexpr std::uint64_t kCount = 200000;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kCount;) {
      if (q.try_push(i)) ++i;
      else std::this_thread::yield();
    }
  });
  std::uint64_t expected = 0;
  while (expected < kCount) {
    std::uint64_t v = 0;
    if (q.try_pop(v)) {
      ASSERT_EQ(v, expected);
      ++expected;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
}

struct Wide {
  std::uint64_t seq = 0;
  std::uint64_t words[15] = {};
};

TEST(Latest, ReaderSeesNewestOnlyOnce) {
  Latest<int> ch;
  int out = -1;
  EXPECT_FALSE(ch.try_read(out));
  ch.write(1);
  ch.write(2);
  ASSERT_TRUE(ch.try_read(out));
  EXPECT_EQ(out, 2) << "only the newest value matters";
  EXPECT_FALSE(ch.try_read(out));
  EXPECT_EQ(ch.read(), 2);
  ch.write(3);
  EXPECT_EQ(ch.read(), 3);
}

TEST(Latest, NeverTornAndNeverGoesBack) {
  Latest<Wide> ch;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    Wide w;
    for (std::uint64_t s = 1; s <= 300000; ++s) {
      w.seq = s;
      for (auto& x : w.words) x = s * 2654435761u;
      ch.write(w);
    }
    done = true;
  });
  std::uint64_t last = 0;
  Wide r;
  while (!done.load() || ch.try_read(r)) {
    if (!ch.try_read(r)) continue;
    for (auto x : r.words) ASSERT_EQ(x, r.seq * 2654435761u) << "torn value";
    ASSERT_GT(r.seq, last) << "a reader must never see an older value after a newer one";
    last = r.seq;
  }
  writer.join();
  EXPECT_EQ(ch.read().seq, 300000u);
}

}  // namespace
}  // namespace handeye
