#include "lwpr_model.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <type_traits>
#include <utility>

#ifdef __SSE2__
#include <emmintrin.h>
#endif

// The kernels' helpers (lwpr_kernels.inc) are always inlined, so that
// they take the instruction set of the kernel they are in; rebuild_D and
// max_abs are left to the compiler (forced inline, they made the baseline
// full-metric step 15 % slower, and the AVX one no faster).
#define HANDEYE_LWPR_HELPER __attribute__((always_inline)) inline

// glibc's exp is a wrapper: it calls the core, then sets errno where the
// result overflows or underflows, and returns the core's value unchanged.
// The core alone is exported as __exp_finite (which -ffinite-math-only
// called until glibc 2.31, kept for the binaries built then: a compat
// symbol, which a static libm lacks). Nothing here reads errno, so the
// kernels call the core: the same bits (Lwpr.ExpCoreGivesStdExpBits), in
// 55-60 % of the time per call here. An update with meta-learning makes
// one call per element of M that learns, per field that learns: about 950
// per update on the 6-in/3-out map with the full metric. Taken on x86-64,
// where it was measured; elsewhere std::exp.
#if defined(__GLIBC__) && defined(__x86_64__) && !defined(HANDEYE_LWPR_NO_EXP_CORE)
#define HANDEYE_LWPR_EXP_CORE 1
extern "C" double handeye_lwpr_exp_core(double x) noexcept;
__asm__(".symver handeye_lwpr_exp_core,__exp_finite@GLIBC_2.15");
#else
#define HANDEYE_LWPR_EXP_CORE 0
#endif

