// The LWPR algorithm against the reference library's outputs, sample for
// sample (tests/data/lwpr).
#include "lwpr_model.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "cross_data.hpp"
#include "csv.hpp"
#include "support/test_paths.hpp"

namespace handeye::lwpr {
namespace {

using Table = std::vector<std::vector<double>>;

using cross::a1;
using cross::rows;

// A small LCG's draws in [0, 1): the same inputs on every standard library.
class Uniform {
 public:
  explicit Uniform(std::uint64_t seed) : state_(seed) {}
  double operator()() {
    state_ = state_ * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(state_ >> 11) / 9007199254740992.0;
  }

 private:
  std::uint64_t state_;
};

// A2: the full metric with meta-learning of its learning rates.
Parameters a2() {
  Parameters p = a1();
  p.init_D = {25, 0, 0, 25};
  p.diag_only = false;
  p.meta = true;
  p.meta_rate = 250;
  return p;
}

// Replays the reference's presentation order and checks the receptive
// fields after every epoch, then the grid predictions, confidence bounds
// and nMSE against the reference's.
void replay_matches_reference(const Parameters& p, const std::string& set, double nmse) {
  const Table train = rows("cross_train.csv");
  const Table order = rows("cross_order.csv");
  const Table trace = rows("cross_" + set + "_epoch_trace.csv");
  const Table grid = rows("cross_" + set + "_grid_pred.csv");
  ASSERT_EQ(train.size(), 500u);
  ASSERT_EQ(order.size(), 10000u);
  ASSERT_EQ(trace.size(), 20u);
  ASSERT_EQ(Model::validate(p), "");
  Model m(p);
  cross::replay(m, train, order, [&](std::size_t k) {
    if ((k + 1) % 500 == 0) {
      const std::size_t epoch = k / 500;
      ASSERT_EQ(m.receptive_fields(0), static_cast<std::size_t>(trace[epoch][2]))
          << set << ": receptive fields after epoch " << epoch + 1;
    }
  });
  if (::testing::Test::HasFatalFailure()) return;
  EXPECT_EQ(m.samples(), 10000u);
  for (const ReceptiveField& rf : m.sub_models()[0].rfs) EXPECT_EQ(rf.n_reg, 2);
  double worst_y = 0, worst_conf = 0;
  for (const auto& g : grid) {
    const double x[2] = {g[1], g[2]};
    double y = 0, conf = 0;
    m.predict(x, &y, &conf, 0.001);
    worst_y = std::max(worst_y, std::fabs(y - g[4]) / std::max(std::fabs(g[4]), 1e-300));
    worst_conf = std::max(worst_conf, std::fabs(conf - g[6]) / std::fabs(g[6]));
  }
  std::printf("%s: worst relative error: prediction %.3g, confidence %.3g\n", set.c_str(), worst_y,
              worst_conf);
  EXPECT_LT(worst_y, 1e-9) << set << ": grid predictions, relative";
  EXPECT_LT(worst_conf, 1e-9) << set << ": grid confidence bounds, relative";
  // The grid nMSE the reference reports (README).
  double se = 0, mean = 0;
  for (const auto& g : grid) mean += g[3];
  mean /= static_cast<double>(grid.size());
  double var = 0;
  for (const auto& g : grid) {
    const double x[2] = {g[1], g[2]};
    double y = 0;
    m.predict(x, &y, nullptr);
    se += (y - g[3]) * (y - g[3]);
    var += (g[3] - mean) * (g[3] - mean);
  }
  EXPECT_NEAR(se / var, nmse, 0.0001) << set;
}

// Paper A's Table II on the project's 6-in, 3-out hand-eye map
// (tests/data/handeye/handeye_map.csv: rows 0-999 train, 1000-1199 test),
// `diag` (diag_only, no meta) or `full` (full metric, meta-learning): the
// reference's presentation order, its receptive fields per output after
// every epoch, and its test predictions and bounds after epochs 1, 2, 5,
// 10 and 20. Projections are added here (the cross data never add one).
Parameters table2_6x3(bool full) {
  Parameters p;
  p.n_in = 6;
  p.n_out = 3;
  p.init_D.assign(36, 0.0);
  for (int i = 0; i < 6; ++i) p.init_D[static_cast<std::size_t>(i * 7)] = 50;
  p.init_alpha.assign(36, 250.0);
  p.w_gen = 0.2;
  p.diag_only = !full;
  p.meta = full;
  p.meta_rate = 250;
  return p;
}

void replay_6x3_matches_reference(bool full) {
  const std::string set = full ? "full" : "diag";
  auto map = read_csv(test::source_dir() + "/tests/data/handeye/handeye_map.csv");
  ASSERT_TRUE(map.ok()) << map.error();
  const Table& data = map.value().rows;
  const Table order = rows("handeye6x3_order.csv");
  const Table trace = rows("handeye6x3_" + set + "_epoch_trace.csv");
  ASSERT_GE(data.size(), 1200u);
  ASSERT_EQ(order.size(), 20000u);
  ASSERT_EQ(trace.size(), 20u);
  Model m(table2_6x3(full));
  for (std::size_t k = 0; k < order.size(); ++k) {
    const auto& row = data[static_cast<std::size_t>(order[k][1])];
    m.update(row.data(), row.data() + 6, nullptr);
    if ((k + 1) % 1000 != 0) continue;
    const int epoch = static_cast<int>(k / 1000) + 1;
    const auto& t = trace[static_cast<std::size_t>(epoch - 1)];
    int nreg = 0;
    for (int d = 0; d < 3; ++d) {
      for (const ReceptiveField& rf : m.sub_models()[static_cast<std::size_t>(d)].rfs) nreg += rf.n_reg;
    }
    const bool fields = m.receptive_fields(0) == static_cast<std::size_t>(t[2]) &&
                        m.receptive_fields(1) == static_cast<std::size_t>(t[3]) &&
                        m.receptive_fields(2) == static_cast<std::size_t>(t[4]) && nreg == static_cast<int>(t[5]);
    EXPECT_TRUE(fields) << set << " epoch " << epoch << ": receptive fields " << m.receptive_fields(0) << " "
                        << m.receptive_fields(1) << " " << m.receptive_fields(2) << " projections " << nreg
                        << ", the reference " << t[2] << " " << t[3] << " " << t[4] << " " << t[5];
    if (epoch != 1 && epoch != 2 && epoch != 5 && epoch != 10 && epoch != 20) continue;
    char name[64];
    std::snprintf(name, sizeof name, "handeye6x3_%s_test_pred_epoch%02d.csv", set.c_str(), epoch);
    const Table want = rows(name);
    ASSERT_EQ(want.size(), 200u) << name;
    double worst_y = 0, worst_conf = 0;
    for (const auto& w : want) {
      const auto& test_row = data[static_cast<std::size_t>(w[0])];
      double y[3], conf[3];
      m.predict(test_row.data(), y, conf, 0.001);
      for (int d = 0; d < 3; ++d) {
        const auto i = static_cast<std::size_t>(d);
        worst_y = std::max(worst_y, std::fabs(y[d] - w[1 + i]) / std::max(std::fabs(w[1 + i]), 1e-300));
        worst_conf = std::max(worst_conf, std::fabs(conf[d] - w[4 + i]) / std::max(std::fabs(w[4 + i]), 1e-300));
      }
    }
    std::printf("6x3 %s epoch %2d: worst relative deviation: prediction %.3g, bound %.3g\n", set.c_str(), epoch,
                worst_y, worst_conf);
    EXPECT_LT(worst_y, 1e-9) << set << " epoch " << epoch << ": test predictions, relative";
    EXPECT_LT(worst_conf, 1e-9) << set << " epoch " << epoch << ": confidence bounds, relative";
  }
}

TEST(Lwpr, ReplayOfTheHandEyeMapWithTheDiagonalMetricMatchesTheReference) {
  replay_6x3_matches_reference(false);
}

TEST(Lwpr, ReplayOfTheHandEyeMapWithTheFullMetricAndMetaLearningMatchesTheReference) {
  replay_6x3_matches_reference(true);
}

TEST(Lwpr, ReplayOfCrossA1MatchesTheReference) {
  replay_matches_reference(a1(), "A1", 0.0311);
}

TEST(Lwpr, ReplayOfCrossA2MatchesTheReference) {
  replay_matches_reference(a2(), "A2", 0.0293);
}

TEST(Lwpr, PredictWithoutReceptiveFieldsIsZeroWithAHugeBound) {
  Model m(a1());
  const double x[2] = {0.1, 0.2};
  double y = 1, conf = 0;
  EXPECT_EQ(m.predict(x, &y, &conf), 0.0);
  EXPECT_EQ(y, 0.0);
  EXPECT_EQ(conf, 1e20);
}

// The activation scan holds of each D its diagonal (every D diagonal), its
// upper triangle (every D symmetric) or all of it: each gives the
// quadratic form of that field's own D, to the bit, for the unrolled input
// counts and for the general loop.
TEST(Lwpr, EachFieldsActivationIsTheQuadraticFormOfItsOwnD) {
  for (const int n : {3, 7}) {
    const auto nn = static_cast<std::size_t>(n * n);
    std::vector<double> diagonal(nn, 0.0), symmetric(nn, 0.0), asymmetric(nn, 0.0);
    for (int c = 0; c < n; ++c) {
      for (int r = 0; r < n; ++r) {
        const auto k = static_cast<std::size_t>(r + c * n);
        const double d = r == c ? 20.0 + r : 0.0;
        diagonal[k] = d;
        symmetric[k] = d + (r == c ? 0.0 : 1.0 / (1 + r + c));
        asymmetric[k] = d + (r == c ? 0.0 : (r < c ? 1.5 : -0.5) / (1 + r + c));
      }
    }
    for (const auto* D : {&diagonal, &symmetric, &asymmetric}) {
      Parameters p;
      p.n_in = n;
      p.init_D = *D;
      p.update_D = false;
      p.diag_only = D == &diagonal;
      Model m(p);
      std::vector<double> c(static_cast<std::size_t>(n)), x(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) {
        c[static_cast<std::size_t>(i)] = 0.1 * i;
        x[static_cast<std::size_t>(i)] = 0.1 * i + 0.03 * ((i % 3) - 1) + 0.01;
      }
      const double y = 0.5;
      m.update(c.data(), &y, nullptr);  // the first field, centred on c with D
      double q = 0;
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const auto di = x[static_cast<std::size_t>(i)] - c[static_cast<std::size_t>(i)];
          const auto dj = x[static_cast<std::size_t>(j)] - c[static_cast<std::size_t>(j)];
          q += di * (*D)[static_cast<std::size_t>(i + j * n)] * dj;
        }
      }
      double out = 0;
      const char* kind = D == &diagonal ? "diagonal" : D == &symmetric ? "symmetric" : "asymmetric";
      EXPECT_EQ(m.predict(x.data(), &out, nullptr), std::exp(-0.5 * q)) << n << " inputs, " << kind << " D";
    }
  }
}

