#include <sys/mman.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench.hpp"
#include "executive.hpp"
#include "rt_setup.hpp"

namespace handeye::bench {
namespace {

// The trivial task: a little arithmetic the compiler cannot remove.
class Trivial final : public RtTask {
 public:
  void run(const CycleContext& ctx) noexcept override {
    acc_ = acc_ * 0.5 + static_cast<double>(ctx.cycle);
  }
  double acc_ = 0;
};

tools::Json summary_json(const LatencySummary& s) {
  return {{"p50", tools::rounded(s.p50_us, 0)},
          {"p99", tools::rounded(s.p99_us, 0)},
          {"p999", tools::rounded(s.p999_us, 0)},
          {"max", tools::rounded(s.max_us, 1)}};
}

struct Options {
  double seconds = 10, period_us = 1000;
  int priority = 0, cpu = -1;
  bool json = false, histogram = false;
};

void define(CLI::App& sub, Options& o) {
  sub.add_option("--seconds", o.seconds, "how long it runs")->check(tools::positive());
  sub.add_option("--period-us", o.period_us, "the cycle's period (us)")
      ->check(CLI::Range(10.0, 1e9));
  sub.add_option("--priority", o.priority, "SCHED_FIFO priority (0: the default scheduler)")
      ->check(CLI::Range(0, 99));
  sub.add_option("--cpu", o.cpu, "the CPU it is pinned to (-1: none)")->check(CLI::Range(-1, 1023));
  sub.add_flag("--json", o.json, "one JSON line");
  sub.add_flag("--histogram", o.histogram, "with --json, the raw wake-up histogram too");
}

int executive(const Options& o) {
  const double seconds = o.seconds, period_us = o.period_us;
  const int priority = o.priority, cpu = o.cpu;
  const bool json = o.json, histogram = o.histogram;
  std::vector<std::string> warnings;
  lock_memory(warnings);
  MonotonicClock clock;
  const auto period_ns = static_cast<std::int64_t>(period_us * 1000);
  Executive exec(period_ns, clock);
  Trivial task;
  exec.add_task("trivial", task, 1);
  const auto cycles = static_cast<std::uint64_t>(seconds * 1e6 / period_us);
  for (const auto& w : exec.start({priority, cpu})) {
    warnings.push_back(w);
  }
  for (const auto& w : warnings) std::fprintf(stderr, "handeye-bench: warning: %s\n", w.c_str());
  while (exec.cycles() < cycles) {
    timespec ts{0, 50'000'000};
    nanosleep(&ts, nullptr);
  }
  exec.stop();
  const LatencySummary wake = exec.wake_latency().summary();
  const LatencySummary run = exec.task_exec_time(0).summary();
  if (json) {
    tools::Json out = {{"period_us", period_us},
                       {"cycles", exec.cycles()},
                       {"overruns", exec.overruns()},
                       {"wake_latency_us", summary_json(wake)},
                       {"exec_time_us", summary_json(run)}};
    if (histogram) {
      // The raw wake-up histogram, for pooling runs with a reference tool's.
      std::uint64_t overflow = 0;
      tools::Json buckets = tools::Json::array();
      for (const auto& [us, n] : exec.wake_latency().buckets(&overflow)) buckets.push_back({us, n});
      out["wake_latency_histogram_us"] = buckets;
      out["wake_latency_overflow"] = overflow;
    }
    tools::print_json(out);
  } else {
    std::printf("period %.0f us, %llu cycles, %llu overruns\n", period_us,
                static_cast<unsigned long long>(exec.cycles()),
                static_cast<unsigned long long>(exec.overruns()));
    std::printf("wake latency us: p50 %.0f  p99 %.0f  p99.9 %.0f  max %.1f\n", wake.p50_us,
                wake.p99_us, wake.p999_us, wake.max_us);
    std::printf("exec time us:    p50 %.0f  p99 %.0f  p99.9 %.0f  max %.1f\n", run.p50_us,
                run.p99_us, run.p999_us, run.max_us);
  }
  return 0;
}

}  // namespace

void add_executive(CLI::App& app, Run& chosen) {
  add<Options>(
      app, chosen, "executive",
      "the executive with a trivial task: its wake-up latency and execution time percentiles",
      define, executive);
}

}  // namespace handeye::bench