namespace handeye::lwpr {
namespace {

// e^x, std::exp's bits (see above).
HANDEYE_LWPR_HELPER double expo(double x) noexcept {
#if HANDEYE_LWPR_EXP_CORE
  return handeye_lwpr_exp_core(x);
#else
  return std::exp(x);
#endif
}

constexpr double kUpdateThreshold = 0.001;  // activation below which an RF does not learn

// kLanes doubles, one RF's value each, element-wise arithmetic (GCC's vector
// extension: SIMD where the target has it, scalar code where not).
constexpr int kLanes = Model::kLanes;
using Lanes = double __attribute__((vector_size(kLanes * sizeof(double))));

// Upper-triangular M with MᵀM = D (column-major, n x n).
std::vector<double> cholesky_upper(const std::vector<double>& D, int n) {
  std::vector<double> M(static_cast<std::size_t>(n * n), 0.0);
  auto at = [n](int r, int c) {
    return static_cast<std::size_t>(r) + static_cast<std::size_t>(c) * static_cast<std::size_t>(n);
  };
  for (int i = 0; i < n; ++i) {
    double d = D[at(i, i)];
    for (int k = 0; k < i; ++k) d -= M[at(k, i)] * M[at(k, i)];
    M[at(i, i)] = std::sqrt(std::max(d, 0.0));
    for (int j = i + 1; j < n; ++j) {
      double v = D[at(i, j)];
      for (int k = 0; k < i; ++k) v -= M[at(k, i)] * M[at(k, j)];
      M[at(i, j)] = M[at(i, i)] > 0 ? v / M[at(i, i)] : 0.0;
    }
  }
  return M;
}

// D = MᵀM. D is symmetric and each of its entries sums the same products
// in the same order as its mirror, so the upper triangle is computed and
// mirrored. With a diagonal M (diag_only from a diagonal init_D, which stays
// diagonal) only the diagonal changes; its entries are the sums the full
// product makes, less terms that are zero.
template <int N>
inline void rebuild_D(ReceptiveField& rf, int n_rt, bool diagonal) noexcept {
  const int n = N > 0 ? N : n_rt;
  const double* M = rf.M.data();
  double* D = rf.D.data();
  if (diagonal) {
    for (int i = 0; i < n; ++i) D[i + i * n] = M[i + i * n] * M[i + i * n];
    return;
  }
#pragma GCC unroll 8
  for (int j = 0; j < n; ++j) {
#pragma GCC unroll 8
    for (int i = 0; i <= j; ++i) {
      double v = 0;
#pragma GCC unroll 8
      for (int k = 0; k <= i; ++k) v += M[k + i * n] * M[k + j * n];
      D[i + j * n] = v;
      D[j + i * n] = v;
    }
  }
}

// The largest |m| in a. Max is exact in any order (NaN is passed over in
// any order too), so lanes are taken.
inline double max_abs(const double* a, int count) noexcept {
  int k = 0;
  double m = 0;
#ifdef __SSE2__
  const __m128d sign = _mm_set1_pd(-0.0);
  __m128d m0 = _mm_setzero_pd(), m1 = _mm_setzero_pd();
  for (; k + 3 < count; k += 4) {
    m0 = _mm_max_pd(_mm_andnot_pd(sign, _mm_loadu_pd(a + k)), m0);
    m1 = _mm_max_pd(_mm_andnot_pd(sign, _mm_loadu_pd(a + k + 2)), m1);
  }
  double lanes[2];
  _mm_storeu_pd(lanes, _mm_max_pd(m0, m1));
  m = std::max(lanes[0], lanes[1]);
#endif
  for (; k < count; ++k) m = std::max(m, std::fabs(a[k]));
  return m;
}

// √v of v > 0, correctly rounded as std::sqrt, without the call std::sqrt
// keeps for a negative v (to set errno), which makes the compiler reload
// the fields' array pointers after it.
HANDEYE_LWPR_HELPER double root(double v) noexcept {
#ifdef __SSE2__
  return _mm_cvtsd_f64(_mm_sqrt_sd(_mm_setzero_pd(), _mm_set_sd(v)));
#else
  return std::sqrt(v);
#endif
}

// Two doubles, element-wise (SSE2 or NEON where there is one).
using Pair = double __attribute__((vector_size(2 * sizeof(double))));

// √ of each lane, each correctly rounded as std::sqrt.
HANDEYE_LWPR_HELPER Pair root2(Pair v) noexcept {
#ifdef __SSE2__
  return Pair(_mm_sqrt_pd(__m128d(v)));
#else
  return Pair{std::sqrt(v[0]), std::sqrt(v[1])};
#endif
}

// V (double, or Pair: two neighbours) at p, and back. A pair is accessed
// as a vector of doubles aligned as a double (not through memcpy, whose
// any-type access makes the compiler reload every array pointer after a
// store). Clang keeps the lowered alignment only in a typedef.
typedef double PairAtDouble __attribute__((vector_size(2 * sizeof(double)), aligned(alignof(double))));
static_assert(alignof(PairAtDouble) == alignof(double));
template <class V>
struct Unaligned {
  using type = V;
};
template <>
struct Unaligned<Pair> {
  using type = PairAtDouble;
};
template <class V>
HANDEYE_LWPR_HELPER V load(const double* p) noexcept {
  return *reinterpret_cast<const typename Unaligned<V>::type*>(p);
}
template <class V>
HANDEYE_LWPR_HELPER void store(double* p, V v) noexcept {
  *reinterpret_cast<typename Unaligned<V>::type*>(p) = v;
}
// std::max(a, b) and std::min(a, b), lane-wise: the same comparison, so the
// same operand where one is NaN or both are zeros.
template <class V>
HANDEYE_LWPR_HELPER V max_of(V a, V b) noexcept {
#ifdef __SSE2__
  // maxpd(x, y) is x > y ? x : y: one instruction where GCC's vector
  // select takes four.
  if constexpr (sizeof(V) == sizeof(__m128d)) return V(_mm_max_pd(__m128d(b), __m128d(a)));
#endif
  return a < b ? b : a;
}
template <class V>
HANDEYE_LWPR_HELPER V min_of(V a, V b) noexcept {
#ifdef __SSE2__
  if constexpr (sizeof(V) == sizeof(__m128d)) return V(_mm_min_pd(__m128d(b), __m128d(a)));
#endif
  return b < a ? b : a;
}
// clamp(v, lo, hi) for v that is not NaN (and NaN stays NaN): two min/max
// instructions where std::clamp branches.
template <class V>
HANDEYE_LWPR_HELPER V clamp_to(V v, double lo, double hi) noexcept {
  return min_of<V>(max_of<V>(v, V{} + lo), V{} + hi);
}

// The elements of M that learn: those on and above the diagonal, or the
// diagonal alone (`diagonal`). each.template operator()<V>(k) for each: V
// is Pair for elements k and k + 1 (neighbours in one column), double for
// one element.
template <int N, class Each>
HANDEYE_LWPR_HELPER void for_learning(int n_rt, bool diagonal, Each each) noexcept {
  const int n = N > 0 ? N : n_rt;
  if (diagonal) {
#pragma GCC unroll 8
    for (int c = 0; c < n; ++c) each.template operator()<double>(c + c * n);
    return;
  }
#pragma GCC unroll 8
  for (int c = 0; c < n; ++c) {
    int a = 0;
#pragma GCC unroll 8
    for (; a + 1 <= c; a += 2) each.template operator()<Pair>(a + c * n);
    if (a == c) each.template operator()<double>(a + c * n);
  }
}

// f.template operator()<V>(i) over i in [0, n): V is Pair for i and i + 1,
// double for a last odd one. For element-wise loops (no sums across i),
// whose lanes round as the scalar would.
template <int N, class F>
HANDEYE_LWPR_HELPER void each_lane(int n_rt, F f) noexcept {
  const int n = N > 0 ? N : n_rt;
  int i = 0;
#pragma GCC unroll 8
  for (; i + 1 < n; i += 2) f.template operator()<Pair>(i);
  if (i < n) f.template operator()<double>(i);
}

// The step on the elements `elements` visits (elements(f): f for each, as
// for_learning). g: dJ/dM, d2J: with meta the second derivative, both laid
// out as M. With meta, incremental delta-bar-delta on b = log α first, then
// the gradient step, or α halved where the step would exceed a tenth of M's
// largest element (the test is signed, as the reference's). An element
// depends on its own values alone, so each pass may run over all of them
// (the exp calls then run back to back) and two neighbours may take a pass
// side by side: each lane rounds as the scalar would. mt: meta_rate ·
// trans_mul.
template <class Elements>
HANDEYE_LWPR_HELPER void element_steps(ReceptiveField& rf, Elements elements, const double* g, const double* d2J, bool meta,
                          double mt, double trans_mul, double max_M) noexcept {
  double* M = rf.M.data();
  double* alpha = rf.alpha.data();
  if (meta) {
    double* b = rf.b.data();
    double* h = rf.h.data();
    elements([&]<class V>(int k) {
      const V step = clamp_to<V>(mt * load<V>(g + k) * load<V>(h + k), -0.1, 0.1);
      store<V>(b + k, clamp_to<V>(load<V>(b + k) - step, -10.0, 10.0));
    });
    elements([&]<class V>(int k) {
      if constexpr (sizeof(V) > sizeof(double)) {
        store<V>(alpha + k, V{expo(b[k]), expo(b[k + 1])});  // one store: the pass below loads the pair
      } else {
        alpha[k] = expo(b[k]);
      }
    });
    elements([&]<class V>(int k) {
      const V a = load<V>(alpha + k);
      const V decay = max_of<V>(V{}, V{} + 1.0 - a * load<V>(d2J + k) * trans_mul);  // std::max(0.0, ...)
      store<V>(h + k, load<V>(h + k) * decay - a * load<V>(g + k) * trans_mul);
    });
  }
  const double limit = 0.1 * max_M;
  elements([&]<class V>(int k) {
    const V a = load<V>(alpha + k);
    const V m = load<V>(M + k);
    const V delta = a * trans_mul * load<V>(g + k);
    if constexpr (sizeof(V) > sizeof(double)) {
      const auto over = delta > limit;
      store<V>(alpha + k, over ? a * 0.5 : a);
      store<V>(M + k, over ? m : m - delta);
    } else if (delta > limit) {
      alpha[k] = a * 0.5;
    } else {
      M[k] = m - delta;
    }
  });
}

bool symmetric(const std::vector<double>& a, int n) {
  for (std::size_t c = 0; c < static_cast<std::size_t>(n); ++c) {
    for (std::size_t r = 0; r < c; ++r) {
      // Bitwise: the packed upper triangle stands for the lower one.
      const auto u = static_cast<std::size_t>(n);
      if (std::bit_cast<std::uint64_t>(a[r + c * u]) != std::bit_cast<std::uint64_t>(a[c + r * u])) return false;
    }
  }
  return true;
}

// D_ij's place in a packed upper triangle (column-major, i <= j).
constexpr int upper_index(int i, int j) noexcept { return i + j * (j + 1) / 2; }

// Values per RF in the packed array: its centre and D's packed part.
std::size_t packed_values(Model::Packing packing, int n) noexcept {
  const auto u = static_cast<std::size_t>(n);
  switch (packing) {
    case Model::Packing::diagonal: return 2 * u;
    case Model::Packing::upper: return u + u * (u + 1) / 2;
    case Model::Packing::full: break;
  }
  return u + u * u;
}

bool off_diagonal_zero(const std::vector<double>& a, int n) {
  for (int c = 0; c < n; ++c) {
    for (int r = 0; r < n; ++r) {
      if (r != c && a[static_cast<std::size_t>(r) + static_cast<std::size_t>(c) * static_cast<std::size_t>(n)] != 0.0)
        return false;
    }
  }
  return true;
}

}  // namespace

std::string Model::validate(const Parameters& p) {
  if (p.n_in < 1) return "n_in: must be at least 1";
  if (p.n_out < 1) return "n_out: must be at least 1";
  const auto nn = static_cast<std::size_t>(p.n_in) * static_cast<std::size_t>(p.n_in);
  if (!p.init_D.empty() && p.init_D.size() != nn) return "init_D: needs n_in x n_in values";
  if (!p.init_alpha.empty() && p.init_alpha.size() != nn)
    return "init_alpha: needs n_in x n_in values";
  if (!p.norm_in.empty() && p.norm_in.size() != static_cast<std::size_t>(p.n_in))
    return "norm_in: needs n_in values";
  if (!p.norm_out.empty() && p.norm_out.size() != static_cast<std::size_t>(p.n_out))
    return "norm_out: needs n_out values";
  if (!p.input_names.empty() && p.input_names.size() != static_cast<std::size_t>(p.n_in))
    return "input names: needs n_in names";
  if (!p.output_names.empty() && p.output_names.size() != static_cast<std::size_t>(p.n_out))
    return "output names: needs n_out names";
  if (!(p.w_gen > 0 && p.w_gen < 1)) return "w_gen: must be in (0, 1)";
  if (!(p.init_lambda > 0 && p.init_lambda <= 1)) return "init_lambda: must be in (0, 1]";
  if (!(p.final_lambda > 0 && p.final_lambda <= 1)) return "final_lambda: must be in (0, 1]";
  if (!(p.tau_lambda >= 0 && p.tau_lambda <= 1)) return "tau_lambda: must be in [0, 1]";
  if (!(p.init_S2 > 0)) return "init_S2: must be > 0";
  if (!(p.meta_rate >= 0)) return "meta_rate: must be >= 0";
  if (!(p.penalty >= 0)) return "penalty: must be >= 0";
  return {};
}

Model::Model(Parameters p) : p_(std::move(p)), n_(p_.n_in) {
  const auto nn = static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_);
  if (p_.init_D.empty()) {
    p_.init_D.assign(nn, 0.0);
    for (int i = 0; i < n_; ++i)
      p_.init_D[static_cast<std::size_t>(i) * static_cast<std::size_t>(n_ + 1)] = 25.0;
  }
  if (p_.init_alpha.empty()) p_.init_alpha.assign(nn, 50.0);
  if (p_.norm_in.empty()) p_.norm_in.assign(static_cast<std::size_t>(n_), 1.0);
  if (p_.norm_out.empty()) p_.norm_out.assign(static_cast<std::size_t>(p_.n_out), 1.0);
  auto default_names = [](std::vector<std::string>& names, int n, char letter) {
    if (!names.empty()) return;
    for (int i = 0; i < n; ++i) {
      std::string name(1, letter);
      name.append(std::to_string(i));
      names.push_back(std::move(name));
    }
  };
  default_names(p_.input_names, n_, 'x');
  default_names(p_.output_names, p_.n_out, 'y');
  init_M_ = cholesky_upper(p_.init_D, n_);
  penalty_ = p_.penalty / n_;
  diagonal_ = p_.diag_only && off_diagonal_zero(p_.init_D, n_) && off_diagonal_zero(init_M_, n_);
  symmetric_ = symmetric(p_.init_D, n_);
  packing_ = packing();
  stride_ = packed_values(packing_, n_);
  // In update, activations matter only above the update threshold, the
  // parent test (0.1 w_gen) and the pruning test (w_prune): below all three
  // the exponential is not taken.
  q_update_ = skip_beyond(std::min({kUpdateThreshold, 0.1 * p_.w_gen, p_.w_prune}));
  sub_.resize(static_cast<std::size_t>(p_.n_out));
  xn_.resize(static_cast<std::size_t>(n_));
  xmz_.resize(static_cast<std::size_t>(n_));
  dx_.resize(static_cast<std::size_t>(n_));
  res_.resize(static_cast<std::size_t>(n_));
  metric_scratch_.resize(static_cast<std::size_t>(n_) * (8 + 2 * static_cast<std::size_t>(n_)));
  reserve_scratch(2);
  reserve_active(1);
  isa_ = best_isa();
}