// Fields learning two at a time (the default) and one at a time give the
// same model to the bit: every update's output, every field's count,
// every prediction and bound, for the unrolled input counts and the
// general loop, the diagonal metric and the full one with meta-learning.
TEST(Lwpr, FieldsLearningInPairsGiveTheBitsOfOneAtATime) {
  Uniform uniform(12345);
  for (const int n : {2, 3, 5, 7}) {
    for (const bool full : {false, true}) {
      Parameters p;
      p.n_in = n;
      p.n_out = 2;
      const auto u = static_cast<std::size_t>(n);
      p.init_D.assign(u * u, 0.0);
      for (std::size_t i = 0; i < u; ++i) p.init_D[i * (u + 1)] = 30.0;
      p.init_alpha.assign(u * u, 100.0);
      p.w_gen = 0.2;
      p.diag_only = !full;
      p.meta = full;
      Model paired(p), single(p);
      single.learn_in_pairs(false);
      std::vector<double> x(u), probe(u);
      const int samples = n > 5 ? 1500 : 3000;
      for (int k = 0; k < samples; ++k) {
        double s = 0;
        for (std::size_t i = 0; i < u; ++i) {
          x[i] = uniform() - 0.5;
          s += (static_cast<double>(i) + 1) * x[i];
        }
        const double y[2] = {std::sin(3 * s), x[0] * x[u - 1] + 0.01 * (uniform() - 0.5)};
        double a[2], b[2];
        paired.update(x.data(), y, a);
        single.update(x.data(), y, b);
        for (int d = 0; d < 2; ++d) {
          ASSERT_EQ(std::bit_cast<std::uint64_t>(a[d]), std::bit_cast<std::uint64_t>(b[d]))
              << n << " inputs, " << (full ? "full" : "diagonal") << " metric, update " << k;
        }
      }
      for (int d = 0; d < 2; ++d) {
        ASSERT_EQ(paired.receptive_fields(d), single.receptive_fields(d));
        ASSERT_GT(paired.receptive_fields(d), 4U) << "too few fields to learn side by side";
      }
      for (int k = 0; k < 200; ++k) {
        for (std::size_t i = 0; i < u; ++i) probe[i] = uniform() - 0.5;
        double ya[2], ca[2], yb[2], cb[2];
        paired.predict(probe.data(), ya, ca);
        single.predict(probe.data(), yb, cb);
        for (int d = 0; d < 2; ++d) {
          ASSERT_EQ(std::bit_cast<std::uint64_t>(ya[d]), std::bit_cast<std::uint64_t>(yb[d]));
          ASSERT_EQ(std::bit_cast<std::uint64_t>(ca[d]), std::bit_cast<std::uint64_t>(cb[d]));
        }
      }
    }
  }
}

