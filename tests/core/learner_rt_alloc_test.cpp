// What the RT thread does with a network's model allocates nothing and makes
// no call that could block: acquiring the newest snapshot from the channel
// and predicting with it (value, bound and Jacobian), for every shipped
// learner plugin, as loaded by the host.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "config.hpp"
#include "learner_plugin.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_paths.hpp"
#include "trainer.hpp"

namespace handeye {
namespace {

void rt_side_allocates_nothing(const std::string& name, const std::vector<std::string>& settings) {
  auto params = load_params("", settings, "params");
  ASSERT_TRUE(params.ok());
  auto l = open_learner(name, {test::plugin_dir()}, std::move(params.value()));
  ASSERT_TRUE(l.ok()) << l.error();
  Learner& learner = *l.value().learner;
  ASSERT_TRUE(learner.reset({{"a", "b", "c"}, {"u", "v"}}, nullptr).ok());
  MapChannel channel;
  std::uint32_t seed = 5;
  auto uniform = [&seed] {
    seed = seed * 1664525u + 1013904223u;
    return static_cast<double>(seed >> 8) / static_cast<double>(1u << 24) * 2.0 - 1.0;
  };
  test::track_this_thread(true);
  long allocations = 0;
  double sink = 0;
  for (int round = 0; round < 20; ++round) {
    for (int k = 0; k < 100; ++k) {
      const double x[3] = {uniform(), uniform(), uniform()};
      const double y[2] = {std::sin(x[0]) + x[2], x[1] * x[0]};
      ASSERT_TRUE(learner.update(std::span<const double>(x, 3), std::span<const double>(y, 2)).ok());
    }
    ASSERT_TRUE(channel.publish(learner.snapshot()));
    // The RT side: take the newest snapshot, predict with everything it gives.
    test::reset_alloc_count();
    test::arm_alloc_counter(true);
    const LearnedMap* map = channel.acquire();
    for (int k = 0; k < 200 && map != nullptr; ++k) {
      const double x[3] = {0.01 * k - 1, 0.3, -0.2};
      double y[2], conf[2], J[6];
      map->predict(x, y, conf, map->has_jacobian() ? J : nullptr);
      sink += y[0] + conf[1];
    }
    test::arm_alloc_counter(false);
    allocations += test::alloc_count();
    ASSERT_NE(map, nullptr);
    EXPECT_EQ(map->stats().samples, static_cast<std::uint64_t>(100 * (round + 1)));
  }
  test::track_this_thread(false);
  EXPECT_EQ(allocations, 0) << name << ": the RT side allocated";
  EXPECT_TRUE(std::isfinite(sink));
}

TEST(LearnerRtSide, LwprAllocatesNothing) {
  rt_side_allocates_nothing("lwpr", {"init_D=25", "init_alpha=100", "w_gen=0.2"});
}

TEST(LearnerRtSide, IssgprAllocatesNothing) {
  rt_side_allocates_nothing("issgpr", {"features=200", "lengthscales=0.5", "noise=0.05"});
}

}  // namespace
}  // namespace handeye