Model::Model(Parameters p, std::vector<SubModel> sub_models, std::uint64_t samples)
    : Model(std::move(p)) {
  sub_ = std::move(sub_models);
  n_data_ = samples;
  for (const SubModel& sm : sub_) {
    for (const ReceptiveField& rf : sm.rfs) {
      if (!off_diagonal_zero(rf.D, n_) || !off_diagonal_zero(rf.M, n_)) diagonal_ = false;
      if (!symmetric(rf.D, n_)) symmetric_ = false;
    }
  }
  packing_ = packing();
  stride_ = packed_values(packing_, n_);
  for (SubModel& sm : sub_) {
    for (const ReceptiveField& rf : sm.rfs) reserve_scratch(rf.n_reg);
    sm.packed.clear();
    resize_packed(sm);
    for (std::size_t i = 0; i < sm.rfs.size(); ++i) pack(sm, i);
    if (sm.w.size() != sm.rfs.size()) sm.w.assign(sm.rfs.size(), 0.0);
    reserve_active(sm.rfs.size());
  }
}

void Model::reserve_active(std::size_t count) {
  if (active_.size() >= count) return;
  active_.resize(count);
  active_w_.resize(count);
  active_yp_.resize(count);
  near_.resize(count);
  q_.resize(count + static_cast<std::size_t>(2 * kLanes));  // whole blocks of two
}