// The activation scan weighs each field by its own q: in every update,
// each field there before it keeps w = kernel(q) of its own centre and D
// (as they were before the update), where that is above the threshold at
// which a field learns, and 0 where not. Over both kernels, the unrolled
// input counts and the general loop, and field counts odd and even (the
// scan takes two blocks of fields at a time, and one at the end).
TEST(Lwpr, EveryFieldIsWeighedByItsOwnKernelInEachUpdate) {
  Uniform uniform(4242);
  for (const int n : {2, 6, 7}) {
    for (const Kernel kernel : {Kernel::gaussian, Kernel::bisquare}) {
      const char* kind = kernel == Kernel::gaussian ? "Gaussian" : "bisquare";
      Parameters p;
      p.n_in = n;
      p.kernel = kernel;
      const auto u = static_cast<std::size_t>(n);
      p.init_D.assign(u * u, 0.0);
      for (std::size_t i = 0; i < u; ++i) {
        for (std::size_t j = 0; j < u; ++j) p.init_D[i + j * u] = i == j ? (n < 4 ? 80.0 : 12.0) : 1.0 / static_cast<double>(2 + i + j);
      }
      p.diag_only = false;
      p.meta = true;
      p.w_gen = 0.3;
      Model m(p);
      std::vector<double> x(u);
      std::size_t most = 0, checked = 0;
      bool odd = false, even = false;
      for (int k = 0; k < 400; ++k) {
        for (std::size_t i = 0; i < u; ++i) x[i] = uniform() - 0.5;
        const double y = std::sin(2 * x[0]) + x[u - 1];
        const std::vector<ReceptiveField> before = m.sub_models()[0].rfs;
        m.update(x.data(), &y, nullptr);
        const SubModel& sm = m.sub_models()[0];
        ASSERT_GE(sm.rfs.size(), before.size()) << "no field is pruned with w_prune = 1";
        for (std::size_t f = 0; f < before.size(); ++f) {
          const ReceptiveField& rf = before[f];
          double q = 0;
          for (std::size_t i = 0; i < u; ++i) {
            for (std::size_t j = 0; j < u; ++j) q += (x[i] - rf.c[i]) * rf.D[i + j * u] * (x[j] - rf.c[j]);
          }
          const double w = kernel == Kernel::gaussian ? std::exp(-0.5 * q)
                                                      : (q < 4.0 ? (1.0 - 0.25 * q) * (1.0 - 0.25 * q) : 0.0);
          const double expected = w > 0.001 ? w : 0.0;
          ASSERT_EQ(std::bit_cast<std::uint64_t>(sm.w[f]), std::bit_cast<std::uint64_t>(expected))
              << n << " inputs, " << kind << " kernel, update " << k << ", field " << f << " of " << before.size();
          ++checked;
        }
        (before.size() % 2 == 1 ? odd : even) = true;
        most = std::max(most, before.size());
      }
      EXPECT_GT(most, 8U) << n << " inputs, " << kind << ": too few fields for two blocks at a time";
      EXPECT_TRUE(odd && even) << n << " inputs, " << kind;
      EXPECT_GT(checked, 2000U);
    }
  }
}

