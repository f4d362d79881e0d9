// The project's LWPR (plugins/learner/lwpr) beside the reference C library
// on the reference workloads of tests/data/lwpr, for tools/bench/lwpr-reference
// (which builds it against a reference source tree the project does not ship).
//
//   side_by_side DATA side [WORKLOAD] [ROUNDS]  alternating rounds, medians
//   side_by_side DATA ours|ref WORKLOAD         one library, one pass (for callgrind)
//   side_by_side DATA dump                      every 97th update's output and every
//                                               test prediction, bound and Jacobian
//                                               value as hex floats (ours): a change
//                                               that keeps the bits keeps this text
//
// Workloads: cross_A1 (2 inputs, diagonal metric), cross_A2 (full metric,
// meta-learning), handeye6x3_diag and handeye6x3_full (the hand-eye map, 6 in,
// 3 out, Table II's parameters), each in the reference's presentation order.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>
extern "C" {
#include "lwpr.h"
}
#include "lwpr_model.hpp"

namespace {

using Rows = std::vector<std::vector<double>>;

Rows csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) {
    std::fprintf(stderr, "side_by_side: cannot read %s\n", path.c_str());
    std::exit(2);
  }
  std::string line;
  Rows rows;
  std::getline(in, line);  // the header
  while (std::getline(in, line)) {
    std::vector<double> row;
    std::stringstream s(line);
    for (std::string cell; std::getline(s, cell, ',');) row.push_back(std::strtod(cell.c_str(), nullptr));
    rows.push_back(std::move(row));
  }
  return rows;
}

struct Workload {
  std::string name;
  int n_in = 0, n_out = 0;
  double init_D = 0;
  bool full = false;  // full metric with meta-learning, else diag_only
  Rows train_x, train_y, test_x;
};

std::vector<Workload> workloads(const std::string& data) {
  std::vector<Workload> out;
  const Rows train = csv(data + "/lwpr/cross_train.csv"), order = csv(data + "/lwpr/cross_order.csv"),
             grid = csv(data + "/lwpr/cross_test_grid.csv");
  for (int full = 0; full < 2; ++full) {
    Workload w{full ? "cross_A2" : "cross_A1", 2, 1, full ? 25.0 : 50.0, full != 0, {}, {}, {}};
    for (const auto& o : order) {
      const auto& t = train[static_cast<std::size_t>(o[2])];
      w.train_x.push_back({t[1], t[2]});
      w.train_y.push_back({t[3]});
    }
    for (const auto& g : grid) w.test_x.push_back({g[1], g[2]});
    out.push_back(w);
  }
  const Rows map = csv(data + "/handeye/handeye_map.csv"), order6 = csv(data + "/lwpr/handeye6x3_order.csv");
  for (int full = 0; full < 2; ++full) {
    Workload w{full ? "handeye6x3_full" : "handeye6x3_diag", 6, 3, 50.0, full != 0, {}, {}, {}};
    for (const auto& o : order6) {
      const auto& r = map[static_cast<std::size_t>(o[1])];
      w.train_x.push_back({r.begin(), r.begin() + 6});
      w.train_y.push_back({r.begin() + 6, r.begin() + 9});
    }
    for (std::size_t i = 1000; i < 1200; ++i) w.test_x.push_back({map[i].begin(), map[i].begin() + 6});
    out.push_back(w);
  }
  return out;
}

double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The same parameters for both: w_gen 0.2, init_alpha 250, meta_rate 250,
// a diagonal init_D; diag_only without meta, or the full metric with it.
struct Reference {
  LWPR_Model m{};
  explicit Reference(const Workload& w) {
    lwpr_init_model(&m, w.n_in, w.n_out, "reference");
    std::vector<double> d(static_cast<std::size_t>(w.n_in), w.init_D);
    lwpr_set_init_D_diagonal(&m, d.data());
    lwpr_set_init_alpha(&m, 250);
    m.w_gen = 0.2;
    m.diag_only = w.full ? 0 : 1;
    m.meta = w.full ? 1 : 0;
    m.meta_rate = 250;
  }
  ~Reference() { lwpr_free_model(&m); }
  Reference(const Reference&) = delete;
  Reference& operator=(const Reference&) = delete;
  void update(const double* x, const double* y) {
    double yp[3];
    lwpr_update(&m, x, y, yp, nullptr);
  }
  void predict(const double* x, double* y) const { lwpr_predict(&m, x, 0.001, y, nullptr, nullptr); }
  int fields(int d) const { return m.sub[d].numRFS; }
};

struct Ours {
  handeye::lwpr::Model m;
  static handeye::lwpr::Parameters parameters(const Workload& w) {
    handeye::lwpr::Parameters p;
    p.n_in = w.n_in;
    p.n_out = w.n_out;
    const auto n = static_cast<std::size_t>(w.n_in);
    p.init_D.assign(n * n, 0.0);
    for (std::size_t i = 0; i < n; ++i) p.init_D[i * (n + 1)] = w.init_D;
    p.init_alpha.assign(n * n, 250);
    p.w_gen = 0.2;
    p.diag_only = !w.full;
    p.meta = w.full;
    p.meta_rate = 250;
    return p;
  }
  explicit Ours(const Workload& w) : m(parameters(w)) {}
  void update(const double* x, const double* y) { m.update(x, y, nullptr); }
  void predict(const double* x, double* y) const { m.predict(x, y, nullptr, 0.001); }
  int fields(int d) const { return static_cast<int>(m.receptive_fields(d)); }
};