void Model::reserve_scratch(int n_reg) {
  const auto R = static_cast<std::size_t>(std::max(n_reg, 2));
  if (e_cv_.size() >= R) return;
  z_.resize(R * static_cast<std::size_t>(n_));
  e_cv_.resize(R);
  ps_.resize(2 * R);
  ok_.resize(R);
  pair_scratch_.resize(2 * (9 * static_cast<std::size_t>(n_) + R * static_cast<std::size_t>(n_) + 3 * R +
                           2 * static_cast<std::size_t>(n_) * static_cast<std::size_t>(n_)));
}

namespace {

// q = (x - c)ᵀ D (x - c) of the kLanes RFs of one block of the packed
// array (value k of lane l at block[k * kLanes + l]), one RF a lane: each
// lane adds the terms (dx_i D_ij) dx_j in the order i, j, as one RF's loop
// would, and a lane's arithmetic rounds as a scalar's, so the bits are the
// same as one RF at a time. With a diagonal D the terms left out are zero,
// and q (which starts at +0 and adds non-negative terms) is unchanged by
// adding them; with a symmetric D, D_ij below the diagonal is read from
// D_ji, the same value. N: n when fixed at compile time (the loops
// unroll), else 0 and `n_rt`.
template <int N, int B, class Packing>
HANDEYE_LWPR_HELPER void block_quadratic(int n_rt, Packing packing, const double* block, std::size_t block_stride,
                            const double* xn, double* q_out) noexcept {
  const int n = N > 0 ? N : n_rt;
  static_assert(std::is_same_v<Lanes, Pair>, "a block's lanes are loaded as a Pair");
  auto at = [block, block_stride](int b, int k) {
    return load<Lanes>(block + b * block_stride + static_cast<std::ptrdiff_t>(k) * kLanes);
  };
  Lanes q[B] = {};
  if (packing == Packing::diagonal) {
    for (int i = 0; i < n; ++i) {
#pragma GCC unroll 2
      for (int b = 0; b < B; ++b) {
        const Lanes dx = xn[i] - at(b, i);
        q[b] += dx * at(b, n + i) * dx;
      }
    }
  } else if (packing == Packing::upper) {
    if constexpr (N > 0) {
      Lanes dx[B][N];
#pragma GCC unroll 8
      for (int i = 0; i < N; ++i) {
#pragma GCC unroll 2
        for (int b = 0; b < B; ++b) dx[b][i] = xn[i] - at(b, i);
      }
#pragma GCC unroll 8
      for (int i = 0; i < N; ++i) {
#pragma GCC unroll 8
        for (int j = 0; j < N; ++j) {
#pragma GCC unroll 2
          for (int b = 0; b < B; ++b)
            q[b] += dx[b][i] * at(b, N + (i <= j ? upper_index(i, j) : upper_index(j, i))) * dx[b][j];
        }
      }
    } else {
      for (int b = 0; b < B; ++b) {
        for (int i = 0; i < n; ++i) {
          const Lanes di = xn[i] - at(b, i);
          for (int j = 0; j < n; ++j)
            q[b] += di * at(b, n + (i <= j ? upper_index(i, j) : upper_index(j, i))) * (xn[j] - at(b, j));
        }
      }
    }
  } else if constexpr (N > 0) {
    Lanes dx[B][N];
    for (int i = 0; i < N; ++i) {
      for (int b = 0; b < B; ++b) dx[b][i] = xn[i] - at(b, i);
    }
    for (int i = 0; i < N; ++i) {
      for (int j = 0; j < N; ++j) {
        for (int b = 0; b < B; ++b) q[b] += dx[b][i] * at(b, N + i + j * N) * dx[b][j];
      }
    }
  } else {
    for (int b = 0; b < B; ++b) {
      for (int i = 0; i < n; ++i) {
        const Lanes di = xn[i] - at(b, i);
        for (int j = 0; j < n; ++j) q[b] += di * at(b, n + i + j * n) * (xn[j] - at(b, j));
      }
    }
  }
  std::memcpy(q_out, q, sizeof q);
}

}  // namespace

