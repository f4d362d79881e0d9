// lwpr: the learner paper A uses for both networks (section III.A.6), as a
// plugin. Its parameters are Table II's, under the table's names:
//
//   init_D: 50            50 times the identity (or n values: the diagonal,
//                         or n x n values: the whole matrix, column-major)
//   init_M: 7.071         alternatively the Cholesky factor's diagonal
//                         (init_D = init_M^2); both given must agree
//   init_alpha: 250       (or n x n values)
//   w_gen: 0.2   w_prune: 1   diag_only: true   meta: false   meta_rate: 250
//   penalty: 1.0e-6   init_lambda: 0.999   final_lambda: 0.99999
//   tau_lambda: 0.9999   init_S2: 1.0e-10   add_threshold: 0.5
//   kernel: gaussian | bisquare   update_D: true
//   norm_in: 1 | [per input] | range    norm_out: 1 | [per output] | range
//                         (range: each column's range over the training
//                         data, 1 where it is zero; offline training only)
//   nIn: N   nOut: N      optional: the dimensions the network must have
//   cutoff: 0.001         activation below which prediction ignores a field
//
// Files: its own format (lwpr_file.hpp); a path ending in .xml is the
// reference library's XML format (lwpr_xml.hpp), read and written (six
// decimals: for exchange with that library, not for keeping a model exactly).
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "handeye/plugin.hpp"
#include "lwpr_file.hpp"
#include "lwpr_model.hpp"
#include "lwpr_xml.hpp"

namespace {

using handeye::Result;

handeye::LearnerStats stats_of(const handeye::lwpr::Model& m) {
  handeye::LearnerStats s;
  s.samples = m.samples();
  for (int d = 0; d < m.parameters().n_out; ++d) s.local_models.push_back(m.receptive_fields(d));
  s.bytes = m.bytes();
  return s;
}

class LwprMap final : public handeye::LearnedMap {
 public:
  LwprMap(const handeye::lwpr::Model& m, double cutoff)
      : model_(m),
        shape_{m.parameters().input_names, m.parameters().output_names},
        cutoff_(cutoff) {}
  const handeye::MapShape& shape() const noexcept override { return shape_; }
  bool has_jacobian() const noexcept override { return true; }
  bool predict(const double* x, double* y, double* conf, double* jacobian) const noexcept override {
    const double w = jacobian != nullptr ? model_.predict_jacobian(x, y, jacobian, cutoff_) : 0.0;
    const double w2 =
        (conf != nullptr || jacobian == nullptr) ? model_.predict(x, y, conf, cutoff_) : w;
    return std::max(w, w2) > cutoff_;
  }
  handeye::LearnerStats stats() const override { return stats_of(model_); }

