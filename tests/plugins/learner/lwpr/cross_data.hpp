// The reference data the LWPR tests share (tests/data/lwpr/README.md): its
// files, the parameter set A1, and the replay of its presentation order.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "csv.hpp"
#include "lwpr_model.hpp"
#include "support/test_paths.hpp"

namespace handeye::lwpr::cross {

using Rows = std::vector<std::vector<double>>;

/// The rows of tests/data/lwpr/<name>; a read error fails the test.
inline Rows rows(const std::string& name) {
  auto t = handeye::read_csv(test::source_dir() + "/tests/data/lwpr/" + name);
  EXPECT_TRUE(t.ok()) << (t.ok() ? "" : t.error());
  return t.ok() ? t.value().rows : Rows{};
}

/// Set A1: the reference library's defaults but init_D = 50 I,
/// init_alpha = 250, w_gen = 0.2 (2 inputs; `n_out` outputs).
inline Parameters a1(int n_out = 1) {
  Parameters p;
  p.n_in = 2;
  p.n_out = n_out;
  p.init_D = {50, 0, 0, 50};
  p.init_alpha = {250, 250, 250, 250};
  p.w_gen = 0.2;
  return p;
}

/// One update per row of cross_order.csv (column 2: the training row), in
/// file order, on the noisy target; `each` runs after every update with
/// its index.
template <typename Each>
void replay(Model& m, const Rows& train, const Rows& order, Each each) {
  for (std::size_t k = 0; k < order.size(); ++k) {
    const auto& t = train[static_cast<std::size_t>(order[k][2])];
    const double x[2] = {t[1], t[2]}, y[1] = {t[3]};
    m.update(x, y, nullptr);
    each(k);
  }
}

inline void replay(Model& m, const Rows& train, const Rows& order) {
  replay(m, train, order, [](std::size_t) {});
}

}  // namespace handeye::lwpr::cross