double Model::weight(double q, double q_skip) const noexcept {
  if (p_.kernel == Kernel::gaussian) return q > q_skip ? 0.0 : expo(-0.5 * q);
  return q < 4.0 ? (1.0 - 0.25 * q) * (1.0 - 0.25 * q) : 0.0;
}

double* Model::lane(SubModel& sm, std::size_t i) const noexcept {
  return sm.packed.data() + (i / kLanes) * kLanes * stride_ + i % kLanes;
}

void Model::resize_packed(SubModel& sm) const {
  const std::size_t blocks = (sm.rfs.size() + kLanes - 1) / kLanes;
  sm.packed.resize(blocks * kLanes * stride_);
}

Model::Packing Model::packing() const noexcept {
  if (diagonal_) return Packing::diagonal;
  return symmetric_ ? Packing::upper : Packing::full;
}

void Model::pack(SubModel& sm, std::size_t i) const noexcept {
  const ReceptiveField& rf = sm.rfs[i];
  double* out = lane(sm, i);
  const std::ptrdiff_t n = n_;
  for (std::ptrdiff_t k = 0; k < n; ++k) out[k * kLanes] = rf.c[static_cast<std::size_t>(k)];
  double* d = out + n * kLanes;
  const double* D = rf.D.data();
  switch (packing_) {
    case Packing::diagonal:
      for (std::ptrdiff_t k = 0; k < n; ++k) d[k * kLanes] = D[k + k * n];
      break;
    case Packing::upper: {
      std::ptrdiff_t k = 0;  // upper_index(r, c): column by column
      for (std::ptrdiff_t c = 0; c < n; ++c) {
        for (std::ptrdiff_t r = 0; r <= c; ++r, ++k) d[k * kLanes] = D[r + c * n];
      }
      break;
    }
    case Packing::full:
      for (std::ptrdiff_t k = 0; k < n * n; ++k) d[k * kLanes] = D[k];
      break;
  }
}


double Model::skip_beyond(double w) noexcept {
  // exp(-q/2) <= w for q >= -2 ln w; a margin keeps rounding on the safe side.
  return w > 0 ? -2.0 * std::log(w) * (1.0 + 1e-9) + 1e-9 : std::numeric_limits<double>::infinity();
}

