// Locally Weighted Projection Regression (Vijayakumar, D'Souza, Schaal
// 2005), as paper A uses it for the forward and reverse networks (section
// III.A.6, Table II): per output, a set of receptive fields, each a locally
// weighted PLS regression with its own distance metric, learned
// incrementally.
//
// Thread contract: update() from one thread; predict() is const and does not
// write the model (scratch is the caller's), so any number of threads may
// predict on a model no thread is updating.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

// 1 where the kernels are also compiled for AVX (x86-64, GCC or Clang;
// not with HANDEYE_LWPR_NO_AVX, which the sanitizer and fuzzing builds set).
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(HANDEYE_LWPR_NO_AVX)
#define HANDEYE_LWPR_AVX 1
#else
#define HANDEYE_LWPR_AVX 0
#endif

namespace handeye::lwpr {

/// e^x with std::exp's bits. Under glibc on x86-64 it calls the core of
/// libm's exp without the errno wrapper around it (see lwpr_model.cpp);
/// elsewhere, or built with HANDEYE_LWPR_NO_EXP_CORE, it is std::exp.
double exp_same_as_std(double x) noexcept;
/// Whether exp_same_as_std calls libm's exp core rather than std::exp.
bool exp_core_in_use() noexcept;

enum class Kernel { gaussian, bisquare };

/// Table II's parameters under the paper's names.
struct Parameters {
  int n_in = 1;
  int n_out = 1;
  std::vector<double> init_D;      ///< n_in x n_in, column-major; empty: 25 I
  std::vector<double> init_alpha;  ///< n_in x n_in learning rates; empty: 50 everywhere
  double w_gen = 0.1;
  double w_prune = 1.0;
  bool diag_only = true;
  bool meta = false;
  double meta_rate = 250;
  double penalty = 1e-6;
  double init_lambda = 0.999;
  double final_lambda = 0.99999;
  double tau_lambda = 0.9999;
  double init_S2 = 1e-10;
  double add_threshold = 0.5;
  Kernel kernel = Kernel::gaussian;
  bool update_D = true;
  std::vector<double> norm_in;   ///< empty: 1
  std::vector<double> norm_out;  ///< empty: 1
  /// Names of the inputs and outputs (metadata kept in the file); empty:
  /// x0.. and y0...
  std::vector<std::string> input_names, output_names;
};

struct ReceptiveField {
  int n_reg = 0;
  std::vector<double> c, D, M, alpha, b, h;  // n x n column-major (c, n)
  std::vector<double> mean_x, var_x;
  double beta0 = 0;
  // Per projection r: U and P columns (n each), statistics.
  std::vector<double> U, P, SXresYres, SSXres;
  std::vector<double> beta, SSs2, SSYres, H, r, sum_w, sum_e_cv2, n_data, lambda, s;
  double sum_e2 = 0, SSp = 0;
  bool trustworthy = false;
};

struct SubModel {
  std::vector<ReceptiveField> rfs;
  int n_pruned = 0;
  /// Every RF's centre and D, for the activation scan: in blocks of
  /// Model::kLanes RFs, value k of an RF in its lane of the block's k-th
  /// group of kLanes. Of D, the diagonal where every D is diagonal, the
  /// upper triangle where every D is symmetric, else all of it. Derived
  /// from rfs by the Model, not saved.
  std::vector<double> packed;
  /// Per RF, its activation in the last update (0 where it did not learn
  /// then), as the reference keeps it; saved. One array beside rfs, so that
  /// the activation scan writes no RF that does not learn.
  std::vector<double> w;
};

struct Prediction {
  std::vector<double> y;     ///< per output
  std::vector<double> conf;  ///< per output: confidence bound (1e20 where no RF qualifies)
  double max_w = 0;
};

class Model {
 public:
  /// @throws nothing; invalid parameters are reported by validate().
  explicit Model(Parameters p);
  /// A model from its saved state (lwpr_file.hpp). @pre validate(p) is empty
  /// and `sub_models` has n_out entries whose RFs have n_in-sized fields
  /// (a SubModel's w, where it is not one per RF, is taken as zeros).
  Model(Parameters p, std::vector<SubModel> sub_models, std::uint64_t samples);
  /// Empty when the parameters are usable, else what is wrong.
  static std::string validate(const Parameters& p);

