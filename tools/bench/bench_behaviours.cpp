// handeye-bench behaviours: what the shipped behaviours cost the RT thread
// while they work. The daemon runs in-process on etc/experiment.yaml (the
// simulated robot, the eye, both networks, every behaviour; the default
// world, so that explore has the ball to find; DDS off), and the goal
// driver runs babble, track, explore, confirm (a reach), grasp and release.
// Each RT task's execution time is the executive's own histogram over the
// whole run; the share of the period is its p99 against the base period
// in wall-clock time (1 ms at --time-scale 1, the default).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "bench.hpp"
#include "common/goal_driver.hpp"
#include "config.hpp"
#include "daemon.hpp"
#include "executive.hpp"

namespace handeye::bench {

namespace {

struct Options {
  bool json = false;
  unsigned movements = 10;
  double time_scale = 1;
};

void define(CLI::App& sub, Options& o) {
  sub.add_flag("--json", o.json, "one JSON line");
  sub.add_option("--babble", o.movements, "babbling movements")->check(CLI::Range(1u, 100000u));
  sub.add_option("--time-scale", o.time_scale, "the simulation's speed against the wall clock")
      ->check(tools::positive());
}

int behaviours(const Options& o) {
  const bool json = o.json;
  const unsigned movements = o.movements;
  const double time_scale = o.time_scale;
  const std::string src = HANDEYE_SOURCE_DIR;
  const std::string state =
      (std::filesystem::temp_directory_path() / "handeye-bench-behaviours").string();
  std::filesystem::remove_all(state);
  const std::filesystem::path plugins =
      std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() /
      "lib/handeye/plugins";
  std::string error;
  const std::string text =
      tools::in_process_config(src, plugins.string(), state, error,
                               {{"time_scale: 5.0", "time_scale: " + std::to_string(time_scale)}});
  if (text.empty()) {
    std::fprintf(stderr, "handeye-bench behaviours: %s\n", error.c_str());
    return 1;
  }
  auto cfg = parse_config(text, src + "/etc/experiment.yaml");
  if (!cfg.ok()) {
    std::fprintf(stderr, "handeye-bench behaviours: %s\n", cfg.error().c_str());
    return 1;
  }
  Daemon d(cfg.value(), cfg.value().plugin_path);
  if (Result r = d.start(); !r) {
    std::fprintf(stderr, "handeye-bench behaviours: %s\n", r.message().c_str());
    return 1;
  }
  tools::GoalDriver driver(d);
  driver.pump(1.0, [] { return false; });
  const double t0 = now_ms();
  const std::string stuck = driver.run_script(movements);
  const double wall_s = (now_ms() - t0) * 1e-3;
  const Executive& ex = d.executive();
  // The wall-clock period: the executive's period divided by the time scale.
  const double period_us = static_cast<double>(cfg.value().period_ns) * 1e-3 / time_scale;
  struct Row {
    std::string name;
    std::uint64_t runs;
    LatencySummary s;
  };
  std::vector<Row> rows;
  for (std::size_t i = 0; i < ex.task_count(); ++i)
    rows.push_back({ex.task_name(i), ex.task_runs(i), ex.task_exec_time(i).summary()});
  const LatencySummary cycle = ex.cycle_time().summary();
  rows.push_back({"whole cycle", cycle.count, cycle});
  const std::uint64_t overruns = ex.overruns();
  d.stop();
  std::filesystem::remove_all(state);
  if (json) {
    tools::Json tasks = tools::Json::array();
    for (const Row& r : rows) {
      tasks.push_back({{"name", r.name},
                       {"runs", r.runs},
                       {"p50_us", tools::rounded(r.s.p50_us, 1)},
                       {"p99_us", tools::rounded(r.s.p99_us, 1)},
                       {"max_us", tools::rounded(r.s.max_us, 1)},
                       {"mean_us", tools::rounded(r.s.mean_us, 2)},
                       {"p99_share_of_period", tools::rounded(r.s.p99_us / period_us, 4)}});
    }
    tools::print_json({{"period_us", period_us},
                       {"babble_movements", movements},
                       {"time_scale", time_scale},
                       {"wall_s", tools::rounded(wall_s, 1)},
                       {"completed", stuck.empty()},
                       {"overruns", overruns},
                       {"tasks", tasks}});
  } else {
    std::printf(
        "behaviours: %u babbling movements, then track, explore, confirm, grasp, release "
        "(%.1f s, %s); period %.0f us, %llu overruns\n",
        movements, wall_s, stuck.empty() ? "every goal ended" : ("stuck at " + stuck).c_str(),
        period_us, static_cast<unsigned long long>(overruns));
    std::printf("%-16s %10s %8s %8s %8s %8s %8s\n", "task", "runs", "p50 us", "p99 us", "max us",
                "mean us", "p99/T");
    for (const Row& r : rows)
      std::printf("%-16s %10llu %8.1f %8.1f %8.1f %8.2f %8.4f\n", r.name.c_str(),
                  static_cast<unsigned long long>(r.runs), r.s.p50_us, r.s.p99_us, r.s.max_us,
                  r.s.mean_us, r.s.p99_us / period_us);
  }
  if (!stuck.empty()) {
    std::fprintf(stderr, "handeye-bench behaviours: the %s goal did not end in time:\n%s",
                 stuck.c_str(), driver.transcript().c_str());
    return 1;
  }
  return 0;
}

}  // namespace

void add_behaviours(CLI::App& app, Run& chosen) {
  add<Options>(app, chosen, "behaviours",
               "the RT tasks' execution times while the shipped behaviours run their goals on the "
               "simulated robot",
               define, behaviours);
}

}  // namespace handeye::bench
