#include "executive.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <string>
#include <thread>
#include <vector>

namespace handeye {
namespace {

// Simulated time: sleeping jumps to the deadline (plus a configured wake-up
// lateness); tasks spend time by advancing the clock.
class FakeClock final : public Clock {
 public:
  std::int64_t now_ns() noexcept override { return t; }
  void sleep_until(std::int64_t deadline) noexcept override {
    if (deadline > t) t = deadline + lateness;
  }
  std::int64_t t = 0;
  std::int64_t lateness = 0;
};

class Recorder final : public RtTask {
 public:
  Recorder(std::string name, std::vector<std::string>& log, FakeClock& clock)
      : name_(std::move(name)), log_(log), clock_(clock) {}
  void run(const CycleContext& ctx) noexcept override {
    log_.push_back(name_ + "@" + std::to_string(ctx.cycle));
    starts.push_back(ctx.now_ns);
    periods.push_back(ctx.period_ns);
    auto it = spend.find(ctx.cycle);
    if (it != spend.end()) clock_.t += it->second;
  }
  std::map<std::uint64_t, std::int64_t> spend;  // cycle -> ns of work
  std::vector<std::int64_t> starts, periods;

 private:
  std::string name_;
  std::vector<std::string>& log_;
  FakeClock& clock_;
};

constexpr std::int64_t kP = 1'000'000;  // 1 ms

TEST(ExecutiveDeathTest, ABrokenPreconditionStopsNamingIt) {
  FakeClock clock;
  Executive e(1'000'000, clock);
  std::vector<std::string> log;
  Recorder a("a", log, clock);
  EXPECT_DEATH(e.add_task("never", a, 0),
               "precondition violated in add_task .*executive.cpp:[0-9]+.: a task runs every >= 1 "
               "cycles at an offset below that \\(every >= 1 && offset < every\\)");
  EXPECT_DEATH(e.add_task("late", a, 2, 2), "a task runs every >= 1 cycles");
}

TEST(Executive, RunsTasksInOrderAtTheirRates) {
  FakeClock clock;
  Executive e(kP, clock);
  std::vector<std::string> log;
  Recorder a("read", log, clock), b("slow", log, clock), c("write", log, clock);
  e.add_task("read", a, 1);
  e.add_task("slow", b, 3, 1);
  e.add_task("write", c, 1);
  e.run_cycles(5);
  EXPECT_EQ(log, (std::vector<std::string>{"read@0", "write@0", "read@1", "slow@1", "write@1",
                                            "read@2", "write@2", "read@3", "write@3", "read@4",
                                            "slow@4", "write@4"}));
  EXPECT_EQ(b.periods[0], 3 * kP) << "a task sees its own period";
  EXPECT_EQ(e.cycles(), 5u);
  EXPECT_EQ(e.task_runs(1), 2u);
  EXPECT_EQ(e.overruns(), 0u);
}

TEST(Executive, CyclesStartOnAbsoluteDeadlinesDespiteWork) {
  FakeClock clock;
  Executive e(kP, clock);
  std::vector<std::string> log;
  Recorder a("a", log, clock);
  for (std::uint64_t c = 0; c < 6; ++c) a.spend[c] = 400'000;  // 40% of a period
  e.add_task("a", a, 1);
  e.run_cycles(6);
  for (std::size_t i = 0; i < a.starts.size(); ++i) {
    EXPECT_EQ(a.starts[i], kP * static_cast<std::int64_t>(i + 1))
        << "absolute-time sleeps: work does not push the schedule back";
  }
  EXPECT_EQ(e.period_seen().summary().p50_us, 1000);
  EXPECT_EQ(e.task_exec_time(0).summary().p50_us, 400);
}

TEST(Executive, OverrunIsCountedRunsOnceLateAndNeverBursts) {
  FakeClock clock;
  Executive e(kP, clock);
  std::vector<std::string> log;
  Recorder a("a", log, clock);
  a.spend[3] = 2'500'000;  // cycle 3 takes 2.5 periods
  e.add_task("a", a, 1);
  e.run_cycles(8);
  // Deadlines 1,2,3,4 ms; cycle 3 ends at 6.5 ms having missed 5 and 6 ms.
  // The next cycle starts at once (6.5) and the schedule continues from there.
  EXPECT_EQ(a.starts, (std::vector<std::int64_t>{1'000'000, 2'000'000, 3'000'000, 4'000'000,
                                                 6'500'000, 7'500'000, 8'500'000, 9'500'000}));
  EXPECT_EQ(e.overruns(), 1u);
  EXPECT_EQ(e.missed_deadlines(), 2u);
  EXPECT_EQ(e.cycles(), 8u) << "no cycle is skipped";
  const LatencySummary seen = e.period_seen().summary();
  EXPECT_EQ(seen.count, 7u);
  EXPECT_EQ(seen.p50_us, 1000) << "the period does not double after an overrun";
  EXPECT_DOUBLE_EQ(seen.max_us, 2500);
}

TEST(Executive, EndingExactlyOnTheNextDeadlineIsNotAnOverrun) {
  FakeClock clock;
  Executive e(kP, clock);
  std::vector<std::string> log;
  Recorder a("a", log, clock);
  a.spend[0] = kP;
  e.add_task("a", a, 1);
  e.run_cycles(3);
  EXPECT_EQ(e.overruns(), 0u);
  EXPECT_EQ(a.starts, (std::vector<std::int64_t>{kP, 2 * kP, 3 * kP}));
}

TEST(Executive, WakeLatencyIsMeasuredAgainstTheDeadline) {
  FakeClock clock;
  clock.lateness = 37'000;
  Executive e(kP, clock);
  std::vector<std::string> log;
  Recorder a("a", log, clock);
  e.add_task("a", a, 1);
  e.run_cycles(10);
  const LatencySummary w = e.wake_latency().summary();
  EXPECT_EQ(w.count, 10u);
  EXPECT_EQ(w.p50_us, 37);
  EXPECT_DOUBLE_EQ(w.max_us, 37);
}

TEST(Executive, ScaledClockRunsFasterAndFreeRunningNeverSleeps) {
  ScaledClock fast(50.0);
  const std::int64_t t0 = fast.now_ns();
  fast.sleep_until(t0 + 500'000'000);  // half a second of executive time
  const std::int64_t t1 = fast.now_ns();
  EXPECT_GE(t1 - t0, 500'000'000);
  ScaledClock free(0.0);
  const std::int64_t f0 = free.now_ns();
  free.sleep_until(f0 + 3'600'000'000'000);  // an hour, at once
  EXPECT_EQ(free.now_ns(), f0 + 3'600'000'000'000);
  Executive e(kP, free);
  class Nop final : public RtTask {
   public:
    void run(const CycleContext&) noexcept override {}
  } nop;
  e.add_task("nop", nop, 1);
  e.run_cycles(1000);
  EXPECT_EQ(free.now_ns(), f0 + 3'600'000'000'000 + 1000 * kP) << "time moves a period per cycle";
  EXPECT_EQ(e.overruns(), 0u);
}

TEST(Executive, RealThreadRunsAndStops) {
  MonotonicClock clock;
  Executive e(kP, clock);
  std::vector<std::string> log;
  log.reserve(1 << 16);
  class Count final : public RtTask {
   public:
    void run(const CycleContext&) noexcept override { ++n; }
    std::atomic<int> n{0};
  } count;
  e.add_task("count", count, 1);
  bool started = false, stopped = false;
  e.set_thread_hooks([&] { started = true; }, [&] { stopped = true; });
  const auto warnings = e.start({0, -1});
  EXPECT_TRUE(warnings.empty());
  EXPECT_TRUE(e.running());
  while (e.cycles() < 20) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  e.stop();
  EXPECT_FALSE(e.running());
  EXPECT_TRUE(started);
  EXPECT_TRUE(stopped);
  EXPECT_EQ(static_cast<std::uint64_t>(count.n.load()), e.cycles());
}

}  // namespace
}  // namespace handeye
