#include "demand.hpp"
#include "executive.hpp"

#include <cerrno>
#include <cstring>
#include <ctime>

#include "rt_setup.hpp"

namespace handeye {

std::int64_t MonotonicClock::now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

void MonotonicClock::sleep_until(std::int64_t deadline_ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(deadline_ns / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(deadline_ns % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

ScaledClock::ScaledClock(double scale)
    : scale_(scale), origin_(wall_.now_ns()), virtual_(origin_) {}

std::int64_t ScaledClock::now_ns() noexcept {
  if (scale_ == 0.0) return virtual_.load(std::memory_order_relaxed);
  const auto elapsed = static_cast<double>(wall_.now_ns() - origin_);
  return origin_ + static_cast<std::int64_t>(elapsed * scale_);
}

void ScaledClock::sleep_until(std::int64_t deadline_ns) noexcept {
  if (scale_ == 0.0) {
    if (deadline_ns > virtual_.load(std::memory_order_relaxed)) {
      virtual_.store(deadline_ns, std::memory_order_relaxed);
    }
    return;
  }
  const auto wall_deadline =
      origin_ + static_cast<std::int64_t>(static_cast<double>(deadline_ns - origin_) / scale_);
  wall_.sleep_until(wall_deadline);
}

Executive::Executive(std::int64_t period_ns, Clock& clock) : period_ns_(period_ns), clock_(clock) {}

Executive::~Executive() { stop(); }

void Executive::add_task(std::string name, RtTask& task, std::uint32_t every,
                         std::uint32_t offset) {
  HANDEYE_DEMAND(every >= 1 && offset < every, "a task runs every >= 1 cycles at an offset below that");
  HANDEYE_DEMAND(!running(), "tasks are added before the executive runs");
  auto t = std::make_unique<Task>();
  t->name = std::move(name);
  t->task = &task;
  t->every = every;
  t->offset = offset;
  tasks_.push_back(std::move(t));
}

void Executive::set_thread_hooks(std::function<void()> on_start, std::function<void()> on_stop) {
  on_start_ = std::move(on_start);
  on_stop_ = std::move(on_stop);
}

void Executive::cycle_once() noexcept {
  clock_.sleep_until(next_);
  const std::int64_t start = clock_.now_ns();
  wake_.record(start - next_);
  if (cycle_ > 0) period_seen_.record(start - prev_start_);
  prev_start_ = start;

  for (auto& tp : tasks_) {
    Task& t = *tp;
    if (cycle_ % t.every != t.offset) continue;
    const CycleContext ctx{start, period_ns_ * static_cast<std::int64_t>(t.every), cycle_};
    const std::int64_t t0 = clock_.now_ns();
    t.task->run(ctx);
    t.exec.record(clock_.now_ns() - t0);
    t.runs.store(t.runs.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }

  const std::int64_t end = clock_.now_ns();
  exec_.record(end - start);
  ++cycle_;
  cycles_.store(cycle_, std::memory_order_release);

  next_ += period_ns_;
  if (end > next_) {
    // Overrun: the next deadline has passed. Run the next cycle at once and
    // re-anchor the schedule there: no catch-up burst, no skipped cycle.
    const std::int64_t missed = (end - next_) / period_ns_ + 1;
    overruns_.fetch_add(1, std::memory_order_relaxed);
    missed_.fetch_add(static_cast<std::uint64_t>(missed), std::memory_order_relaxed);
    next_ = end;
  }
}

void Executive::run_cycles(std::uint64_t n) noexcept {
  if (!anchored_) {
    next_ = clock_.now_ns() + period_ns_;
    anchored_ = true;
  }
  for (std::uint64_t i = 0; i < n; ++i) cycle_once();
}

void Executive::thread_main() {
  go_.acquire();
  prefault_stack();
  if (on_start_) on_start_();
  next_ = clock_.now_ns() + period_ns_;
  anchored_ = true;
  while (!stop_.load(std::memory_order_relaxed)) cycle_once();
  if (on_stop_) on_stop_();
}

std::vector<std::string> Executive::start(const RtSettings& settings) {
  std::vector<std::string> warnings;
  if (thread_.joinable()) return warnings;
  stop_.store(false);
  thread_ = std::thread([this] { thread_main(); });
  // Settings are applied before the thread leaves its start gate, so its
  // first cycle already runs with them.
  apply_thread_settings(thread_.native_handle(), settings, warnings);
  set_thread_name(thread_.native_handle(), "handeye-rt");
  go_.release();
  return warnings;
}

void Executive::stop() {
  if (!thread_.joinable()) return;
  stop_.store(true);
  thread_.join();
}

}  // namespace handeye
