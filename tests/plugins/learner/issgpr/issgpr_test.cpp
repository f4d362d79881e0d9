// I-SSGPR against its definition: the incremental Cholesky solution equals
// the batch Bayesian linear regression in feature space; it learns, knows
// where it has not seen data, and its files are checked like LWPR's.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <vector>

#include "issgpr_model.hpp"

namespace handeye::issgpr {
namespace {

double target(double a, double b) {
  return std::sin(2 * a) * std::cos(b);
}

struct Lcg {
  std::uint32_t s = 11;
  double uniform() {
    s = s * 1664525u + 1013904223u;
    return static_cast<double>(s >> 8) / static_cast<double>(1u << 24) * 2.0 - 1.0;
  }
};

Parameters two_in() {
  Parameters p;
  p.n_in = 2;
  p.n_out = 2;
  p.features = 150;
  p.lengthscales = {0.4, 0.6};
  p.signal = 1.0;
  p.noise = 0.05;
  p.seed = 3;
  return p;
}

TEST(Issgpr, IncrementalEqualsTheBatchSolution) {
  Model m(two_in());
  Lcg rng;
  const int N = 400, F = m.features();
  Eigen::MatrixXd Phi(N, F), Y(N, 2);
  std::vector<double> phi(static_cast<std::size_t>(F));
  for (int k = 0; k < N; ++k) {
    const double x[2] = {rng.uniform(), rng.uniform()};
    const double y[2] = {target(x[0], x[1]), x[0] - 0.5 * x[1]};
    m.update(x, y);
    m.features_at(x, phi.data());
    for (int f = 0; f < F; ++f) Phi(k, f) = phi[static_cast<std::size_t>(f)];
    Y(k, 0) = y[0];
    Y(k, 1) = y[1];
  }
  m.solve();
  const double s2 = 0.05 * 0.05;
  const Eigen::MatrixXd A = Phi.transpose() * Phi + s2 * Eigen::MatrixXd::Identity(F, F);
  const Eigen::LLT<Eigen::MatrixXd> llt(A);
  const Eigen::MatrixXd W = llt.solve(Phi.transpose() * Y);
  double worst_y = 0, worst_conf = 0;
  for (int k = 0; k < 200; ++k) {
    const double x[2] = {rng.uniform() * 1.2, rng.uniform() * 1.2};
    m.features_at(x, phi.data());
    const Eigen::Map<const Eigen::VectorXd> p(phi.data(), F);
    double y[2], conf[2];
    m.predict(x, y, conf, nullptr);
    for (int j = 0; j < 2; ++j) {
      const double ref = p.dot(W.col(j));
      worst_y = std::max(worst_y, std::fabs(y[j] - ref) / std::max(1.0, std::fabs(ref)));
    }
    const double ref_sd = std::sqrt(s2 * (1.0 + p.dot(llt.solve(p))));
    worst_conf = std::max(worst_conf, std::fabs(conf[0] - ref_sd) / ref_sd);
    EXPECT_EQ(conf[0], conf[1]);
  }
  EXPECT_LT(worst_y, 1e-9);
  EXPECT_LT(worst_conf, 1e-9);
}

TEST(Issgpr, LearnsAndKnowsWhereItHasNotBeen) {
  Model m(two_in());
  Lcg rng;
  for (int k = 0; k < 3000; ++k) {
    const double x[2] = {rng.uniform(), rng.uniform()};
    const double y[2] = {target(x[0], x[1]) + 0.01 * rng.uniform(), x[0] - 0.5 * x[1]};
    m.update(x, y);
  }
  m.solve();
  double se = 0;
  for (int k = 0; k < 500; ++k) {
    const double x[2] = {rng.uniform() * 0.9, rng.uniform() * 0.9};
    double y[2];
    m.predict(x, y, nullptr, nullptr);
    se += (y[0] - target(x[0], x[1])) * (y[0] - target(x[0], x[1]));
  }
  EXPECT_LT(std::sqrt(se / 500), 0.03);
  const double inside[2] = {0.1, 0.2}, outside[2] = {4.0, -4.0};
  double y[2], conf_in[2], conf_out[2];
  m.predict(inside, y, conf_in, nullptr);
  m.predict(outside, y, conf_out, nullptr);
  EXPECT_LT(conf_in[0], 0.06);
  EXPECT_GT(conf_out[0], 3 * conf_in[0]);
}

TEST(Issgpr, JacobianMatchesFiniteDifferences) {
  Model m(two_in());
  Lcg rng;
  for (int k = 0; k < 500; ++k) {
    const double x[2] = {rng.uniform(), rng.uniform()};
    const double y[2] = {target(x[0], x[1]), x[0] * x[1]};
    m.update(x, y);
  }
  m.solve();
  for (int k = 0; k < 50; ++k) {
    const double x[2] = {rng.uniform() * 0.8, rng.uniform() * 0.8};
    double y[2], J[4];
    m.predict(x, y, nullptr, J);
    for (int i = 0; i < 2; ++i) {
      double xp[2] = {x[0], x[1]}, xm[2] = {x[0], x[1]};
      const double h = 1e-6;
      xp[i] += h;
      xm[i] -= h;
      double yp[2], ym[2];
      m.predict(xp, yp, nullptr, nullptr);
      m.predict(xm, ym, nullptr, nullptr);
      for (int j = 0; j < 2; ++j) {
        const double fd = (yp[j] - ym[j]) / (2 * h);
        EXPECT_NEAR(J[j + i * 2], fd, 1e-5 * std::max(1.0, std::fabs(fd)))
            << "dy" << j << "/dx" << i;
      }
    }
  }
}

TEST(Issgpr, FilesRoundTripAndBrokenOnesAreRefused) {
  Model m(two_in());
  Lcg rng;
  for (int k = 0; k < 300; ++k) {
    const double x[2] = {rng.uniform(), rng.uniform()};
    const double y[2] = {target(x[0], x[1]), 1.0};
    m.update(x, y);
  }
  m.solve();
  const std::string bytes = m.serialize();
  std::string error;
  auto back = Model::deserialize(bytes, "m.issgpr", error);
  ASSERT_NE(back, nullptr) << error;
  EXPECT_EQ(back->samples(), 300u);
  EXPECT_EQ(back->parameters().input_names, (std::vector<std::string>{"x0", "x1"}));
  for (int k = 0; k < 50; ++k) {
    const double x[2] = {rng.uniform(), rng.uniform()};
    double a[2], b[2], ca[2], cb[2];
    m.predict(x, a, ca, nullptr);
    back->predict(x, b, cb, nullptr);
    EXPECT_EQ(a[0], b[0]);
    EXPECT_EQ(a[1], b[1]);
    EXPECT_EQ(ca[0], cb[0]);
  }
  EXPECT_EQ(back->serialize(), bytes);
  for (std::size_t cut : {std::size_t{0}, std::size_t{10}, bytes.size() / 2, bytes.size() - 1}) {
    EXPECT_EQ(Model::deserialize(bytes.substr(0, cut), "m.issgpr", error), nullptr) << cut;
  }
  std::string bad = bytes;
  bad[bad.size() / 3] = static_cast<char>(bad[bad.size() / 3] ^ 4);
  EXPECT_EQ(Model::deserialize(bad, "m.issgpr", error), nullptr);
  EXPECT_EQ(error, "m.issgpr: checksum mismatch: the file is corrupted");
  EXPECT_EQ(Model::deserialize("HEYELWPR..........................", "x.lwpr", error), nullptr);
  EXPECT_EQ(error, "x.lwpr: not a handeye I-SSGPR model (no HEYESSGP header)");
}

TEST(Issgpr, ParametersAreValidatedByName) {
  Parameters p = two_in();
  p.features = 0;
  EXPECT_EQ(Model::validate(p), "features: must be in [1, 2047]");
  p = two_in();
  p.lengthscales = {1, 2, 3};
  EXPECT_EQ(Model::validate(p), "lengthscales: needs 1 or n_in values");
  p = two_in();
  p.noise = 0;
  EXPECT_EQ(Model::validate(p), "noise: must be > 0");
}

}  // namespace
}  // namespace handeye::issgpr