ReceptiveField Model::new_rf(const double* xn, double yn, const ReceptiveField* parent) const {
  ReceptiveField rf;
  const auto n = static_cast<std::size_t>(n_);
  rf.c.assign(xn, xn + n);
  if (parent != nullptr) {
    rf.D = parent->D;
    rf.M = parent->M;
    rf.alpha = parent->alpha;
    rf.beta0 = parent->beta0;
    rf.n_reg = parent->n_reg;
  } else {
    rf.D = p_.init_D;
    rf.M = init_M_;
    rf.alpha = p_.init_alpha;
    rf.beta0 = yn;
    rf.n_reg = n_ == 1 ? 1 : 2;
  }
  rf.b.resize(n * n);
  // log α on and above the diagonal (M is upper-triangular); 0 below, as in the reference.
  for (std::size_t c = 0; c < n; ++c) {
    for (std::size_t r = 0; r <= c; ++r) rf.b[r + c * n] = std::log(rf.alpha[r + c * n] + 1e-10);
  }
  rf.h.assign(n * n, 0.0);
  rf.mean_x.assign(n, 0.0);  // the reference starts the means at 0, not at the centre
  rf.var_x.assign(n, 0.0);
  const auto R = static_cast<std::size_t>(rf.n_reg);
  rf.U.assign(n * R, 0.0);
  rf.P.assign(n * R, 0.0);
  for (std::size_t r = 0; r < R; ++r) {
    rf.U[r + r * n] = 1.0;
    rf.P[r + r * n] = 1.0;
  }
  rf.SXresYres.assign(n * R, 0.0);
  rf.SSXres.assign(n * R, 0.0);
  rf.beta.assign(R, 0.0);
  rf.SSs2.assign(R, p_.init_S2);
  rf.SSYres.assign(R, 0.0);
  rf.H.assign(R, 0.0);
  rf.r.assign(R, 0.0);
  rf.sum_w.assign(R, 1e-10);
  rf.sum_e_cv2.assign(R, 0.0);
  rf.n_data.assign(R, 1e-10);
  rf.lambda.assign(R, p_.init_lambda);
  rf.s.assign(R, 0.0);
  return rf;
}

void Model::update(const double* x, const double* y, double* yp) {
  for (int i = 0; i < n_; ++i) xn_[i] = x[i] / p_.norm_in[i];
  for (int d = 0; d < p_.n_out; ++d) {
    const double yn = y[d] / p_.norm_out[d];
    double out = 0;
    switch (n_) {  // small fixed dimensions unroll; the rest take the general loops
      case 1: out = update_one<1>(sub_[d], xn_.data(), yn); break;
      case 2: out = update_one<2>(sub_[d], xn_.data(), yn); break;
      case 3: out = update_one<3>(sub_[d], xn_.data(), yn); break;
      case 4: out = update_one<4>(sub_[d], xn_.data(), yn); break;
      case 5: out = update_one<5>(sub_[d], xn_.data(), yn); break;
      case 6: out = update_one<6>(sub_[d], xn_.data(), yn); break;
      default: out = update_one<0>(sub_[d], xn_.data(), yn); break;
    }
    out *= p_.norm_out[d];
    if (yp != nullptr) yp[d] = out;
  }
  ++n_data_;
}

std::vector<double> Model::update(const std::vector<double>& x, const std::vector<double>& y) {
  std::vector<double> out(static_cast<std::size_t>(p_.n_out));
  update(x.data(), y.data(), out.data());
  return out;
}


// Two fields can learn side by side, one a lane, where every branch of
// the update goes the same way for both: the same projections, the same
// gates on their data.
bool Model::pairable(const ReceptiveField& a, const ReceptiveField& b) const noexcept {
  if (a.n_reg != b.n_reg) return false;
  const int R = a.n_reg;
  const double n2 = 2.0 * n_;
  if ((a.n_data[R - 1] > n2) != (b.n_data[R - 1] > n2)) return false;
  for (int r = 0; r < R; ++r) {
    if ((a.n_data[r] * (1.0 - a.lambda[0]) > 0.1) != (b.n_data[r] * (1.0 - b.lambda[0]) > 0.1)) return false;
  }
  return true;
}

namespace {
// Lane l of a Pair is field l's value: the two fields' element at k.
struct Two {
  ReceptiveField& a;
  ReceptiveField& b;
  HANDEYE_LWPR_HELPER Pair get(std::vector<double> ReceptiveField::*v, std::ptrdiff_t k) const noexcept {
    return Pair{(a.*v)[static_cast<std::size_t>(k)], (b.*v)[static_cast<std::size_t>(k)]};
  }
  HANDEYE_LWPR_HELPER void set(std::vector<double> ReceptiveField::*v, std::ptrdiff_t k, Pair x) const noexcept {
    (a.*v)[static_cast<std::size_t>(k)] = x[0];
    (b.*v)[static_cast<std::size_t>(k)] = x[1];
  }
  HANDEYE_LWPR_HELPER Pair get(double ReceptiveField::*v) const noexcept { return Pair{a.*v, b.*v}; }
  HANDEYE_LWPR_HELPER void set(double ReceptiveField::*v, Pair x) const noexcept {
    a.*v = x[0];
    b.*v = x[1];
  }
};
HANDEYE_LWPR_HELPER Pair lanes_of(double v) noexcept { return Pair{v, v}; }
HANDEYE_LWPR_HELPER Pair at2(const double* p, std::ptrdiff_t k) noexcept { return load<Pair>(p + 2 * k); }
HANDEYE_LWPR_HELPER void put2(double* p, std::ptrdiff_t k, Pair v) noexcept { store<Pair>(p + 2 * k, v); }
}  // namespace


