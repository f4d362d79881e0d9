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

int behaviours(const std::vector<std::string>& args) {
  bool json = false;
  unsigned movements = 10;
  double time_scale = 1;
  for (std::size_t i = 0; i < args.size(); ++i) {
    if (args[i] == "--json") {
      json = true;
    } else if (args[i] == "--babble" && i + 1 < args.size() && std::atoi(args[i + 1].c_str()) > 0) {
      movements = static_cast<unsigned>(std::atoi(args[++i].c_str()));
    } else if (args[i] == "--time-scale" && i + 1 < args.size() && std::atof(args[i + 1].c_str()) > 0) {
      time_scale = std::atof(args[++i].c_str());
    } else {
      std::fprintf(stderr, "handeye-bench behaviours: bad argument '%s'\n", args[i].c_str());
      return 2;
    }
  }
  const std::string src = HANDEYE_SOURCE_DIR;
  const std::string state =
      (std::filesystem::temp_directory_path() / "handeye-bench-behaviours").string();
  std::filesystem::remove_all(state);
  const std::filesystem::path plugins = std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() /
                               "lib/handeye/plugins";
  std::string error;
  const std::string text = tools::in_process_config(
      src, plugins.string(), state, error,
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
    std::printf("{\"period_us\": %.0f, \"babble_movements\": %u, \"time_scale\": %g, \"wall_s\": %.1f, "
                "\"completed\": %s, \"overruns\": %llu, \"tasks\": [",
                period_us, movements, time_scale, wall_s, stuck.empty() ? "true" : "false",
                static_cast<unsigned long long>(overruns));
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Row& r = rows[i];
      std::printf("%s{\"name\": \"%s\", \"runs\": %llu, \"p50_us\": %.1f, \"p99_us\": %.1f, "
                  "\"max_us\": %.1f, \"mean_us\": %.2f, \"p99_share_of_period\": %.4f}",
                  i == 0 ? "" : ", ", r.name.c_str(), static_cast<unsigned long long>(r.runs),
                  r.s.p50_us, r.s.p99_us, r.s.max_us, r.s.mean_us, r.s.p99_us / period_us);
    }
    std::printf("]}\n");
  } else {
    std::printf("behaviours: %u babbling movements, then track, explore, confirm, grasp, release "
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
    std::fprintf(stderr, "handeye-bench behaviours: the %s goal did not end in time:\n%s", stuck.c_str(),
                 driver.transcript().c_str());
    return 1;
  }
  return 0;
}

}  // namespace handeye::bench