  /// One training sample (x: n_in, y: n_out); writes the prediction made
  /// while updating into yp (n_out) when not null. Allocates only when it
  /// adds a receptive field or a projection.
  void update(const double* x, const double* y, double* yp);
  /// Prediction (n_out values) and confidence bound (n_out, 1e20 where no RF
  /// qualifies; may be null), ignoring receptive fields with activation below
  /// `cutoff`; returns the largest activation (0 when none reaches `cutoff`). Does not allocate for
  /// n_in <= kStackInputs; writes nothing in the model.
  double predict(const double* x, double* y, double* conf, double cutoff = 0.001) const;
  static constexpr int kStackInputs = 32;
  /// RFs whose activations are computed side by side (SubModel::packed).
  static constexpr int kLanes = 2;
  /// Prediction and its Jacobian dy/dx (n_out x n_in, column-major, so
  /// J[i + j * n_out] = dy_i/dx_j), over the same receptive fields as
  /// predict(). Same thread and allocation contract as predict().
  double predict_jacobian(const double* x, double* y, double* J, double cutoff = 0.001) const;

  /// Which of each RF's D the packed array holds (SubModel::packed).
  enum class Packing { diagonal, upper, full };

  /// Fields learn two at a time, one a SIMD lane, where their updates take
  /// the same branches (the default), else one at a time. The results are
  /// the same to the bit either way (tests hold them to it); only the speed
  /// differs.
  void learn_in_pairs(bool on) noexcept { pairs_ = on; }

  /// The instruction set of the update and prediction kernels. AVX runs
  /// the same operations in the same order as the baseline, VEX-encoded
  /// (three operands, so fewer register copies; no fused multiply-add):
  /// the results are the same to the bit (tests hold them to it), only
  /// faster.
  enum class Isa { baseline, avx };
  /// AVX where the CPU has it, else the baseline. HANDEYE_LWPR_ISA=baseline
  /// in the environment takes the baseline, as does running under valgrind
  /// (3.19 does not decode every AVX encoding the compiler emits).
  static Isa best_isa() noexcept;
  /// Whether this build and this CPU can run `isa`.
  static bool has_isa(Isa isa) noexcept;
  Isa isa() const noexcept { return isa_; }
  /// Takes `isa` where has_isa(isa); returns whether it did.
  bool use_isa(Isa isa) noexcept;

  /// Conveniences for setup code and tests (they allocate).
  std::vector<double> update(const std::vector<double>& x, const std::vector<double>& y);
  Prediction predict(const std::vector<double>& x, double cutoff = 0.001) const;

  const Parameters& parameters() const noexcept { return p_; }
  const std::vector<SubModel>& sub_models() const noexcept { return sub_; }
  std::size_t receptive_fields(int out) const {
    return sub_[static_cast<std::size_t>(out)].rfs.size();
  }
  std::uint64_t samples() const noexcept { return n_data_; }
  /// Memory held by the receptive fields of all outputs, in bytes.
  std::size_t bytes() const noexcept;