// The kernels' e^x is std::exp to the bit wherever they take it: the meta
// step's exp(b) for b in [-10, 10], the Gaussian kernel's exp(-q/2) for
// q >= 0 down to the subnormals and to zero; and beyond, overflow, infinities,
// NaN and the zeros, though the kernels never pass them.
TEST(Lwpr, ExpCoreGivesStdExpBits) {
#if defined(__GLIBC__) && defined(__x86_64__)
  EXPECT_TRUE(exp_core_in_use()) << "glibc on x86-64 has the exp core";
#endif
  Uniform uniform(7);
  auto same = [](double x) {
    return std::bit_cast<std::uint64_t>(exp_same_as_std(x)) == std::bit_cast<std::uint64_t>(std::exp(x));
  };
  for (int k = 0; k < 1000000; ++k) {
    const double b = -10.0 + 20.0 * uniform();
    const double q_half = -750.0 * uniform();
    ASSERT_TRUE(same(b)) << std::hexfloat << b;
    ASSERT_TRUE(same(q_half)) << std::hexfloat << q_half;
  }
  for (const double x : {-10.0, 10.0, 0.0, -0.0, -708.3964185322641, -745.1332191019411, -745.2, 709.782712893384,
                         710.0, 1e300, -1e300, std::numeric_limits<double>::infinity(),
                         -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::denorm_min()}) {
    EXPECT_TRUE(same(x)) << std::hexfloat << x;
    EXPECT_TRUE(same(std::nextafter(x, 0.0))) << std::hexfloat << x;
  }
  EXPECT_TRUE(std::isnan(exp_same_as_std(std::numeric_limits<double>::quiet_NaN())));
}