void Model::add_projection_if_due(ReceptiveField& rf) {
  const int R = rf.n_reg;
  if (R >= n_ || R < 2) return;
  auto mse = [&](int r) { return rf.sum_e_cv2[r] / rf.sum_w[r] + 1e-10; };
  if (!(mse(R - 1) < p_.add_threshold * mse(R - 2))) return;
  if (!(rf.n_data[R - 1] > 0.99 * rf.n_data[0])) return;
  if (!(rf.n_data[R - 1] * (1.0 - rf.lambda[R - 1]) > 0.5)) return;
  const auto n = static_cast<std::size_t>(n_);
  auto grow = [&](std::vector<double>& v, double fill, std::size_t per) {
    v.resize(v.size() + per, fill);
  };
  grow(rf.U, 0.0, n);
  grow(rf.P, 0.0, n);
  rf.U[static_cast<std::size_t>(R) + static_cast<std::size_t>(R) * n] = 1.0;
  rf.P[static_cast<std::size_t>(R) + static_cast<std::size_t>(R) * n] = 1.0;
  grow(rf.SXresYres, 0.0, n);
  grow(rf.SSXres, 0.0, n);
  grow(rf.beta, 0.0, 1);
  grow(rf.SSs2, p_.init_S2, 1);
  grow(rf.SSYres, 0.0, 1);
  grow(rf.H, 0.0, 1);
  grow(rf.r, 0.0, 1);
  grow(rf.sum_w, 1e-10, 1);
  grow(rf.sum_e_cv2, 0.0, 1);
  grow(rf.n_data, 0.0, 1);
  grow(rf.lambda, p_.init_lambda, 1);
  grow(rf.s, 0.0, 1);
  rf.SSp = 0;
  rf.n_reg = R + 1;
  reserve_scratch(rf.n_reg);
}

double Model::predict(const double* x, double* y, double* conf, double cutoff) const {
  switch (n_) {
    case 1: return predict_n<1>(x, y, conf, cutoff);
    case 2: return predict_n<2>(x, y, conf, cutoff);
    case 3: return predict_n<3>(x, y, conf, cutoff);
    case 4: return predict_n<4>(x, y, conf, cutoff);
    case 5: return predict_n<5>(x, y, conf, cutoff);
    case 6: return predict_n<6>(x, y, conf, cutoff);
    default: return predict_n<0>(x, y, conf, cutoff);
  }
}


double Model::predict_jacobian(const double* x, double* y, double* J, double cutoff) const {
  const auto n = static_cast<std::size_t>(n_);
  std::array<double, std::size_t{5} * kStackInputs> stack{};
  std::vector<double> heap;  // only for more inputs than the stack holds
  double* buf = stack.data();
  if (n_ > kStackInputs) {
    heap.resize(5 * n);
    buf = heap.data();
  }
  double* xn = buf;
  double* dw = buf + n;         // D (xn - c) of one RF
  double* slope = buf + 2 * n;  // d yhat_rf / d xn
  double* acc = buf + 3 * n;    // sum over RFs of d(w yhat) / d xn
  double* sdw = buf + 4 * n;    // sum over RFs of d w / d xn
  for (int i = 0; i < n_; ++i) xn[i] = x[i] / p_.norm_in[i];
  double max_w = 0;
  for (int d = 0; d < p_.n_out; ++d) {
    double sw = 0, swy = 0;
    for (std::size_t j = 0; j < n; ++j) acc[j] = sdw[j] = 0;
    for (const ReceptiveField& rf : sub_[d].rfs) {
      double q = 0;
      for (int i = 0; i < n_; ++i) {
        double Ddx = 0;
        for (int k = 0; k < n_; ++k) Ddx += rf.D[i + k * n_] * (xn[k] - rf.c[k]);
        dw[i] = Ddx;  // D (xn - c), scaled below
        q += (xn[i] - rf.c[i]) * Ddx;
      }
      double w = 0, dwdq2 = 0;  // d w / d xn = -dwdq2 * D (xn - c)
      if (p_.kernel == Kernel::gaussian) {
        w = expo(-0.5 * q);
        dwdq2 = w;
      } else if (q < 4.0) {
        w = (1.0 - 0.25 * q) * (1.0 - 0.25 * q);
        dwdq2 = 1.0 - 0.25 * q;
      }
      max_w = std::max(max_w, w);
      if (!(w > cutoff) || !rf.trustworthy) continue;
      const int R = rf.n_reg;
      const int used = rf.n_data[R - 1] > 2.0 * n_ ? R : R - 1;
      // yhat = beta0 + slopeᵀ (xn - mean_x): the PLS chain is linear. Its
      // slope by backward accumulation: v_r = beta_r u_r + (I - u_r p_rᵀ) v_{r+1}.
      for (std::size_t j = 0; j < n; ++j) slope[j] = 0;
      for (int r = used - 1; r >= 0; --r) {
        double pv = 0;
        for (int j = 0; j < n_; ++j) pv += rf.P[j + r * n_] * slope[j];
        for (int j = 0; j < n_; ++j)
          slope[j] = rf.beta[r] * rf.U[j + r * n_] + slope[j] - rf.U[j + r * n_] * pv;
      }
      double yp = rf.beta0;
      for (int j = 0; j < n_; ++j) yp += slope[j] * (xn[j] - rf.mean_x[j]);
      sw += w;
      swy += w * yp;
      for (int j = 0; j < n_; ++j) {
        const double dwj = -dwdq2 * dw[j];
        acc[j] += dwj * yp + w * slope[j];
        sdw[j] += dwj;
      }
    }
    y[d] = sw > 0 ? swy / sw * p_.norm_out[d] : 0.0;
    for (int j = 0; j < n_; ++j) {
      const double g = sw > 0 ? (acc[j] - swy / sw * sdw[j]) / sw : 0.0;
      J[static_cast<std::size_t>(d) +
        static_cast<std::size_t>(j) * static_cast<std::size_t>(p_.n_out)] =
          g * p_.norm_out[d] / p_.norm_in[j];
    }
  }
  return max_w;
}

