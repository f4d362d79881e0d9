// handeye-bench subcommands.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "common/cli.hpp"

namespace handeye::bench {

struct Percentiles {
  double p50 = 0, p99 = 0;
};

/// The 50th and 99th percentiles (nearest rank) of samples.
inline Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::min(i == 0 ? 0 : i - 1, v.size() - 1)];
  };
  return {at(0.50), at(0.99)};
}

/// Milliseconds on the steady clock.
inline double now_ms() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// `p` as JSON, {"p50": ..., "p99": ...}, rounded to `decimals` places.
inline tools::Json percentiles_json(const Percentiles& p, int decimals) {
  return {{"p50", tools::rounded(p.p50, decimals)}, {"p99", tools::rounded(p.p99, decimals)}};
}

/// What a subcommand does once its options are parsed: its exit status.
using Run = std::function<int()>;

/// Adds subcommand `name` to `app`, its options bound to an Options of its
/// own (made by `define`); parsing it sets `chosen` to `body` on them.
template <class Options>
CLI::App* add(CLI::App& app, Run& chosen, const char* name, const char* help,
              void (*define)(CLI::App&, Options&), int (*body)(const Options&)) {
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(name, help);
  define(*sub, *o);
  sub->callback([o, body, &chosen] { chosen = [o, body] { return body(*o); }; });
  return sub;
}

// Each adds its subcommand to handeye-bench (bench_<name>.cpp says what it
// measures; `handeye-bench NAME --help` its options).
void add_executive(CLI::App& app, Run& chosen);
void add_sim(CLI::App& app, Run& chosen);
void add_learner(CLI::App& app, Run& chosen);
void add_vision(CLI::App& app, Run& chosen);
void add_dds(CLI::App& app, Run& chosen);
void add_behaviours(CLI::App& app, Run& chosen);
void add_servo(CLI::App& app, Run& chosen);
void add_camera(CLI::App& app, Run& chosen);
void add_reachability(CLI::App& app, Run& chosen);

}  // namespace handeye::bench