// The AVX kernels run the baseline's operations in its order, so a model
// learns and predicts the same to the bit on either: every update's
// output, every field count, and predictions with bounds and Jacobians,
// over input counts unrolled and general, both metrics and both kernels.
TEST(Lwpr, AvxAndBaselineKernelsGiveTheSameBits) {
  ASSERT_TRUE(Model::has_isa(Model::Isa::baseline));
  if (!Model::has_isa(Model::Isa::avx)) GTEST_SKIP() << "this build or CPU has no AVX";
  Uniform uniform(99);
  for (const int n : {2, 3, 6, 7}) {
    for (const int kind : {0, 1, 2}) {  // diagonal metric; full with meta-learning; the same, bisquare kernel
      const auto u = static_cast<std::size_t>(n);
      Parameters p;
      p.n_in = n;
      p.n_out = 2;
      p.init_D.assign(u * u, 0.0);
      for (std::size_t i = 0; i < u; ++i) {
        for (std::size_t j = 0; j < u; ++j) p.init_D[i + j * u] = i == j ? 30.0 : (kind == 0 ? 0.0 : 0.5);
      }
      p.w_gen = 0.2;
      p.w_prune = 0.9;
      p.diag_only = kind == 0;
      p.meta = kind != 0;
      if (kind == 2) p.kernel = Kernel::bisquare;
      Model base(p), avx(p);
      ASSERT_TRUE(base.use_isa(Model::Isa::baseline));
      ASSERT_TRUE(avx.use_isa(Model::Isa::avx));
      EXPECT_EQ(base.isa(), Model::Isa::baseline);
      EXPECT_EQ(avx.isa(), Model::Isa::avx);
      const std::string what = std::to_string(n) + " inputs, kind " + std::to_string(kind);
      std::vector<double> x(u);
      for (int k = 0; k < (n > 5 ? 1200 : 2500); ++k) {
        double s = 0;
        for (std::size_t i = 0; i < u; ++i) {
          x[i] = uniform() - 0.5;
          s += (static_cast<double>(i) + 1) * x[i];
        }
        const double y[2] = {std::sin(3 * s), x[0] * x[u - 1]};
        double a[2], b[2];
        base.update(x.data(), y, a);
        avx.update(x.data(), y, b);
        for (int d = 0; d < 2; ++d) {
          ASSERT_EQ(std::bit_cast<std::uint64_t>(a[d]), std::bit_cast<std::uint64_t>(b[d])) << what << ", update " << k;
        }
      }
      for (int d = 0; d < 2; ++d) {
        ASSERT_EQ(base.receptive_fields(d), avx.receptive_fields(d)) << what;
        ASSERT_GT(base.receptive_fields(d), 4U) << what << ": too few fields";
      }
      std::vector<double> Ja(2 * u), Jb(2 * u);
      for (int k = 0; k < 200; ++k) {
        for (std::size_t i = 0; i < u; ++i) x[i] = uniform() - 0.5;
        double ya[2], ca[2], yb[2], cb[2];
        ASSERT_EQ(base.predict(x.data(), ya, ca), avx.predict(x.data(), yb, cb)) << what;
        for (int d = 0; d < 2; ++d) {
          ASSERT_EQ(std::bit_cast<std::uint64_t>(ya[d]), std::bit_cast<std::uint64_t>(yb[d])) << what;
          ASSERT_EQ(std::bit_cast<std::uint64_t>(ca[d]), std::bit_cast<std::uint64_t>(cb[d])) << what;
        }
        base.predict_jacobian(x.data(), ya, Ja.data());
        avx.predict_jacobian(x.data(), yb, Jb.data());
        for (std::size_t i = 0; i < Ja.size(); ++i) {
          ASSERT_EQ(std::bit_cast<std::uint64_t>(Ja[i]), std::bit_cast<std::uint64_t>(Jb[i])) << what;
        }
      }
    }
  }
}

