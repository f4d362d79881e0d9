// The trainer thread of one network: samples come in through a lock-free
// queue (from the RT thread or any one producer), the learner is updated off
// the RT thread, and snapshots go out to the RT thread (MapChannel) and to
// any other thread (latest()).
//
// Thread contract
// - submit(): one producer thread at a time (the RT thread); RT-safe.
// - channel().acquire(): one reader thread (the RT thread); RT-safe.
// - latest(): any thread; takes a mutex, so not from the RT thread.
// - save(): any one thread; while the thread runs, the save is a job on it.
// - start()/stop(), and with the thread stopped, everything else: the
//   owner's (lifecycle) thread. While the thread runs, only it touches the
//   learner.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "handeye/channel.hpp"
#include "handeye/component.hpp"
#include "handeye/learner.hpp"
#include "sample_store.hpp"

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
  /// Where submitted samples are kept (SampleStore); empty: nowhere.
  std::string sample_file;
  /// Where an offline training run writes its learning curve (CSV); empty:
  /// nowhere.
  std::string curve_file;
  /// Learn each submitted sample at once; false: only store it (and count
  /// it), for offline training to learn.
  bool online = true;
  /// Online: after each sample, this many updates on samples drawn at
  /// random from the last kReplayRing online ones (experience replay), so
  /// that a sample learned online weighs more against a model trained
  /// offline over many passes; 0: none.
  std::uint32_t replay = 0;
};

/// An offline training run (paper A IV): the stored samples, the first
/// ones for training and the last `test` for testing, presented one per
/// iteration in a shuffled order per pass, to a model started anew.
struct TrainingJob {
  std::uint64_t iterations = 44'800;  ///< updates (paper A: 44,800)
  std::uint32_t test = 0;             ///< samples held out at the end
  std::uint32_t newest = 0;           ///< train and test on the newest N samples only; 0: all
  std::uint32_t curve_every = 0;      ///< curve points every N iterations; 0: 100 points
  std::uint64_t seed = 1;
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
  static constexpr std::size_t kReplayRing = 256;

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

  /// Samples in the sample file (0 without one).
  std::uint64_t stored() const noexcept { return stored_.load(std::memory_order_relaxed); }
  /// A running mean (last ~32 samples) of the RMS over outputs of each
  /// sample's prediction error before it was learned, output units.
  double recent_error() const noexcept { return recent_error_.load(std::memory_order_relaxed); }
  /// Any thread: starts an offline run on the trainer thread. False when
  /// one is running.
  bool train(const TrainingJob& job);
  /// Any thread: ends the run going on (or waiting) after its current
  /// iteration; it finishes as failed, with the iterations done. The model
  /// is then what the run learned so far (the run started it anew). False
  /// when no run is going on.
  bool cancel_training();
  /// Progress of the current or last run in [0, 1].
  double training_progress() const noexcept {
    return training_progress_.load(std::memory_order_relaxed);
  }
  /// True once when a run has finished since the last call; `message` says
  /// what it did or why it failed, `ok` which.
  bool training_finished(std::string& message, bool& ok);
  /// What opening the sample file said (a torn tail cut off, or why it
  /// could not be opened); empty when nothing.
  std::string storage_note() const;

  /// Writes the learner's model to `path` (Learner::save: atomically) on
  /// the thread that owns the learner: as a job on the trainer thread while
  /// it runs (between two updates, also during an offline run), else on the
  /// caller's. A model that has learned nothing is not written (the file
  /// stays as it is) and `saved` says so. Waits at most `timeout` for the
  /// trainer thread; the job is then still carried out, but the caller is
  /// told it timed out.
  Result save(const std::string& path, std::chrono::milliseconds timeout, bool* saved = nullptr);
  /// The save itself, by the learner's owner: nothing when it has learned
  /// nothing (`saved` false), else Learner::save.
  static Result save_learner(const Learner& learner, const std::string& path, bool& saved);

  /// With the thread stopped: hands a snapshot the reader was too far
  /// behind to take over to the channel. True when none is left waiting.
  bool flush();

 private:
  void run();
  void publish();
  void learn(const Sample& s);
  void run_training(const TrainingJob& job);
  // Trainer thread: carries out a save job when one waits.
  void serve_save();

  Learner& learner_;
  TrainerOptions options_;
  int n_in_, n_out_;
  SpscQueue<Sample, kQueueDepth> queue_;
  std::vector<Sample> ring_;  // trainer thread: the last online samples, for replay
  std::size_t ring_next_ = 0;
  std::uint64_t replay_state_ = 0x9e3779b97f4a7c15ull;
  MapChannel channel_;
  mutable std::mutex latest_mutex_;
  std::shared_ptr<const LearnedMap> latest_;
  std::atomic<bool> running_{false};
  std::thread thread_;
  std::atomic<std::uint64_t> submitted_{0}, dropped_{0}, updated_{0}, rejected_{0}, published_{0};
  SampleStore store_;
  std::atomic<std::uint64_t> stored_{0};
  std::atomic<double> recent_error_{0};
  bool have_error_ = false;
  std::atomic<double> training_progress_{0};
  std::atomic<bool> cancel_{false};
  mutable std::mutex job_mutex_;  // the job and its outcome
  bool job_pending_ = false, job_running_ = false, job_finished_ = false, job_ok_ = false;
  TrainingJob job_;
  std::string job_message_, storage_note_;
  // The save job (save()): one at a time; the caller waits on save_done_.
  std::mutex save_call_mutex_;  // serialises callers of save()
  std::mutex save_mutex_;
  std::condition_variable save_done_;
  std::atomic<bool> save_pending_{false};
  bool thread_live_ = false;  // the trainer thread owns the learner
  std::uint64_t save_serial_ = 0, save_finished_ = 0;
  std::string save_path_;
  Result save_result_ = Result::success();
  bool save_saved_ = false;
};

}  // namespace handeye
