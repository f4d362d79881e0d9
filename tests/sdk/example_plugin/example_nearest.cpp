// An out-of-tree learner: nearest neighbour over the samples seen. It uses
// only the installed SDK: the learner interface, snapshots, and the framed
// binary model file written atomically.
#include <cmath>
#include <memory>
#include <vector>

#include "handeye/binary_file.hpp"
#include "handeye/files.hpp"
#include "handeye/plugin.hpp"

namespace {

using handeye::Result;

struct Samples {
  handeye::MapShape shape;
  std::vector<double> x, y;  // row after row
  std::size_t count() const {
    return shape.n_in() > 0 ? x.size() / static_cast<std::size_t>(shape.n_in()) : 0;
  }
};

class NearestMap final : public handeye::LearnedMap {
 public:
  explicit NearestMap(Samples s) : s_(std::move(s)) {}
  const handeye::MapShape& shape() const noexcept override { return s_.shape; }
  bool has_jacobian() const noexcept override { return false; }
  bool predict(const double* x, double* y, double* conf, double*) const noexcept override {
    const auto n = static_cast<std::size_t>(s_.shape.n_in()),
               m = static_cast<std::size_t>(s_.shape.n_out());
    double best = INFINITY;
    std::size_t at = 0;
    for (std::size_t k = 0; k < s_.count(); ++k) {
      double d = 0;
      for (std::size_t i = 0; i < n; ++i) d += (s_.x[k * n + i] - x[i]) * (s_.x[k * n + i] - x[i]);
      if (d < best) {
        best = d;
        at = k;
      }
    }
    for (std::size_t j = 0; j < m; ++j) {
      y[j] = s_.count() > 0 ? s_.y[at * m + j] : 0.0;
      if (conf != nullptr) conf[j] = s_.count() > 0 ? std::sqrt(best) : 1e20;
    }
    return s_.count() > 0;
  }
  handeye::LearnerStats stats() const override {
    return {s_.count(),
            std::vector<std::size_t>(static_cast<std::size_t>(s_.shape.n_out()), s_.count()), 0};
  }

 private:
  Samples s_;
};

constexpr char kMagic[9] = "EXNEARST";

class Nearest final : public handeye::Learner {
 public:
  Result on_configure(handeye::Params& p) override { return p.finish(); }
  Result reset(const handeye::MapShape& shape, const handeye::DataRange*) override {
    s_ = {shape, {}, {}};
    return Result::success();
  }
  handeye::MapShape shape() const override { return s_.shape; }
  Result update(std::span<const double> x, std::span<const double> y) override {
    if (x.size() != static_cast<std::size_t>(s_.shape.n_in()) ||
        y.size() != static_cast<std::size_t>(s_.shape.n_out())) {
      return Result::failure("example_nearest: wrong sample size");
    }
    s_.x.insert(s_.x.end(), x.begin(), x.end());
    s_.y.insert(s_.y.end(), y.begin(), y.end());
    return Result::success();
  }
  std::shared_ptr<const handeye::LearnedMap> snapshot() const override {
    return std::make_shared<NearestMap>(s_);
  }
  handeye::LearnerStats stats() const override { return NearestMap(s_).stats(); }
  std::string describe() const override {
    return "neighbours: " + std::to_string(s_.count()) + "\n";
  }
  Result save(const std::string& path) const override {
    handeye::ByteWriter w;
    w.u32(static_cast<std::uint32_t>(s_.shape.n_in()));
    w.u32(static_cast<std::uint32_t>(s_.shape.n_out()));
    for (const auto& n : s_.shape.inputs) w.str(n);
    for (const auto& n : s_.shape.outputs) w.str(n);
    w.u64(s_.count());
    w.f64s(s_.x);
    w.f64s(s_.y);
    return handeye::write_file_atomically(path, handeye::frame_file(kMagic, 1, w.bytes()));
  }
  Result load(const std::string& path) override {
    std::string bytes;
    if (Result r = handeye::read_file(path, bytes); !r) return r;
    if (std::string bad = handeye::check_frame(bytes, kMagic, 1, "an example_nearest model");
        !bad.empty()) {
      return Result::failure(path + ": " + bad);
    }
    handeye::ByteReader r(bytes, handeye::kFrameHeader, bytes.size() - 4);
    Samples s;
    const std::uint32_t n = r.u32(), m = r.u32();
    if (n > 64 || m > 64) return Result::failure(path + ": implausible dimensions");
    for (std::uint32_t i = 0; i < n; ++i) s.shape.inputs.push_back(r.str());
    for (std::uint32_t i = 0; i < m; ++i) s.shape.outputs.push_back(r.str());
    const std::uint64_t count = r.u64();
    s.x = r.f64s(count * n);
    s.y = r.f64s(count * m);
    if (!r.ok() || r.left() != 0) return Result::failure(path + ": malformed");
    s_ = std::move(s);
    return Result::success();
  }

 private:
  Samples s_;
};

}  // namespace

HANDEYE_PLUGIN(learner, Nearest, "example_nearest", "1.0.0")