TEST(Lwpr, ParametersAreValidatedByName) {
  Parameters p = a1();
  p.init_D = {1, 2, 3};
  EXPECT_EQ(Model::validate(p), "init_D: needs n_in x n_in values");
  p = a1();
  p.w_gen = 1.5;
  EXPECT_EQ(Model::validate(p), "w_gen: must be in (0, 1)");
  p = a1();
  p.meta_rate = -1;
  EXPECT_EQ(Model::validate(p), "meta_rate: must be >= 0");
}

}  // namespace
}  // namespace handeye::lwpr

namespace handeye::lwpr {
namespace {

TEST(Lwpr, JacobianMatchesFiniteDifferences) {
  Parameters p = a1(2);
  p.norm_in = {2.0, 0.5};
  p.norm_out = {1.0, 3.0};
  Model m(p);
  std::uint32_t seed = 1;
  auto uniform = [&] {
    seed = seed * 1664525u + 1013904223u;
    return static_cast<double>(seed >> 8) / static_cast<double>(1u << 24) * 2.0 - 1.0;
  };
  for (int i = 0; i < 4000; ++i) {
    const double x[2] = {uniform(), uniform()};
    const double y[2] = {std::sin(2 * x[0]) + x[1] * x[1], 3 * std::exp(-2 * x[0] * x[1])};
    m.update(x, y, nullptr);
  }
  int checked = 0;
  for (int k = 0; k < 50; ++k) {
    const double x[2] = {0.9 * uniform(), 0.9 * uniform()};
    double y[2], J[4];
    m.predict_jacobian(x, y, J, 0.0);
    double y_plain[2];
    m.predict(x, y_plain, nullptr, 0.0);
    EXPECT_NEAR(y[0], y_plain[0], 1e-12);
    EXPECT_NEAR(y[1], y_plain[1], 1e-12);
    for (int j = 0; j < 2; ++j) {
      const double h = 1e-6;
      double xp[2] = {x[0], x[1]}, xm[2] = {x[0], x[1]};
      xp[j] += h;
      xm[j] -= h;
      double yp[2], ym[2];
      m.predict(xp, yp, nullptr, 0.0);
      m.predict(xm, ym, nullptr, 0.0);
      for (int i = 0; i < 2; ++i) {
        const double fd = (yp[i] - ym[i]) / (2 * h);
        EXPECT_NEAR(J[i + j * 2], fd, 1e-5 * (1 + std::fabs(fd))) << "dy" << i << "/dx" << j;
        ++checked;
      }
    }
  }
  EXPECT_EQ(checked, 200);
}

}  // namespace
}  // namespace handeye::lwpr
