// handeye-bench learner: LWPR replaying the reference's cross A1 run:
// updates/s, predictions/s, per-call latency and memory per receptive field.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bench.hpp"
#include "csv.hpp"
#include "lwpr_model.hpp"

namespace handeye::bench {
namespace {

using Table = std::vector<std::vector<double>>;

bool read_csv(const std::string& path, Table& rows) {
  auto t = handeye::read_csv(path);
  if (!t) {
    std::fprintf(stderr, "handeye-bench learner: %s\n", t.error().c_str());
    return false;
  }
  rows = std::move(t.value().rows);
  return true;
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double p99(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.99 * static_cast<double>(v.size()))) - 1)];
}

std::size_t rf_bytes(const lwpr::ReceptiveField& rf) {
  std::size_t b = sizeof(rf);
  for (const std::vector<double>* v :
       {&rf.c, &rf.D, &rf.M, &rf.alpha, &rf.b, &rf.h, &rf.mean_x, &rf.var_x, &rf.U, &rf.P,
        &rf.SXresYres, &rf.SSXres, &rf.beta, &rf.SSs2, &rf.SSYres, &rf.H, &rf.r, &rf.sum_w,
        &rf.sum_e_cv2, &rf.n_data, &rf.lambda, &rf.s}) {
    b += v->capacity() * sizeof(double);
  }
  return b;
}

}  // namespace

int learner(const std::vector<std::string>& args) {
  bool json = false;
  int rounds = 5;
  std::string data = std::string(HANDEYE_SOURCE_DIR) + "/tests/data/lwpr";
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--json") json = true;
    else if (args[i] == "--rounds" && i + 1 < args.size()) rounds = std::max(1, std::atoi(args[++i].c_str()));
    else if (args[i] == "--data" && i + 1 < args.size()) data = args[++i];
    else {
      std::fprintf(stderr, "handeye-bench learner: bad argument '%s'\n", args[i].c_str());
      return 2;
    }
  }
  Table train, order, grid;
  if (!read_csv(data + "/cross_train.csv", train) || !read_csv(data + "/cross_order.csv", order) ||
      !read_csv(data + "/cross_test_grid.csv", grid) || grid.empty()) {
    std::fprintf(stderr, "handeye-bench learner: cannot read the cross data in %s\n", data.c_str());
    return 2;
  }
  lwpr::Parameters p;
  p.n_in = 2;
  p.n_out = 1;
  p.init_D = {50, 0, 0, 50};
  p.init_alpha = {250, 250, 250, 250};
  p.w_gen = 0.2;
  // Throughput: the whole 20-epoch replay, best of `rounds` fresh models.
  double best_update_s = 1e30, best_predict_s = 1e30;
  std::size_t rfs = 0, bytes = 0;
  double sink = 0, nmse = 0;
  std::vector<double> update_us, predict_us;
  for (int round = 0; round < rounds; ++round) {
    lwpr::Model m(p);
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& o : order) {
      const auto& t = train[static_cast<std::size_t>(o[2])];
      const double x[2] = {t[1], t[2]}, y[1] = {t[3]};
      m.update(x, y, nullptr);
    }
    best_update_s = std::min(best_update_s, seconds_since(t0));
    const auto t1 = std::chrono::steady_clock::now();
    for (int k = 0; k < 10; ++k) {
      for (const auto& g : grid) {
        const double x[2] = {g[1], g[2]};
        double y = 0;
        m.predict(x, &y, nullptr);
        sink += y;
      }
    }
    best_predict_s = std::min(best_predict_s, seconds_since(t1));
    rfs = m.receptive_fields(0);
    // nMSE on the noiseless grid: squared error over the targets' variance.
    double mean = 0, se = 0, var = 0;
    for (const auto& g : grid) mean += g[3];
    mean /= static_cast<double>(grid.size());
    for (const auto& g : grid) {
      const double x[2] = {g[1], g[2]};
      double y = 0;
      m.predict(x, &y, nullptr);
      se += (y - g[3]) * (y - g[3]);
      var += (g[3] - mean) * (g[3] - mean);
    }
    nmse = se / var;
    bytes = 0;
    for (const auto& rf : m.sub_models()[0].rfs) bytes += rf_bytes(rf);
    if (round == 0) {
      // Per-call latency on a trained model (one more epoch, timed call by call).
      for (std::size_t k = 0; k < 500; ++k) {
        const auto& t = train[static_cast<std::size_t>(order[k][2])];
        const double x[2] = {t[1], t[2]}, y[1] = {t[3]};
        const auto c0 = std::chrono::steady_clock::now();
        m.update(x, y, nullptr);
        update_us.push_back(seconds_since(c0) * 1e6);
      }
      for (const auto& g : grid) {
        const double x[2] = {g[1], g[2]};
        double y = 0;
        const auto c0 = std::chrono::steady_clock::now();
        m.predict(x, &y, nullptr);
        predict_us.push_back(seconds_since(c0) * 1e6);
        sink += y;
      }
    }
  }
  const double ups = static_cast<double>(order.size()) / best_update_s;
  const double pps = 10.0 * static_cast<double>(grid.size()) / best_predict_s;
  if (json) {
    std::printf("{\"dataset\": \"cross_A1\", \"learner\": \"lwpr\", \"updates_per_s\": %.0f, "
                "\"predictions_per_s\": %.0f, \"update_p99_us\": %.3f, \"predict_p99_us\": %.3f, "
                "\"bytes_per_local_model\": %.0f, \"local_models\": [%zu], \"nmse\": [%.6f]}\n",
                ups, pps, p99(update_us), p99(predict_us),
                static_cast<double>(bytes) / static_cast<double>(std::max<std::size_t>(rfs, 1)), rfs,
                nmse);
  } else {
    std::printf("cross A1 (%zu RFs, nMSE %.4f): %.0f updates/s, %.0f predictions/s, p99 %.2f / %.2f us, "
                "%.0f B/RF (checksum %g)\n",
                rfs, nmse, ups, pps, p99(update_us), p99(predict_us),
                static_cast<double>(bytes) / static_cast<double>(std::max<std::size_t>(rfs, 1)), sink);
  }
  return 0;
}

}  // namespace handeye::bench