std::size_t Model::bytes() const noexcept {
  std::size_t b = 0;
  for (const SubModel& sm : sub_) {
    b += sm.rfs.capacity() * sizeof(ReceptiveField);
    for (const ReceptiveField& rf : sm.rfs) {
      for (const std::vector<double>* v :
           {&rf.c,         &rf.D,      &rf.M,      &rf.alpha, &rf.b,         &rf.h,
            &rf.mean_x,    &rf.var_x,  &rf.U,      &rf.P,     &rf.SXresYres, &rf.SSXres,
            &rf.beta,      &rf.SSs2,   &rf.SSYres, &rf.H,     &rf.r,         &rf.sum_w,
            &rf.sum_e_cv2, &rf.n_data, &rf.lambda, &rf.s}) {
        b += v->capacity() * sizeof(double);
      }
    }
  }
  return b;
}

Prediction Model::predict(const std::vector<double>& x, double cutoff) const {
  Prediction out;
  out.y.assign(static_cast<std::size_t>(p_.n_out), 0.0);
  out.conf.assign(static_cast<std::size_t>(p_.n_out), 1e20);
  out.max_w = predict(x.data(), out.y.data(), out.conf.data(), cutoff);
  return out;
}

double exp_same_as_std(double x) noexcept { return expo(x); }

bool exp_core_in_use() noexcept { return HANDEYE_LWPR_EXP_CORE != 0; }

Model::Isa Model::best_isa() noexcept {
  static const Isa best = [] {
    if (!has_isa(Isa::avx)) return Isa::baseline;
    const char* forced = std::getenv("HANDEYE_LWPR_ISA");
    if (forced != nullptr && std::strcmp(forced, "baseline") == 0) return Isa::baseline;
    // valgrind preloads its vgpreload_*.so into every process it runs.
    const char* preload = std::getenv("LD_PRELOAD");
    if (preload != nullptr && std::strstr(preload, "vgpreload") != nullptr) return Isa::baseline;
    return Isa::avx;
  }();
  return best;
}

bool Model::has_isa(Isa isa) noexcept {
  if (isa == Isa::baseline) return true;
#if HANDEYE_LWPR_AVX
  __builtin_cpu_init();  // idempotent; needed where this runs before the constructors
  return __builtin_cpu_supports("avx") != 0;
#else
  return false;
#endif
}

bool Model::use_isa(Isa isa) noexcept {
  if (!has_isa(isa)) return false;
  isa_ = isa;
  return true;
}

template <int N>
double Model::update_one(SubModel& sm, const double* xn, double yn) {
#if HANDEYE_LWPR_AVX
  if (isa_ == Isa::avx) return update_one_avx<N>(sm, xn, yn);
#endif
  return update_one_base<N>(sm, xn, yn);
}

template <int N>
double Model::predict_n(const double* x, double* y, double* conf, double cutoff) const {
#if HANDEYE_LWPR_AVX
  if (isa_ == Isa::avx) return predict_n_avx<N>(x, y, conf, cutoff);
#endif
  return predict_n_base<N>(x, y, conf, cutoff);
}

// The kernels, once for each instruction set. The helpers above are inlined
// into them, so they take the kernel's instruction set too; each kernel
// calls only kernels of its own set.
#define HANDEYE_ISA(name) name##_base
#include "lwpr_kernels.inc"
#undef HANDEYE_ISA

#if HANDEYE_LWPR_AVX
#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx")
#endif
#define HANDEYE_ISA(name) name##_avx
#include "lwpr_kernels.inc"
#undef HANDEYE_ISA
#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif
#endif

}  // namespace handeye::lwpr
