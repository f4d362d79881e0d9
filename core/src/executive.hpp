// The fixed-rate executive: one RT thread, a base period, tasks at integer
// multiples of it, absolute-time sleeps.
//
// Overrun policy: when a cycle ends after the next deadline, the overrun is
// counted (with the number of deadlines missed), the next cycle starts at
// once, and the schedule is re-anchored to that start. There is never a burst
// of catch-up cycles and no cycle is skipped to wait for a later deadline, so
// one slow cycle costs one late cycle, not a doubled period. The period
// actually seen between cycle starts is recorded.
//
// Thread contract: add_task() and set_thread_hooks() before start() or
// run_cycles(); statistics accessors from any thread at any time.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <semaphore>
#include <string>
#include <thread>
#include <vector>

#include "handeye/component.hpp"
#include "histogram.hpp"

namespace handeye {

/// Time source of the executive: the real monotonic clock, or a simulated one
/// in tests.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual std::int64_t now_ns() noexcept = 0;
  virtual void sleep_until(std::int64_t deadline_ns) noexcept = 0;
};

/// CLOCK_MONOTONIC with clock_nanosleep(TIMER_ABSTIME).
class MonotonicClock final : public Clock {
 public:
  std::int64_t now_ns() noexcept override;
  void sleep_until(std::int64_t deadline_ns) noexcept override;
};

/// Executive time running `scale` times faster than CLOCK_MONOTONIC, from
/// the moment it is made; scale 0 is free-running virtual time, where a sleep
/// returns at once and time jumps to its deadline. For simulation: the
/// components see the same periods and so behave the same at any scale.
class ScaledClock final : public Clock {
 public:
  explicit ScaledClock(double scale);
  std::int64_t now_ns() noexcept override;
  void sleep_until(std::int64_t deadline_ns) noexcept override;

 private:
  MonotonicClock wall_;
  double scale_;
  std::int64_t origin_;
  std::atomic<std::int64_t> virtual_;
};

/// Work the executive runs on the RT thread. run() must not allocate, lock,
/// make system calls or throw.
class RtTask {
 public:
  virtual ~RtTask() = default;
  virtual void run(const CycleContext& ctx) noexcept = 0;
};

struct RtSettings {
  int priority = 0;  ///< SCHED_FIFO priority 1..99; 0 keeps SCHED_OTHER
  int cpu = -1;      ///< CPU to pin the RT thread to; -1 leaves it free
};

class Executive {
 public:
  Executive(std::int64_t period_ns, Clock& clock);
  ~Executive();
  Executive(const Executive&) = delete;
  Executive& operator=(const Executive&) = delete;

  /// Adds a task that runs on cycles where cycle % every == offset, in the
  /// order added. Demands (demand.hpp) every >= 1, offset < every, not running.
  void add_task(std::string name, RtTask& task, std::uint32_t every, std::uint32_t offset = 0);

  /// Called on the RT thread before its first cycle and after its last (not
  /// on the RT path: they may allocate). For tests and instrumentation.
  void set_thread_hooks(std::function<void()> on_start, std::function<void()> on_stop);

  /// Runs n cycles on the calling thread (tests and benchmarks).
  void run_cycles(std::uint64_t n) noexcept;

  /// Starts the RT thread. Returns a warning for each RT setting that could
  /// not be applied (the loop runs anyway).
  std::vector<std::string> start(const RtSettings& settings);
  /// Stops the RT thread after its current cycle and joins it.
  void stop();
  bool running() const noexcept { return thread_.joinable(); }

  std::int64_t period_ns() const noexcept { return period_ns_; }
  std::uint64_t cycles() const noexcept { return cycles_.load(std::memory_order_acquire); }
  std::uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }
  std::uint64_t missed_deadlines() const noexcept { return missed_.load(std::memory_order_relaxed); }
  const Histogram& wake_latency() const noexcept { return wake_; }
  const Histogram& cycle_time() const noexcept { return exec_; }
  const Histogram& period_seen() const noexcept { return period_seen_; }

  std::size_t task_count() const noexcept { return tasks_.size(); }
  const std::string& task_name(std::size_t i) const { return tasks_[i]->name; }
  std::uint32_t task_every(std::size_t i) const { return tasks_[i]->every; }
  const Histogram& task_exec_time(std::size_t i) const { return tasks_[i]->exec; }
  std::uint64_t task_runs(std::size_t i) const {
    return tasks_[i]->runs.load(std::memory_order_relaxed);
  }

 private:
  struct Task {
    std::string name;
    RtTask* task;
    std::uint32_t every;
    std::uint32_t offset;
    Histogram exec;
    std::atomic<std::uint64_t> runs{0};
  };

  void cycle_once() noexcept;
  void thread_main();

  const std::int64_t period_ns_;
  Clock& clock_;
  std::vector<std::unique_ptr<Task>> tasks_;
  std::function<void()> on_start_, on_stop_;

  // Owned by whichever thread runs cycles.
  bool anchored_ = false;
  std::int64_t next_ = 0;
  std::int64_t prev_start_ = 0;
  std::uint64_t cycle_ = 0;

  std::atomic<std::uint64_t> cycles_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> missed_{0};
  std::atomic<bool> stop_{false};
  Histogram wake_, exec_, period_seen_;
  std::binary_semaphore go_{0};
  std::thread thread_;
};

}  // namespace handeye
