// LWPR's predict never allocates; update allocates only to add a receptive
// field or a projection.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "cross_data.hpp"
#include "csv.hpp"
#include "lwpr_model.hpp"
#include "support/alloc_counter.hpp"
#include "support/test_paths.hpp"

namespace handeye::lwpr {
namespace {

TEST(LwprAllocation, PredictNeverAndUpdateOnlyWhenTheModelGrows) {
  const auto train = cross::rows("cross_train.csv");
  const auto order = cross::rows("cross_order.csv");
  ASSERT_EQ(order.size(), 10000u);
  Model m(cross::a1());
  test::track_this_thread(true);
  long growth_updates = 0, allocations_elsewhere = 0;
  for (const auto& o : order) {
    const auto& t = train[static_cast<std::size_t>(o[2])];
    const double x[2] = {t[1], t[2]}, y[1] = {t[3]};
    const std::size_t before = m.receptive_fields(0);
    test::reset_alloc_count();
    test::arm_alloc_counter(true);
    m.update(x, y, nullptr);
    test::arm_alloc_counter(false);
    if (m.receptive_fields(0) != before) {
      ++growth_updates;
    } else {
      allocations_elsewhere += test::alloc_count();
    }
  }
  EXPECT_EQ(allocations_elsewhere, 0) << "an update that added nothing allocated";
  EXPECT_EQ(growth_updates, 46) << "one update per receptive field added";
  test::reset_alloc_count();
  test::arm_alloc_counter(true);
  double sum = 0;
  for (int i = 0; i < 1000; ++i) {
    const double x[2] = {-1 + 0.002 * i, 0.3};
    double y = 0, conf = 0;
    m.predict(x, &y, &conf);
    double J[2];
    m.predict_jacobian(x, &y, J);
    sum += y + conf + J[0] * 0;
  }
  test::arm_alloc_counter(false);
  test::track_this_thread(false);
  EXPECT_EQ(test::alloc_count(), 0) << "predict or predict_jacobian allocated";
  EXPECT_GT(sum, 0);
}

}  // namespace
}  // namespace handeye::lwpr