 private:
  handeye::lwpr::Model model_;
  handeye::MapShape shape_;
  double cutoff_;
};

// A value that is one number, or a list of them.
struct Setting {
  bool given = false;
  bool range = false;  // norm_in / norm_out: range
  std::vector<double> values;
};

Setting read_setting(handeye::Params& p, const std::string& key, bool allow_range) {
  Setting s;
  s.given = p.has(key);
  if (!s.given) return s;
  if (allow_range) {
    for (const auto& e : p.entries()) {
      if (e.key == key && !e.is_sequence && e.items[0] == "range") {
        (void)p.string(key, "");
        s.range = true;
        return s;
      }
    }
  }
  s.values = p.number_or_numbers(key, {});
  return s;
}

bool is_xml(const std::string& path) {
  return path.size() > 4 && path.compare(path.size() - 4, 4, ".xml") == 0;
}

class Lwpr final : public handeye::Learner {
 public:
  Result on_configure(handeye::Params& p) override {
    namespace l = handeye::lwpr;
    l::Parameters d;  // the reference library's defaults
    base_ = {};
    base_.w_gen = p.number("w_gen", 0.2, 0.0, 1.0);
    base_.w_prune = p.number("w_prune", d.w_prune, 0.0);
    base_.diag_only = p.boolean("diag_only", d.diag_only);
    base_.meta = p.boolean("meta", d.meta);
    base_.meta_rate = p.number("meta_rate", d.meta_rate, 0.0);
    base_.penalty = p.number("penalty", d.penalty, 0.0);
    base_.init_lambda = p.number("init_lambda", d.init_lambda, 0.0, 1.0);
    base_.final_lambda = p.number("final_lambda", d.final_lambda, 0.0, 1.0);
    base_.tau_lambda = p.number("tau_lambda", d.tau_lambda, 0.0, 1.0);
    base_.init_S2 = p.number("init_S2", d.init_S2, 0.0);
    base_.add_threshold = p.number("add_threshold", d.add_threshold, 0.0);
    base_.update_D = p.boolean("update_D", d.update_D);
    const std::string kernel = p.string("kernel", "gaussian");
    if (kernel == "gaussian") {
      base_.kernel = l::Kernel::gaussian;
    } else if (kernel == "bisquare") {
      base_.kernel = l::Kernel::bisquare;
    } else {
      p.fail("kernel", "expected gaussian or bisquare, got '" + kernel + "'");
    }
    cutoff_ = p.number("cutoff", 0.001, 0.0, 1.0);
    n_in_ = static_cast<int>(p.integer("nIn", 0, 1, handeye::kMaxLearnerDims));
    n_out_ = static_cast<int>(p.integer("nOut", 0, 1, handeye::kMaxLearnerDims));
    init_D_ = read_setting(p, "init_D", false);
    init_M_ = read_setting(p, "init_M", false);
    init_alpha_ = read_setting(p, "init_alpha", false);
    norm_in_ = read_setting(p, "norm_in", true);
    norm_out_ = read_setting(p, "norm_out", true);
    if (!init_D_.given && !init_M_.given) init_D_ = {true, false, {50.0}};
    if (!init_alpha_.given) init_alpha_ = {true, false, {250.0}};
    // Sizes of init_D, init_M, init_alpha, norm_in and norm_out are checked
    // in reset(), which knows the dimensions.
    return p.finish();
  }

  Result reset(const handeye::MapShape& shape, const handeye::DataRange* range) override {
    handeye::lwpr::Parameters q;
    Result r = parameters_for(shape.n_in(), shape.n_out(), range, q);
    if (!r) return r;
    q.input_names = shape.inputs;
    q.output_names = shape.outputs;
    model_ = std::make_unique<handeye::lwpr::Model>(std::move(q));
    return Result::success();
  }

  Result update(std::span<const double> x, std::span<const double> y) override {
    if (!model_) return Result::failure("lwpr: update before reset or load");
    const auto& q = model_->parameters();
    if (x.size() != static_cast<std::size_t>(q.n_in) ||
        y.size() != static_cast<std::size_t>(q.n_out)) {
      return Result::failure("lwpr: sample has " + std::to_string(x.size()) + " inputs and " +
                             std::to_string(y.size()) + " outputs; the model takes " +
                             std::to_string(q.n_in) + " and " + std::to_string(q.n_out));
    }
    for (std::size_t i = 0; i < x.size(); ++i) {
      if (!std::isfinite(x[i]))
        return Result::failure("lwpr: input " + std::to_string(i) + " is not finite");
    }
    for (std::size_t i = 0; i < y.size(); ++i) {
      if (!std::isfinite(y[i]))
        return Result::failure("lwpr: output " + std::to_string(i) + " is not finite");
    }
    model_->update(x.data(), y.data(), nullptr);
    return Result::success();
  }

  handeye::MapShape shape() const override {
    if (!model_) return {};
    return {model_->parameters().input_names, model_->parameters().output_names};
  }

