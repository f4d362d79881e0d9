#include "trainer.hpp"

#include <time.h>

#include <span>

namespace handeye {

Trainer::Trainer(Learner& learner, TrainerOptions options) : learner_(learner), options_(options) {
  const MapShape shape = learner_.shape();
  n_in_ = shape.n_in();
  n_out_ = shape.n_out();
}

Trainer::~Trainer() {
  stop();
}

void Trainer::start() {
  if (running_.exchange(true)) return;
  publish();
  thread_ = std::thread([this] { run(); });
}

void Trainer::stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

bool Trainer::submit(const double* x, const double* y) noexcept {
  Sample s;
  for (int i = 0; i < n_in_ && i < kMaxLearnerDims; ++i) s.x[static_cast<std::size_t>(i)] = x[i];
  for (int i = 0; i < n_out_ && i < kMaxLearnerDims; ++i) s.y[static_cast<std::size_t>(i)] = y[i];
  if (!queue_.try_push(s)) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return false;
  }
  submitted_.fetch_add(1, std::memory_order_relaxed);
  return true;
}

std::shared_ptr<const LearnedMap> Trainer::latest() const {
  const std::lock_guard<std::mutex> lock(latest_mutex_);
  return latest_;
}

TrainerCounters Trainer::counters() const noexcept {
  return {submitted_.load(std::memory_order_relaxed), dropped_.load(std::memory_order_relaxed),
          updated_.load(std::memory_order_relaxed), rejected_.load(std::memory_order_relaxed),
          published_.load(std::memory_order_relaxed)};
}

void Trainer::publish() {
  std::shared_ptr<const LearnedMap> map = learner_.snapshot();
  if (!map) return;
  {
    const std::lock_guard<std::mutex> lock(latest_mutex_);
    latest_ = map;
  }
  // A reader that is behind gets this one at a later collect().
  (void)channel_.publish(std::move(map));
  published_.fetch_add(1, std::memory_order_relaxed);
}

void Trainer::run() {
  Sample s;
  std::uint32_t since_publish = 0;
  const auto nx = static_cast<std::size_t>(n_in_);
  const auto ny = static_cast<std::size_t>(n_out_);
  auto drain = [&] {
    bool any = false;
    while (queue_.try_pop(s)) {
      any = true;
      const Result r = learner_.update(std::span<const double>(s.x.data(), nx),
                                       std::span<const double>(s.y.data(), ny));
      (r ? updated_ : rejected_).fetch_add(1, std::memory_order_relaxed);
      if (r && ++since_publish >= options_.publish_every) {
        publish();
        since_publish = 0;
      }
    }
    return any;
  };
  while (running_.load(std::memory_order_acquire)) {
    if (!drain()) {
      if (since_publish > 0) {
        publish();
        since_publish = 0;
      }
      channel_.collect();
      timespec ts{0, options_.idle_sleep_ns};
      nanosleep(&ts, nullptr);
    }
  }
  drain();
  if (since_publish > 0) publish();
}

bool Trainer::flush() {
  return channel_.collect();
}

}  // namespace handeye
