// issgpr: a second learner, for comparison with LWPR and to show that
// networks swap learners by configuration. Incremental sparse spectrum GP
// regression (issgpr_model.hpp).
//
// params:
//   features: 200          random Fourier features D (1..2047)
//   lengthscales: 0.5      per input (or one for all), in input units
//   signal: 1.0            the kernel's standard deviation sigma_f
//   noise: 0.1             the output noise sigma_n, output units
//   seed: 1                draws the features
#include <cmath>
#include <memory>
#include <sstream>

#include "handeye/files.hpp"
#include "handeye/plugin.hpp"
#include "issgpr_model.hpp"

namespace {

using handeye::Result;

handeye::LearnerStats stats_of(const handeye::issgpr::Model& m) {
  handeye::LearnerStats s;
  s.samples = m.samples();
  s.local_models.assign(static_cast<std::size_t>(m.parameters().n_out),
                        static_cast<std::size_t>(m.features()));
  s.bytes = m.bytes();
  return s;
}

class IssgprMap final : public handeye::LearnedMap {
 public:
  explicit IssgprMap(const handeye::issgpr::Model& m)
      : model_(m), shape_{m.parameters().input_names, m.parameters().output_names} {
    model_.solve();
  }
  const handeye::MapShape& shape() const noexcept override { return shape_; }
  bool has_jacobian() const noexcept override { return true; }
  bool predict(const double* x, double* y, double* conf, double* jacobian) const noexcept override {
    model_.predict(x, y, conf, jacobian);
    return model_.samples() > 0;
  }
  handeye::LearnerStats stats() const override { return stats_of(model_); }

 private:
  handeye::issgpr::Model model_;
  handeye::MapShape shape_;
};

class Issgpr final : public handeye::Learner {
 public:
  Result on_configure(handeye::Params& p) override {
    base_ = {};
    base_.features =
        static_cast<int>(p.integer("features", 200, 1, handeye::issgpr::kMaxFeatures - 1));
    lengthscales_ = p.number_or_numbers("lengthscales", {1.0}, 1e-12);
    base_.signal = p.number("signal", 1.0, 1e-12);
    base_.noise = p.number("noise", 0.1, 1e-12);
    base_.seed = static_cast<std::uint64_t>(p.integer("seed", 1, 0));
    return p.finish();
  }

  Result reset(const handeye::MapShape& shape, const handeye::DataRange*) override {
    handeye::issgpr::Parameters q = base_;
    q.n_in = shape.n_in();
    q.n_out = shape.n_out();
    q.input_names = shape.inputs;
    q.output_names = shape.outputs;
    if (lengthscales_.size() == 1) {
      q.lengthscales.assign(static_cast<std::size_t>(q.n_in), lengthscales_[0]);
    } else if (lengthscales_.size() == static_cast<std::size_t>(q.n_in)) {
      q.lengthscales = lengthscales_;
    } else {
      return Result::failure("lengthscales: expected 1 or " + std::to_string(q.n_in) +
                             " values, got " + std::to_string(lengthscales_.size()));
    }
    if (const std::string bad = handeye::issgpr::Model::validate(q); !bad.empty())
      return Result::failure(bad);
    model_ = std::make_unique<handeye::issgpr::Model>(std::move(q));
    return Result::success();
  }

  handeye::MapShape shape() const override {
    if (!model_) return {};
    return {model_->parameters().input_names, model_->parameters().output_names};
  }

  Result update(std::span<const double> x, std::span<const double> y) override {
    if (!model_) return Result::failure("issgpr: update before reset or load");
    const auto& q = model_->parameters();
    if (x.size() != static_cast<std::size_t>(q.n_in) ||
        y.size() != static_cast<std::size_t>(q.n_out)) {
      return Result::failure("issgpr: sample has " + std::to_string(x.size()) + " inputs and " +
                             std::to_string(y.size()) + " outputs; the model takes " +
                             std::to_string(q.n_in) + " and " + std::to_string(q.n_out));
    }
    for (double v : x) {
      if (!std::isfinite(v)) return Result::failure("issgpr: an input is not finite");
    }
    for (double v : y) {
      if (!std::isfinite(v)) return Result::failure("issgpr: an output is not finite");
    }
    model_->update(x.data(), y.data());
    return Result::success();
  }

  std::shared_ptr<const handeye::LearnedMap> snapshot() const override {
    if (!model_) return nullptr;
    return std::make_shared<const IssgprMap>(*model_);
  }

  handeye::LearnerStats stats() const override {
    return model_ ? stats_of(*model_) : handeye::LearnerStats{};
  }

  std::string describe() const override {
    if (!model_) return "issgpr: no model\n";
    const auto& q = model_->parameters();
    std::ostringstream o;
    o.precision(12);
    auto list = [&](const char* key, const auto& v) {
      o << key << ": [";
      for (std::size_t i = 0; i < v.size(); ++i) o << (i ? ", " : "") << v[i];
      o << "]\n";
    };
    o << "nIn: " << q.n_in << "\nnOut: " << q.n_out << "\n";
    list("inputs", q.input_names);
    list("outputs", q.output_names);
    o << "features: " << q.features << "\n";
    list("lengthscales", q.lengthscales);
    o << "signal: " << q.signal << "\nnoise: " << q.noise << "\nseed: " << q.seed << "\n";
    return o.str();
  }

  Result save(const std::string& path) const override {
    if (!model_) return Result::failure("issgpr: nothing to save: no model");
    return handeye::write_file_atomically(path, model_->serialize());
  }

  Result load(const std::string& path) override {
    std::string bytes, error;
    if (Result r = handeye::read_file(path, bytes); !r) return r;
    auto m = handeye::issgpr::Model::deserialize(bytes, path, error);
    if (!m) return Result::failure(error);
    model_ = std::move(m);
    return Result::success();
  }

 private:
  handeye::issgpr::Parameters base_;
  std::vector<double> lengthscales_;
  std::unique_ptr<handeye::issgpr::Model> model_;
};

}  // namespace

HANDEYE_PLUGIN(learner, Issgpr, "issgpr", "1.0.0")
