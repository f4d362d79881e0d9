#include "issgpr_model.hpp"

#include <array>
#include <cmath>

#include "handeye/binary_file.hpp"

namespace handeye::issgpr {
namespace {

constexpr char kMagic[9] = "HEYESSGP";
constexpr std::uint32_t kVersion = 1;
constexpr double kTwoPi = 6.283185307179586476925286766559;

// splitmix64: a small generator whose output is the same everywhere.
struct Random {
  std::uint64_t s;
  std::uint64_t next() noexcept {
    std::uint64_t z = (s += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  double uniform() noexcept { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double normal() noexcept {  // Box-Muller
    double u = 0;
    while (u <= 0) u = uniform();
    return std::sqrt(-2.0 * std::log(u)) * std::cos(kTwoPi * uniform());
  }
};

void default_names(std::vector<std::string>& names, int n, char letter) {
  if (!names.empty()) return;
  for (int i = 0; i < n; ++i) {
    std::string name(1, letter);
    name.append(std::to_string(i));
    names.push_back(std::move(name));
  }
}

}  // namespace

std::string Model::validate(const Parameters& p) {
  if (p.n_in < 1) return "n_in: must be at least 1";
  if (p.n_out < 1) return "n_out: must be at least 1";
  if (p.features < 1 || p.features > kMaxFeatures - 1) {
    return "features: must be in [1, " + std::to_string(kMaxFeatures - 1) + "]";
  }
  if (!p.lengthscales.empty() && p.lengthscales.size() != static_cast<std::size_t>(p.n_in)) {
    return "lengthscales: needs 1 or n_in values";
  }
  for (double l : p.lengthscales) {
    if (!(l > 0) || !std::isfinite(l)) return "lengthscales: every value must be > 0";
  }
  if (!(p.signal > 0) || !std::isfinite(p.signal)) return "signal: must be > 0";
  if (!(p.noise > 0) || !std::isfinite(p.noise)) return "noise: must be > 0";
  if (!p.input_names.empty() && p.input_names.size() != static_cast<std::size_t>(p.n_in))
    return "input names: needs n_in names";
  if (!p.output_names.empty() && p.output_names.size() != static_cast<std::size_t>(p.n_out))
    return "output names: needs n_out names";
  return {};
}

Model::Model(Parameters p) : p_(std::move(p)), F_(p_.features + 1) {
  const auto n = static_cast<std::size_t>(p_.n_in);
  const auto D = static_cast<std::size_t>(p_.features);
  const auto F = static_cast<std::size_t>(F_);
  if (p_.lengthscales.empty()) p_.lengthscales.assign(n, 1.0);
  default_names(p_.input_names, p_.n_in, 'x');
  default_names(p_.output_names, p_.n_out, 'y');
  Random rng{p_.seed};
  omega_.resize(D * n);
  phase_.resize(D);
  for (std::size_t k = 0; k < D; ++k) {
    for (std::size_t i = 0; i < n; ++i) omega_[k * n + i] = rng.normal() / p_.lengthscales[i];
    phase_[k] = kTwoPi * rng.uniform();
  }
  R_.assign(F * F, 0.0);
  for (std::size_t k = 0; k < F; ++k) R_[k * F + k] = p_.noise;
  B_.assign(F * static_cast<std::size_t>(p_.n_out), 0.0);
  W_.assign(B_.size(), 0.0);
  work_.resize(F);
}

void Model::features_at(const double* x, double* phi) const noexcept {
  const int n = p_.n_in;
  const double scale = p_.signal * std::sqrt(2.0 / p_.features);
  for (int k = 0; k < p_.features; ++k) {
    const double* w = &omega_[static_cast<std::size_t>(k) * static_cast<std::size_t>(n)];
    double a = phase_[static_cast<std::size_t>(k)];
    for (int i = 0; i < n; ++i) a += w[i] * x[i];
    phi[k] = scale * std::cos(a);
  }
  phi[p_.features] = p_.signal;
}

void Model::update(const double* x, const double* y) {
  const auto F = static_cast<std::size_t>(F_);
  const auto m = static_cast<std::size_t>(p_.n_out);
  double* v = work_.data();
  features_at(x, v);
  for (std::size_t k = 0; k < F; ++k) {
    for (std::size_t j = 0; j < m; ++j) B_[k * m + j] += v[k] * y[j];
  }
  // Rank-one update of the Cholesky factor: RᵀR + v vᵀ.
  for (std::size_t k = 0; k < F; ++k) {
    double* row = &R_[k * F];
    const double rkk = row[k];
    const double r = std::hypot(rkk, v[k]);
    const double c = r / rkk, s = v[k] / rkk;
    row[k] = r;
    for (std::size_t j = k + 1; j < F; ++j) {
      row[j] = (row[j] + s * v[j]) / c;
      v[j] = c * v[j] - s * row[j];
    }
  }
  ++samples_;
  solved_ = false;
}

void Model::solve() {
  const auto F = static_cast<std::size_t>(F_);
  const auto m = static_cast<std::size_t>(p_.n_out);
  // A w = b: Rᵀ z = b (forward), then R w = z (backward), per output.
  for (std::size_t j = 0; j < m; ++j) {
    double* z = work_.data();
    for (std::size_t k = 0; k < F; ++k) {
      double t = B_[k * m + j];
      for (std::size_t i = 0; i < k; ++i) t -= R_[i * F + k] * z[i];
      z[k] = t / R_[k * F + k];
    }
    for (std::size_t k = F; k-- > 0;) {
      double t = z[k];
      for (std::size_t i = k + 1; i < F; ++i) t -= R_[k * F + i] * W_[i * m + j];
      W_[k * m + j] = t / R_[k * F + k];
    }
  }
  solved_ = true;
}

void Model::predict(const double* x, double* y, double* conf, double* J) const noexcept {
  std::array<double, kMaxFeatures> phi;
  features_at(x, phi.data());
  const auto F = static_cast<std::size_t>(F_);
  const auto m = static_cast<std::size_t>(p_.n_out);
  for (std::size_t j = 0; j < m; ++j) {
    double s = 0;
    for (std::size_t k = 0; k < F; ++k) s += phi[k] * W_[k * m + j];
    y[j] = s;
  }
  if (conf != nullptr) {
    // v = R⁻ᵀ phi, in place: var = noise² (1 + vᵀv).
    double vv = 0;
    for (std::size_t k = 0; k < F; ++k) {
      double t = phi[k];
      for (std::size_t i = 0; i < k; ++i) t -= R_[i * F + k] * phi[i];
      phi[k] = t / R_[k * F + k];
      vv += phi[k] * phi[k];
    }
    const double sd = p_.noise * std::sqrt(1.0 + vv);
    for (std::size_t j = 0; j < m; ++j) conf[j] = sd;
  }
  if (J != nullptr) {
    // dphi_k/dx_i = -scale sin(omega_k . x + b_k) omega_ki.
    const int n = p_.n_in;
    const double scale = p_.signal * std::sqrt(2.0 / p_.features);
    for (std::size_t idx = 0; idx < m * static_cast<std::size_t>(n); ++idx) J[idx] = 0;
    for (int k = 0; k < p_.features; ++k) {
      const double* w = &omega_[static_cast<std::size_t>(k) * static_cast<std::size_t>(n)];
      double a = phase_[static_cast<std::size_t>(k)];
      for (int i = 0; i < n; ++i) a += w[i] * x[i];
      const double ds = -scale * std::sin(a);
      for (std::size_t j = 0; j < m; ++j) {
        const double g = ds * W_[static_cast<std::size_t>(k) * m + j];
        for (int i = 0; i < n; ++i) J[j + static_cast<std::size_t>(i) * m] += g * w[i];
      }
    }
  }
}

std::size_t Model::bytes() const noexcept {
  return (omega_.capacity() + phase_.capacity() + R_.capacity() + B_.capacity() + W_.capacity() +
          work_.capacity()) *
         sizeof(double);
}

std::string Model::serialize() const {
  ByteWriter w;
  w.u32(static_cast<std::uint32_t>(p_.n_in));
  w.u32(static_cast<std::uint32_t>(p_.n_out));
  w.u32(static_cast<std::uint32_t>(p_.features));
  w.f64s(p_.lengthscales);
  w.f64(p_.signal);
  w.f64(p_.noise);
  w.u64(p_.seed);
  for (const auto& s : p_.input_names) w.str(s);
  for (const auto& s : p_.output_names) w.str(s);
  w.u64(samples_);
  w.f64s(R_);
  w.f64s(B_);
  return frame_file(kMagic, kVersion, w.bytes());
}

std::unique_ptr<Model> Model::deserialize(const std::string& bytes, const std::string& name,
                                          std::string& error) {
  auto fail = [&](const std::string& what) -> std::unique_ptr<Model> {
    error = name + ": " + what;
    return nullptr;
  };
  if (const std::string bad = check_frame(bytes, kMagic, kVersion, "a handeye I-SSGPR model");
      !bad.empty()) {
    return fail(bad);
  }
  ByteReader r(bytes, kFrameHeader, bytes.size() - 4);
  Parameters p;
  const std::uint32_t n_in = r.u32(), n_out = r.u32(), features = r.u32();
  if (!r.ok() || n_in < 1 || n_in > 4096 || n_out < 1 || n_out > 4096 || features < 1 ||
      features > static_cast<std::uint32_t>(kMaxFeatures - 1)) {
    return fail("implausible dimensions " + std::to_string(n_in) + " x " + std::to_string(n_out) +
                " with " + std::to_string(features) + " features");
  }
  p.n_in = static_cast<int>(n_in);
  p.n_out = static_cast<int>(n_out);
  p.features = static_cast<int>(features);
  p.lengthscales = r.f64s(n_in);
  p.signal = r.f64();
  p.noise = r.f64();
  p.seed = r.u64();
  for (std::uint32_t i = 0; i < n_in; ++i) p.input_names.push_back(r.str());
  for (std::uint32_t i = 0; i < n_out; ++i) p.output_names.push_back(r.str());
  if (!r.ok()) return fail("ends inside the parameters");
  if (const std::string bad = validate(p); !bad.empty()) return fail("parameters: " + bad);
  auto m = std::make_unique<Model>(std::move(p));
  m->samples_ = r.u64();
  const std::size_t F = features + 1;
  std::vector<double> R = r.f64s(F * F), B = r.f64s(F * n_out);
  if (!r.ok()) return fail("ends inside the statistics");
  if (r.left() != 0) return fail(std::to_string(r.left()) + " unexpected bytes after the model");
  for (std::size_t k = 0; k < F; ++k) {
    if (!(R[k * F + k] > 0))
      return fail("the Cholesky factor's diagonal is not positive at " + std::to_string(k));
  }
  m->R_ = std::move(R);
  m->B_ = std::move(B);
  m->solve();
  return m;
}

}  // namespace handeye::issgpr
