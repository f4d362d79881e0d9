// handeye-bench learner: a learner plugin, through the SDK's learner
// interface, on two data sets:
//   cross_A1     the reference LWPR library's cross run (2 in, 1 out): its
//                exact presentation order, nMSE on the noiseless grid;
//   handeye_6x3  the simulated platform's stereo hand-eye map (6 in, 3 out,
//                tests/data/handeye): the first 1000 rows, 20 epochs in the
//                reference's presentation order (lwpr/handeye6x3_order.csv),
//                nMSE per output on the last 200 rows.
// Parameters per learner and data set: <data>/bench/<learner>_<dataset>.yaml.
// One JSON object (or line) per data set: updates/s and predictions/s (best
// of --rounds fresh models), p99 latency per call (every update of the
// first round, training from scratch; every prediction of the trained
// model), bytes per local model, local models and nMSE per output (17
// digits, so that runs can be compared).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bench.hpp"
#include "config.hpp"
#include "csv.hpp"
#include "learner_plugin.hpp"

namespace handeye::bench {
namespace {

using Rows = std::vector<std::vector<double>>;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct DataSet {
  std::string name;
  MapShape shape;
  Rows train_x, train_y;  // one row per update, in update order
  Rows test_x, test_y;    // nMSE
};

bool columns(const CsvTable& t, const std::vector<std::string>& names, const std::string& file,
             std::vector<int>& out) {
  out.clear();
  for (const auto& n : names) {
    out.push_back(t.column(n));
    if (out.back() < 0) {
      std::fprintf(stderr, "handeye-bench learner: %s: no column '%s'\n", file.c_str(), n.c_str());
      return false;
    }
  }
  return true;
}

void pick(const std::vector<double>& row, const std::vector<int>& cols, std::vector<double>& out) {
  out.clear();
  for (int c : cols) out.push_back(row[static_cast<std::size_t>(c)]);
}

bool load_cross(const std::string& dir, DataSet& d) {
  auto train = read_csv(dir + "/lwpr/cross_train.csv");
  auto order = read_csv(dir + "/lwpr/cross_order.csv");
  auto grid = read_csv(dir + "/lwpr/cross_test_grid.csv");
  for (const auto* t : {&train, &order, &grid}) {
    if (!*t) {
      std::fprintf(stderr, "handeye-bench learner: %s\n", t->error().c_str());
      return false;
    }
  }
  d.name = "cross_A1";
  d.shape = {{"x1", "x2"}, {"y"}};
  std::vector<int> in, out, gin, gout;
  const int idx = order.value().column("idx");
  if (idx < 0 || !columns(train.value(), {"x1", "x2"}, "cross_train.csv", in) ||
      !columns(train.value(), {"y_noisy"}, "cross_train.csv", out) ||
      !columns(grid.value(), {"x1", "x2"}, "cross_test_grid.csv", gin) ||
      !columns(grid.value(), {"y_true"}, "cross_test_grid.csv", gout)) {
    return false;
  }
  std::vector<double> x, y;
  for (const auto& o : order.value().rows) {
    const auto& row =
        train.value().rows.at(static_cast<std::size_t>(o[static_cast<std::size_t>(idx)]));
    pick(row, in, x);
    pick(row, out, y);
    d.train_x.push_back(x);
    d.train_y.push_back(y);
  }
  for (const auto& row : grid.value().rows) {
    pick(row, gin, x);
    pick(row, gout, y);
    d.test_x.push_back(x);
    d.test_y.push_back(y);
  }
  return true;
}

bool load_handeye(const std::string& dir, DataSet& d) {
  const std::string file = dir + "/handeye/handeye_map.csv";
  auto t = read_csv(file);
  if (!t) {
    std::fprintf(stderr, "handeye-bench learner: %s\n", t.error().c_str());
    return false;
  }
  d.name = "handeye_6x3";
  d.shape = {{"xl", "yl", "xr", "yr", "pan", "tilt"}, {"j1", "j2", "j3"}};
  std::vector<int> in, out;
  if (!columns(t.value(), d.shape.inputs, file, in) ||
      !columns(t.value(), d.shape.outputs, file, out))
    return false;
  const Rows& rows = t.value().rows;
  if (rows.size() < 1200) {
    std::fprintf(stderr, "handeye-bench learner: %s: expected 1200 rows, found %zu\n", file.c_str(),
                 rows.size());
    return false;
  }
  const std::string order_file = dir + "/lwpr/handeye6x3_order.csv";
  auto order = read_csv(order_file);
  if (!order) {
    std::fprintf(stderr, "handeye-bench learner: %s\n", order.error().c_str());
    return false;
  }
  const int idx = order.value().column("idx");
  if (idx < 0) {
    std::fprintf(stderr, "handeye-bench learner: %s: no column 'idx'\n", order_file.c_str());
    return false;
  }
  std::vector<double> x, y;
  for (const auto& o : order.value().rows) {
    const double i = o[static_cast<std::size_t>(idx)];
    if (!(i >= 0 && i < 1000 && i == std::floor(i))) {
      std::fprintf(stderr, "handeye-bench learner: %s: row %.17g is not a training row (0-999)\n",
                   order_file.c_str(), i);
      return false;
    }
    pick(rows[static_cast<std::size_t>(i)], in, x);
    pick(rows[static_cast<std::size_t>(i)], out, y);
    d.train_x.push_back(x);
    d.train_y.push_back(y);
  }
  for (std::size_t i = 1000; i < 1200; ++i) {
    pick(rows[i], in, x);
    pick(rows[i], out, y);
    d.test_x.push_back(x);
    d.test_y.push_back(y);
  }
  return true;
}

struct Figures {
  double updates_per_s = 0, predictions_per_s = 0, update_p99_us = 0, predict_p99_us = 0,
         bytes_per_local_model = 0;
  std::vector<std::size_t> local_models;
  std::vector<double> nmse;
};

bool run(const DataSet& d, const std::string& learner, const std::string& dir,
         const std::vector<std::string>& path, int rounds, Figures& f) {
  const std::string params_file = dir + "/bench/" + learner + "_" + d.name + ".yaml";
  double best_update_s = 1e30, best_predict_s = 1e30, sink = 0;
  std::vector<double> update_us, predict_us;
  const std::size_t n_out = d.shape.outputs.size();
  std::vector<double> y(n_out);
  for (int round = 0; round < rounds; ++round) {
    auto params = load_params(params_file, {}, "params");
    if (!params) {
      std::fprintf(stderr, "handeye-bench learner: %s\n", params.error().c_str());
      return false;
    }
    auto l = open_learner(learner, path, std::move(params.value()));
    if (!l) {
      std::fprintf(stderr, "handeye-bench learner: %s\n", l.error().c_str());
      return false;
    }
    Learner& le = *l.value().learner;
    if (const Result r = le.reset(d.shape, nullptr); !r) {
      std::fprintf(stderr, "handeye-bench learner: %s: %s\n", params_file.c_str(),
                   r.message().c_str());
      return false;
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (round == 0) {
      // Per-call latency while the model grows from nothing, as a new
      // robot's learner does.
      for (std::size_t k = 0; k < d.train_x.size(); ++k) {
        const auto c0 = std::chrono::steady_clock::now();
        (void)le.update(d.train_x[k], d.train_y[k]);
        update_us.push_back(seconds_since(c0) * 1e6);
      }
    } else {
      for (std::size_t k = 0; k < d.train_x.size(); ++k)
        (void)le.update(d.train_x[k], d.train_y[k]);
    }
    best_update_s = std::min(best_update_s, seconds_since(t0));
    const auto map = le.snapshot();
    const int repeat = std::max<int>(1, static_cast<int>(20000 / d.test_x.size()));
    const auto t1 = std::chrono::steady_clock::now();
    for (int k = 0; k < repeat; ++k) {
      for (const auto& x : d.test_x) {
        map->predict(x.data(), y.data(), nullptr, nullptr);
        sink += y[0];
      }
    }
    best_predict_s = std::min(best_predict_s, seconds_since(t1) / repeat);
    // nMSE per output on the test rows.
    std::vector<double> mean(n_out, 0.0), se(n_out, 0.0), var(n_out, 0.0);
    for (const auto& t : d.test_y) {
      for (std::size_t j = 0; j < n_out; ++j)
        mean[j] += t[j] / static_cast<double>(d.test_y.size());
    }
    for (std::size_t i = 0; i < d.test_x.size(); ++i) {
      map->predict(d.test_x[i].data(), y.data(), nullptr, nullptr);
      for (std::size_t j = 0; j < n_out; ++j) {
        se[j] += (y[j] - d.test_y[i][j]) * (y[j] - d.test_y[i][j]);
        var[j] += (d.test_y[i][j] - mean[j]) * (d.test_y[i][j] - mean[j]);
      }
    }
    f.nmse.assign(n_out, 0.0);
    for (std::size_t j = 0; j < n_out; ++j) f.nmse[j] = var[j] > 0 ? se[j] / var[j] : 0.0;
    const LearnerStats s = le.stats();
    f.local_models = s.local_models;
    std::size_t total = 0;
    for (std::size_t m : s.local_models) total += m;
    f.bytes_per_local_model =
        static_cast<double>(s.bytes) / static_cast<double>(std::max<std::size_t>(total, 1));
    if (round == 0) {
      const auto trained = le.snapshot();
      for (const auto& x : d.test_x) {
        const auto c0 = std::chrono::steady_clock::now();
        trained->predict(x.data(), y.data(), nullptr, nullptr);
        predict_us.push_back(seconds_since(c0) * 1e6);
        sink += y[0];
      }
    }
  }
  f.updates_per_s = static_cast<double>(d.train_x.size()) / best_update_s;
  f.predictions_per_s = static_cast<double>(d.test_x.size()) / best_predict_s;
  f.update_p99_us = percentiles(update_us).p99;
  f.predict_p99_us = percentiles(predict_us).p99;
  if (sink == 1e300) std::printf(" ");  // keeps the timed predictions from being optimised away
  return true;
}

std::string join(const std::vector<double>& v, const char* fmt) {
  std::string s;
  char buf[64];
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof buf, fmt, v[i]);
    s += (i ? ", " : "") + std::string(buf);
  }
  return s;
}

struct Options {
  bool json = false;
  int rounds = 3;
  std::string data = std::string(HANDEYE_SOURCE_DIR) + "/tests/data";
  std::string name = "lwpr", plugin_path, only;
};

void define(CLI::App& sub, Options& o) {
  sub.add_flag("--json", o.json, "one JSON line per data set");
  sub.add_option("--rounds", o.rounds, "fresh models timed (the best counts)")
      ->check(CLI::Range(1, 1000));
  sub.add_option("--data", o.data, "the data directory (tests/data's layout)")
      ->check(CLI::ExistingDirectory);
  sub.add_option("--learner", o.name, "the learner plugin");
  sub.add_option("--plugin-path", o.plugin_path, "where it is looked for, DIR[:DIR...]");
  sub.add_option("--dataset", o.only, "only this data set")
      ->check(CLI::Validator(
          [](std::string& s) -> std::string {
            return s == "cross_A1" || s == "handeye_6x3"
                       ? ""
                       : "unknown data set '" + s + "' (cross_A1, handeye_6x3)";
          },
          "cross_A1|handeye_6x3"));
}

int learner(const Options& o) {
  const bool json = o.json;
  const int rounds = o.rounds;
  const std::string &data = o.data, &name = o.name, &plugin_path = o.plugin_path, &only = o.only;
  const std::vector<std::string> path = plugin_path.empty()
                                            ? std::vector<std::string>{default_plugin_dir()}
                                            : split_search_path(plugin_path);
  for (auto load : {load_cross, load_handeye}) {
    DataSet d;
    if (!load(data, d)) return 1;
    if (!only.empty() && d.name != only) continue;
    Figures f;
    if (!run(d, name, data, path, rounds, f)) return 1;
    const std::vector<double> lm(f.local_models.begin(), f.local_models.end());
    if (json) {
      tools::print_json({{"dataset", d.name},
                         {"learner", name},
                         {"updates_per_s", tools::rounded(f.updates_per_s, 0)},
                         {"predictions_per_s", tools::rounded(f.predictions_per_s, 0)},
                         {"update_p99_us", tools::rounded(f.update_p99_us, 3)},
                         {"predict_p99_us", tools::rounded(f.predict_p99_us, 3)},
                         {"bytes_per_local_model", tools::rounded(f.bytes_per_local_model, 0)},
                         {"local_models", f.local_models},
                         {"nmse", f.nmse}});
    } else {
      std::printf(
          "%-12s %s: %.0f updates/s, %.0f predictions/s, p99 %.2f / %.2f us, %.0f B per local "
          "model, "
          "local models [%s], nMSE [%s]\n",
          d.name.c_str(), name.c_str(), f.updates_per_s, f.predictions_per_s, f.update_p99_us,
          f.predict_p99_us, f.bytes_per_local_model, join(lm, "%.0f").c_str(),
          join(f.nmse, "%.4f").c_str());
    }
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

void add_learner(CLI::App& app, Run& chosen) {
  add<Options>(app, chosen, "learner",
               "a learner plugin on the reference's cross A1 replay and the 6x3 hand-eye map",
               define, learner);
}

}  // namespace handeye::bench
