// Incremental Sparse Spectrum Gaussian Process Regression (Gijsberts and
// Metta 2013): a GP with a squared-exponential kernel approximated by D
// random Fourier features, solved exactly and incrementally as Bayesian
// linear regression in feature space. One global model shared by all
// outputs; no local models to grow, so memory and time per sample are fixed:
// O(D^2) per update, O(D) per prediction (O(D^2) with the confidence bound).
//
//   phi_k(x) = signal sqrt(2/D) cos(omega_k . x + b_k),  k < D
//   phi_D(x) = signal                      (a constant feature: the offset)
//   omega_k ~ N(0, diag(1/lengthscale^2)),  b_k ~ U[0, 2 pi)
//   A = noise^2 I + sum phi phi^T  (kept as its Cholesky factor R, R^T R = A)
//   w_j = A^-1 sum phi y_j;  y_j(x) = phi(x) . w_j
//   var(x) = noise^2 (1 + phi^T A^-1 phi)
//
// Thread contract: update() and solve() from one thread; a solved Model is
// read-only for predict(), which is const, allocation-free (for at most
// kMaxFeatures features) and safe from any number of threads.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace handeye::issgpr {

inline constexpr int kMaxFeatures = 2048;

struct Parameters {
  int n_in = 1;
  int n_out = 1;
  int features = 200;                ///< D random features (plus the constant one)
  std::vector<double> lengthscales;  ///< per input, input units; empty: 1
  double signal = 1.0;               ///< sigma_f
  double noise = 0.1;                ///< sigma_n, output units
  std::uint64_t seed = 1;            ///< draws omega and b
  std::vector<std::string> input_names, output_names;  ///< empty: x0.., y0..
};

class Model {
 public:
  /// @pre validate(p) is empty.
  explicit Model(Parameters p);
  static std::string validate(const Parameters& p);

  void update(const double* x, const double* y);
  /// Computes the weights from the statistics; predictions need it after
  /// updates (the plugin's snapshots are solved copies).
  void solve();
  bool solved() const noexcept { return solved_; }
  /// y: n_out; conf: n_out or null; J: n_out x n_in column-major or null.
  /// @pre solved()
  void predict(const double* x, double* y, double* conf, double* J) const noexcept;

  const Parameters& parameters() const noexcept { return p_; }
  std::uint64_t samples() const noexcept { return samples_; }
  std::size_t bytes() const noexcept;
  int features() const noexcept { return p_.features + 1; }

  std::string serialize() const;
  static std::unique_ptr<Model> deserialize(const std::string& bytes, const std::string& name,
                                            std::string& error);

  /// phi(x): features() values.
  void features_at(const double* x, double* phi) const noexcept;

 private:
  Parameters p_;
  int F_;                      // features including the constant one
  std::vector<double> omega_;  // D x n, row-major (feature k: omega_[k * n ..])
  std::vector<double> phase_;  // D
  std::vector<double> R_;      // F x F upper-triangular, row-major
  std::vector<double> B_;      // F x n_out: sum phi y
  std::vector<double> W_;      // F x n_out: the weights (after solve)
  std::vector<double> work_;   // F: update scratch
  std::uint64_t samples_ = 0;
  bool solved_ = true;
};

}  // namespace handeye::issgpr