 private:
  // The update and prediction kernels (lwpr_kernels.inc), compiled twice:
  // for the baseline instruction set (_base) and, on x86-64, for AVX (_avx).
  // N: n_in when fixed at compile time, else 0. update_one and predict_n
  // call one set or the other, after isa_.
  template <int N>
  double update_one(SubModel& sm, const double* xn, double yn);
  template <int N>
  double predict_n(const double* x, double* y, double* conf, double cutoff) const;
#define HANDEYE_LWPR_KERNELS(S, TARGET)                                                                         \
  template <int N>                                                                                             \
  TARGET double update_one##S(SubModel& sm, const double* xn, double yn);                                      \
  template <int N>                                                                                             \
  TARGET double predict_n##S(const double* x, double* y, double* conf, double cutoff) const;                   \
  template <int N>                                                                                             \
  TARGET double update_rf##S(ReceptiveField& rf, const double* xn, double yn, double w);                       \
  template <int N>                                                                                             \
  TARGET void update_distance_metric##S(ReceptiveField& rf, const double* dx, double w, double e_cv, double e, \
                                        int r_used);                                                           \
  template <int N>                                                                                             \
  TARGET void metric_step_full##S(ReceptiveField& rf, const double* dx, double wW, double trans_mul,           \
                                  double dJ1dw, double d2J1dw2, double dwdq, double d2wdq2, double penalty);   \
  template <int N>                                                                                             \
  TARGET void metric_step_diagonal##S(ReceptiveField& rf, const double* dx, double wW, double trans_mul,       \
                                      double dJ1dw, double d2J1dw2, double dwdq, double d2wdq2,                \
                                      double penalty);                                                         \
  template <int N>                                                                                             \
  TARGET void update_pair##S(ReceptiveField& a, ReceptiveField& b, const double* xn, double yn, double wa,     \
                             double wb, double* yp);                                                           \
  /** pack() after the metric step changed D (c is as it was). */                                              \
  template <int N>                                                                                             \
  TARGET void repack_metric##S(SubModel& sm, std::size_t i) const noexcept;
  HANDEYE_LWPR_KERNELS(_base, )
#if HANDEYE_LWPR_AVX
  HANDEYE_LWPR_KERNELS(_avx, __attribute__((target("avx"))))
#endif
#undef HANDEYE_LWPR_KERNELS
  void add_projection_if_due(ReceptiveField& rf);
  bool pairable(const ReceptiveField& a, const ReceptiveField& b) const noexcept;
  template <int N>
  void update_pair(ReceptiveField& a, ReceptiveField& b, const double* xn, double yn, double wa, double wb,
                   double* yp);
  void reserve_active(std::size_t count);
  ReceptiveField new_rf(const double* xn, double yn, const ReceptiveField* parent) const;
  /// The activation of an RF whose quadratic form is q, or 0 when the
  /// Gaussian's q exceeds q_skip (the activation would be below a threshold
  /// the caller tests).
  double weight(double q, double q_skip) const noexcept;
  /// RF i's first value in the packed array (its others follow kLanes apart).
  double* lane(SubModel& sm, std::size_t i) const noexcept;
  /// The packed array sized for sm's RFs (whole blocks; lanes past the last
  /// RF are not read).
  void resize_packed(SubModel& sm) const;
  void pack(SubModel& sm, std::size_t i) const noexcept;
  static double skip_beyond(double w) noexcept;
  void reserve_scratch(int n_reg);

  Packing packing() const noexcept;

  Parameters p_;
  int n_;
  Packing packing_ = Packing::full;
  std::size_t stride_ = 0;  // packed values per RF
  std::vector<double> init_M_;
  /// diag_only with a diagonal init_D (and, for a loaded model, every
  /// field's D and M diagonal): every D stays diagonal, and the activation,
  /// the metric step and D = MᵀM skip the zeros.
  bool diagonal_ = false;
  /// init_D symmetric (and, for a loaded model, every field's D): every D
  /// stays symmetric (D = MᵀM is mirrored), and the packed array holds its
  /// upper triangle.
  bool symmetric_ = false;
  bool pairs_ = true;
  Isa isa_ = Isa::baseline;
  double q_update_ = 0;
  double penalty_ = 0;  ///< penalty / n_in, the metric step's

  std::vector<SubModel> sub_;
  std::uint64_t n_data_ = 0;
  // Update scratch (update() is single-threaded), sized for the most
  // projections any RF has.
  std::vector<double> xn_, xmz_, dx_, res_, z_, e_cv_;
  std::vector<double> metric_scratch_;  // the metric steps' sums and derivatives (8 n + 2 n²)
  std::vector<double> ps_;  // s_r / SSs2_r and s_r² / SSs2_r (2 n_reg)
  std::vector<char> ok_;
  // The fields that learn in one update (their indices, activations and
  // predictions), and the two-lane update's scratch (each value of a and b
  // side by side).
  std::vector<std::size_t> active_;
  std::vector<double> active_w_, active_yp_;
  // Every field's q in one update, and those near enough to be weighed.
  std::vector<double> q_;
  std::vector<std::size_t> near_;
  std::vector<double> pair_scratch_;
};

}  // namespace handeye::lwpr
