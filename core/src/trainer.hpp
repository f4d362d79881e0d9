// The trainer thread of one network: samples come in through a lock-free
// queue (from the RT thread or any one producer), the learner is updated off
// the RT thread, and snapshots go out to the RT thread (MapChannel) and to
// any other thread (latest()).
//
// Thread contract
// - submit(): one producer thread at a time (the RT thread); RT-safe.
// - channel().acquire(): one reader thread (the RT thread); RT-safe.
// - latest(): any thread; takes a mutex, so not from the RT thread.
// - start()/stop(), and with the thread stopped, everything else: the
//   owner's (lifecycle) thread. While the thread runs, only it touches the
//   learner.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>

#include "handeye/channel.hpp"
#include "handeye/component.hpp"
#include "handeye/learner.hpp"

namespace handeye {

/// One training sample, fixed-size so that it crosses the RT boundary
/// without allocating.
struct Sample {
  std::array<double, kMaxLearnerDims> x{};
  std::array<double, kMaxLearnerDims> y{};
};

struct TrainerOptions {
  /// Publish a snapshot after this many updates (and whenever the queue
  /// runs dry after at least one update).
  std::uint32_t publish_every = 64;
  /// How long the idle thread sleeps between looks at the queue.
  std::int64_t idle_sleep_ns = 2'000'000;
};

struct TrainerCounters {
  std::uint64_t submitted = 0;  ///< accepted by submit()
  std::uint64_t dropped = 0;    ///< refused by submit(): the queue was full
  std::uint64_t updated = 0;    ///< samples the learner took
  std::uint64_t rejected = 0;   ///< samples the learner refused (NaN, sizes)
  std::uint64_t published = 0;  ///< snapshots handed out
};

class Trainer {
 public:
  static constexpr std::size_t kQueueDepth = 1024;

  /// `learner` must have a model (reset or load) and outlive the trainer.
  explicit Trainer(Learner& learner, TrainerOptions options = {});
  ~Trainer();
  Trainer(const Trainer&) = delete;
  Trainer& operator=(const Trainer&) = delete;

  /// Starts the thread; publishes the current model first.
  void start();
  /// Trains what is queued, publishes, and joins the thread.
  void stop();

  /// Producer thread, RT-safe: queues one sample (x: the map's inputs, y: its
  /// outputs). False when the queue is full (counted as dropped).
  bool submit(const double* x, const double* y) noexcept;

  /// The RT thread's view of the newest snapshot.
  MapChannel& channel() noexcept { return channel_; }
  /// The newest snapshot, for any non-RT thread.
  std::shared_ptr<const LearnedMap> latest() const;

  TrainerCounters counters() const noexcept;
  int inputs() const noexcept { return n_in_; }
  int outputs() const noexcept { return n_out_; }

  /// With the thread stopped: hands a snapshot the reader was too far
  /// behind to take over to the channel. True when none is left waiting.
  bool flush();

 private:
  void run();
  void publish();

  Learner& learner_;
  TrainerOptions options_;
  int n_in_, n_out_;
  SpscQueue<Sample, kQueueDepth> queue_;
  MapChannel channel_;
  mutable std::mutex latest_mutex_;
  std::shared_ptr<const LearnedMap> latest_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  std::atomic<std::uint64_t> submitted_{0}, dropped_{0}, updated_{0}, rejected_{0}, published_{0};
};

}  // namespace handeye