template <class L>
double train(L& l, const Workload& w) {
  const double t0 = now();
  for (std::size_t k = 0; k < w.train_x.size(); ++k) l.update(w.train_x[k].data(), w.train_y[k].data());
  return now() - t0;
}

template <class L>
double predict_all(const L& l, const Workload& w, int repeat, double& sink) {
  double y[3];
  const double t0 = now();
  for (int r = 0; r < repeat; ++r) {
    for (const auto& x : w.test_x) {
      l.predict(x.data(), y);
      sink += y[0];
    }
  }
  return (now() - t0) / repeat;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: side_by_side DATA side|ours|ref|dump [WORKLOAD] [ROUNDS]\n");
    return 2;
  }
  const std::string data = argv[1], mode = argv[2], only = argc > 3 ? argv[3] : "";
  const int rounds = argc > 4 ? std::max(1, std::atoi(argv[4])) : 7;
  double sink = 0;
  for (const Workload& w : workloads(data)) {
    if (!only.empty() && w.name != only) continue;
    if (mode == "ref") {
      Reference r(w);
      train(r, w);
      predict_all(r, w, 1, sink);
    } else if (mode == "ours") {
      Ours o(w);
      train(o, w);
      predict_all(o, w, 1, sink);
    } else if (mode == "dump") {
      Ours o(w);
      for (std::size_t k = 0; k < w.train_x.size(); ++k) {
        double yp[3];
        o.m.update(w.train_x[k].data(), w.train_y[k].data(), yp);
        if (k % 97 == 0)
          for (int d = 0; d < w.n_out; ++d) std::printf("%s u%zu %a\n", w.name.c_str(), k, yp[d]);
      }
      for (int d = 0; d < w.n_out; ++d) std::printf("%s rfs %d\n", w.name.c_str(), o.fields(d));
      for (const auto& x : w.test_x) {
        double y[3], c[3], J[18], yj[3];
        o.m.predict(x.data(), y, c, 0.001);
        o.m.predict_jacobian(x.data(), yj, J, 0.001);
        for (int d = 0; d < w.n_out; ++d)
          std::printf("%s %a %a %a %a\n", w.name.c_str(), y[d], c[d], yj[d], J[d]);
      }
    } else if (mode == "side") {
      if (w.name == workloads(data).front().name || !only.empty()) {
        std::printf("ours: %s kernels, e^x from %s\n",
                    handeye::lwpr::Model::best_isa() == handeye::lwpr::Model::Isa::avx ? "AVX" : "baseline",
                    handeye::lwpr::exp_core_in_use() ? "libm's exp core" : "std::exp");
      }
      std::vector<double> ref_u, our_u, ref_p, our_p;
      double worst = 0;
      int field_difference = 0;
      const int repeat = std::max(1, static_cast<int>(20000 / w.test_x.size()));
      for (int k = 0; k < rounds; ++k) {
        Reference r(w);
        Ours o(w);
        // Alternate which goes first.
        if (k % 2 == 0) {
          ref_u.push_back(train(r, w));
          our_u.push_back(train(o, w));
          ref_p.push_back(predict_all(r, w, repeat, sink));
          our_p.push_back(predict_all(o, w, repeat, sink));
        } else {
          our_u.push_back(train(o, w));
          ref_u.push_back(train(r, w));
          our_p.push_back(predict_all(o, w, repeat, sink));
          ref_p.push_back(predict_all(r, w, repeat, sink));
        }
        if (k == 0) {
          for (int d = 0; d < w.n_out; ++d) field_difference += std::abs(r.fields(d) - o.fields(d));
          for (const auto& x : w.test_x) {
            double a[3], b[3];
            r.predict(x.data(), a);
            o.predict(x.data(), b);
            for (int d = 0; d < w.n_out; ++d)
              worst = std::max(worst, std::fabs(a[d] - b[d]) / std::max(std::fabs(a[d]), 1e-300));
          }
        }
      }
      const double n = static_cast<double>(w.train_x.size()), m = static_cast<double>(w.test_x.size());
      std::printf(
          "%-16s updates/s reference %8.0f ours %8.0f x%.2f | predictions/s reference %9.0f ours %9.0f "
          "x%.2f | fields differ by %d, worst relative difference %.2g\n",
          w.name.c_str(), n / median(ref_u), n / median(our_u), median(ref_u) / median(our_u),
          m / median(ref_p), m / median(our_p), median(ref_p) / median(our_p), field_difference, worst);
    } else {
      std::fprintf(stderr, "side_by_side: unknown mode '%s'\n", mode.c_str());
      return 2;
    }
  }
  if (sink == 1e300) std::puts("");
  return 0;
}
