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

bool number_arg(const std::vector<std::string>& a, std::size_t& i, double& out) {
  if (i + 1 >= a.size()) return false;
  char* end = nullptr;
  out = std::strtod(a[++i].c_str(), &end);
  return end != nullptr && *end == '\0' && std::isfinite(out);
}

void print_summary(const char* key, const LatencySummary& s, bool last) {
  std::printf("\"%s\": {\"p50\": %.0f, \"p99\": %.0f, \"p999\": %.0f, \"max\": %.1f}%s", key,
              s.p50_us, s.p99_us, s.p999_us, s.max_us, last ? "" : ", ");
}

}  // namespace

int executive(const std::vector<std::string>& args) {
  double seconds = 10, period_us = 1000, priority = 0, cpu = -1;
  bool json = false, histogram = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    bool ok = true;
    if (a == "--seconds") ok = number_arg(args, i, seconds) && seconds > 0;
    else if (a == "--period-us") ok = number_arg(args, i, period_us) && period_us >= 10;
    else if (a == "--priority") ok = number_arg(args, i, priority) && priority >= 0 && priority <= 99;
    else if (a == "--cpu") ok = number_arg(args, i, cpu) && cpu >= -1;
    else if (a == "--json") json = true;
    else if (a == "--histogram") histogram = true;
    else ok = false;
    if (!ok) {
      std::fprintf(stderr, "handeye-bench executive: bad argument '%s'\n", a.c_str());
      return 2;
    }
  }
  std::vector<std::string> warnings;
  lock_memory(warnings);
  MonotonicClock clock;
  const auto period_ns = static_cast<std::int64_t>(period_us * 1000);
  Executive exec(period_ns, clock);
  Trivial task;
  exec.add_task("trivial", task, 1);
  const auto cycles = static_cast<std::uint64_t>(seconds * 1e6 / period_us);
  for (const auto& w : exec.start({static_cast<int>(priority), static_cast<int>(cpu)})) {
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
    std::printf("{\"period_us\": %.0f, \"cycles\": %llu, \"overruns\": %llu, ", period_us,
                static_cast<unsigned long long>(exec.cycles()),
                static_cast<unsigned long long>(exec.overruns()));
    print_summary("wake_latency_us", wake, false);
    print_summary("exec_time_us", run, !histogram);
    if (histogram) {
      // The raw wake-up histogram, for pooling runs with a reference tool's.
      std::uint64_t overflow = 0;
      const auto b = exec.wake_latency().buckets(&overflow);
      std::printf("\"wake_latency_histogram_us\": [");
      for (std::size_t i = 0; i < b.size(); ++i) {
        std::printf("%s[%u, %llu]", i == 0 ? "" : ", ", b[i].first,
                    static_cast<unsigned long long>(b[i].second));
      }
      std::printf("], \"wake_latency_overflow\": %llu", static_cast<unsigned long long>(overflow));
    }
    std::printf("}\n");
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

}  // namespace handeye::bench