  std::shared_ptr<const handeye::LearnedMap> snapshot() const override {
    if (!model_) return nullptr;
    return std::make_shared<const LwprMap>(*model_, cutoff_);
  }

  handeye::LearnerStats stats() const override {
    return model_ ? stats_of(*model_) : handeye::LearnerStats{};
  }

  std::string describe() const override {
    if (!model_) return "lwpr: no model\n";
    const auto& q = model_->parameters();
    std::ostringstream o;
    o.precision(12);
    auto list = [&](const char* key, const std::vector<double>& v) {
      o << key << ": [";
      for (std::size_t i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v[i];
      o << "]\n";
    };
    o << "nIn: " << q.n_in << "\nnOut: " << q.n_out << "\n";
    auto names = [&](const char* key, const std::vector<std::string>& v) {
      o << key << ": [";
      for (std::size_t i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v[i];
      o << "]\n";
    };
    names("inputs", q.input_names);
    names("outputs", q.output_names);
    list("init_D", q.init_D);
    list("init_alpha", q.init_alpha);
    o << "w_gen: " << q.w_gen << "\nw_prune: " << q.w_prune
      << "\ndiag_only: " << (q.diag_only ? "true" : "false")
      << "\nmeta: " << (q.meta ? "true" : "false") << "\nmeta_rate: " << q.meta_rate
      << "\npenalty: " << q.penalty << "\ninit_lambda: " << q.init_lambda
      << "\nfinal_lambda: " << q.final_lambda << "\ntau_lambda: " << q.tau_lambda
      << "\ninit_S2: " << q.init_S2 << "\nadd_threshold: " << q.add_threshold
      << "\nkernel: " << (q.kernel == handeye::lwpr::Kernel::gaussian ? "gaussian" : "bisquare")
      << "\nupdate_D: " << (q.update_D ? "true" : "false") << "\n";
    list("norm_in", q.norm_in);
    list("norm_out", q.norm_out);
    o << "cutoff: " << cutoff_ << "\n";
    return o.str();
  }

  Result save(const std::string& path) const override {
    if (!model_) return Result::failure("lwpr: nothing to save: no model");
    const std::string err = is_xml(path)
                                ? handeye::lwpr::save_reference_xml(*model_, path, "handeye")
                                : handeye::lwpr::save(*model_, path);
    return err.empty() ? Result::success() : Result::failure(err);
  }

  Result load(const std::string& path) override {
    std::string err;
    auto m = is_xml(path) ? handeye::lwpr::load_reference_xml(path, err)
                          : handeye::lwpr::load(path, err);
    if (!m) return Result::failure(err);
    model_ = std::move(m);
    return Result::success();
  }

 private:
  // Table II's settings at these dimensions.
  Result parameters_for(int n, int m, const handeye::DataRange* range,
                        handeye::lwpr::Parameters& q) const {
    if (n < 1 || m < 1)
      return Result::failure("lwpr: a map needs at least one input and one output");
    if (n_in_ != 0 && n_in_ != n) {
      return Result::failure("nIn: the configuration says " + std::to_string(n_in_) +
                             ", the network has " + std::to_string(n) + " inputs");
    }
    if (n_out_ != 0 && n_out_ != m) {
      return Result::failure("nOut: the configuration says " + std::to_string(n_out_) +
                             ", the network has " + std::to_string(m) + " outputs");
    }
    q = base_;
    q.n_in = n;
    q.n_out = m;
    const auto nn = static_cast<std::size_t>(n) * static_cast<std::size_t>(n);
    auto at = [n](int row, int col) {
      return static_cast<std::size_t>(row) +
             static_cast<std::size_t>(col) * static_cast<std::size_t>(n);
    };
    auto matrix = [&](const char* key, const std::vector<double>& v,
                      std::vector<double>& out) -> Result {
      out.assign(nn, 0.0);
      if (v.size() == 1 || v.size() == static_cast<std::size_t>(n)) {
        for (int i = 0; i < n; ++i)
          out[at(i, i)] = v.size() == 1 ? v[0] : v[static_cast<std::size_t>(i)];
        return Result::success();
      }
      if (v.size() == nn) {
        out = v;
        return Result::success();
      }
      return Result::failure(std::string(key) + ": expected 1, " + std::to_string(n) + " or " +
                             std::to_string(nn) + " values for " + std::to_string(n) +
                             " inputs, got " + std::to_string(v.size()));
    };
    if (init_M_.given) {
      std::vector<double> M;
      if (Result r = matrix("init_M", init_M_.values, M); !r) return r;
      std::vector<double> D(nn, 0.0);  // MᵀM
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          for (int k = 0; k < n; ++k) D[at(i, j)] += M[at(k, i)] * M[at(k, j)];
        }
      }
      if (init_D_.given) {
        if (Result r = matrix("init_D", init_D_.values, q.init_D); !r) return r;
        for (std::size_t k = 0; k < nn; ++k) {
          if (std::fabs(q.init_D[k] - D[k]) > 1e-3 * std::max(1.0, std::fabs(q.init_D[k]))) {
            return Result::failure("init_M: disagrees with init_D (init_D must be init_Mᵀ init_M)");
          }
        }
      }
      q.init_D = D;
    } else if (Result r = matrix("init_D", init_D_.values, q.init_D); !r) {
      return r;
    }
    if (init_alpha_.values.size() == 1) {
      q.init_alpha.assign(nn, init_alpha_.values[0]);
    } else if (init_alpha_.values.size() == nn) {
      q.init_alpha = init_alpha_.values;
    } else {
      return Result::failure("init_alpha: expected 1 or " + std::to_string(nn) + " values, got " +
                             std::to_string(init_alpha_.values.size()));
    }
    auto norm = [&](const char* key, const Setting& s, int dims, const std::vector<double>* lo,
                    const std::vector<double>* hi, std::vector<double>& out) -> Result {
      out.assign(static_cast<std::size_t>(dims), 1.0);
      if (!s.given) return Result::success();
      if (s.range) {
        if (lo == nullptr || lo->size() != out.size() || hi->size() != out.size()) {
          return Result::failure(std::string(key) +
                                 ": range needs the training data's range (offline training)");
        }
        for (std::size_t i = 0; i < out.size(); ++i) {
          const double r = (*hi)[i] - (*lo)[i];
          out[i] = r > 0 && std::isfinite(r) ? r : 1.0;
        }
        return Result::success();
      }
      if (s.values.size() == 1) {
        out.assign(out.size(), s.values[0]);
      } else if (s.values.size() == out.size()) {
        out = s.values;
      } else {
        return Result::failure(std::string(key) + ": expected 1 or " + std::to_string(dims) +
                               " values, got " + std::to_string(s.values.size()));
      }
      for (double v : out) {
        if (!(v > 0)) return Result::failure(std::string(key) + ": every value must be > 0");
      }
      return Result::success();
    };
    if (Result r = norm("norm_in", norm_in_, n, range ? &range->in_min : nullptr,
                        range ? &range->in_max : nullptr, q.norm_in);
        !r)
      return r;
    if (Result r = norm("norm_out", norm_out_, m, range ? &range->out_min : nullptr,
                        range ? &range->out_max : nullptr, q.norm_out);
        !r)
      return r;
    const std::string bad = handeye::lwpr::Model::validate(q);
    if (!bad.empty()) return Result::failure(bad);
    return Result::success();
  }

  handeye::lwpr::Parameters base_;
  Setting init_D_, init_M_, init_alpha_, norm_in_, norm_out_;
  int n_in_ = 0, n_out_ = 0;
  double cutoff_ = 0.001;
  std::unique_ptr<handeye::lwpr::Model> model_;
};

}  // namespace

HANDEYE_PLUGIN(learner, Lwpr, "lwpr", "1.0.0")
