#include "trainer.hpp"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <span>
#include <sstream>

#include "handeye/files.hpp"

namespace handeye {

Trainer::Trainer(Learner& learner, TrainerOptions options) : learner_(learner), options_(std::move(options)) {
  const MapShape shape = learner_.shape();
  n_in_ = shape.n_in();
  n_out_ = shape.n_out();
  if (!options_.sample_file.empty()) {
    std::string note;
    if (Result r = store_.open(options_.sample_file, n_in_, n_out_, &note); !r) {
      storage_note_ = r.message() + "; samples are not stored";
    } else {
      storage_note_ = note;
      stored_.store(store_.count(), std::memory_order_relaxed);
    }
  }
}

std::string Trainer::storage_note() const {
  const std::lock_guard<std::mutex> lock(job_mutex_);
  return storage_note_;
}

bool Trainer::train(const TrainingJob& job) {
  const std::lock_guard<std::mutex> lock(job_mutex_);
  if (job_pending_ || job_running_) return false;
  job_ = job;
  job_pending_ = true;
  cancel_.store(false, std::memory_order_release);
  job_finished_ = false;
  training_progress_.store(0, std::memory_order_relaxed);
  return true;
}

bool Trainer::cancel_training() {
  const std::lock_guard<std::mutex> lock(job_mutex_);
  if (!job_pending_ && !job_running_) return false;
  if (job_pending_) {
    job_pending_ = false;
    job_finished_ = true;
    job_ok_ = false;
    job_message_ = "cancelled before it started";
    return true;
  }
  cancel_.store(true, std::memory_order_release);
  return true;
}

bool Trainer::training_finished(std::string& message, bool& ok) {
  const std::lock_guard<std::mutex> lock(job_mutex_);
  if (!job_finished_) return false;
  job_finished_ = false;
  message = job_message_;
  ok = job_ok_;
  return true;
}

Trainer::~Trainer() {
  stop();
}

void Trainer::start() {
  if (running_.exchange(true)) return;
  publish();
  {
    const std::lock_guard<std::mutex> lock(save_mutex_);
    thread_live_ = true;
  }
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

void Trainer::learn(const Sample& s) {
  const auto nx = static_cast<std::size_t>(n_in_);
  const auto ny = static_cast<std::size_t>(n_out_);
  const std::span<const double> x(s.x.data(), nx), y(s.y.data(), ny);
  bool finite = true;
  for (double v : x) finite = finite && std::isfinite(v);
  for (double v : y) finite = finite && std::isfinite(v);
  if (!finite) {
    rejected_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  // The error before learning it (with the newest snapshot).
  std::shared_ptr<const LearnedMap> map;
  {
    const std::lock_guard<std::mutex> lock(latest_mutex_);
    map = latest_;
  }
  if (map && map->inputs() == n_in_ && map->outputs() == n_out_) {
    std::array<double, kMaxLearnerDims> pred{};
    (void)map->predict(s.x.data(), pred.data(), nullptr, nullptr);
    double sq = 0;
    for (std::size_t i = 0; i < ny; ++i) sq += (pred[i] - s.y[i]) * (pred[i] - s.y[i]);
    const double rms = std::sqrt(sq / static_cast<double>(ny));
    const double old = recent_error_.load(std::memory_order_relaxed);
    recent_error_.store(have_error_ ? old + (rms - old) / 32.0 : rms, std::memory_order_relaxed);
    have_error_ = true;
  }
  if (store_.is_open()) {
    if (Result r = store_.append(x, y); r) stored_.store(store_.count(), std::memory_order_relaxed);
  }
  if (!options_.online) return;
  const Result r = learner_.update(x, y);
  (r ? updated_ : rejected_).fetch_add(1, std::memory_order_relaxed);
  if (options_.replay == 0 || !r) return;
  if (ring_.size() < kReplayRing) {
    ring_.push_back(s);
  } else {
    ring_[ring_next_] = s;
    ring_next_ = (ring_next_ + 1) % kReplayRing;
  }
  for (std::uint32_t k = 0; k < options_.replay; ++k) {
    // xorshift64*: the draws do not depend on a standard library's engine.
    replay_state_ ^= replay_state_ >> 12;
    replay_state_ ^= replay_state_ << 25;
    replay_state_ ^= replay_state_ >> 27;
    const Sample& p = ring_[static_cast<std::size_t>((replay_state_ * 0x2545F4914F6CDD1Dull) >> 33) % ring_.size()];
    (void)learner_.update(std::span<const double>(p.x.data(), nx), std::span<const double>(p.y.data(), ny));
  }
}

void Trainer::run() {
  Sample s;
  std::uint32_t since_publish = 0;
  auto drain = [&] {
    bool any = false;
    while (queue_.try_pop(s)) {
      any = true;
      learn(s);
      serve_save();
      if (++since_publish >= options_.publish_every) {
        publish();
        since_publish = 0;
      }
    }
    return any;
  };
  while (running_.load(std::memory_order_acquire)) {
    bool start_job = false;
    TrainingJob job;
    {
      const std::lock_guard<std::mutex> lock(job_mutex_);
      if (job_pending_) {
        job_pending_ = false;
        job_running_ = true;
        start_job = true;
        job = job_;
      }
    }
    if (start_job) {
      drain();  // what came before the run is stored first
      (void)store_.sync();
      run_training(job);
      since_publish = 0;
      continue;
    }
    serve_save();
    if (!drain()) {
      if (since_publish > 0) {
        publish();
        since_publish = 0;
      }
      (void)store_.sync();
      channel_.collect();
      timespec ts{0, options_.idle_sleep_ns};
      nanosleep(&ts, nullptr);
    }
  }
  drain();
  (void)store_.sync();
  if (since_publish > 0) publish();
  serve_save();
  {
    // From here on the learner is its owner's again; a caller still waiting
    // carries out its save itself.
    const std::lock_guard<std::mutex> lock(save_mutex_);
    thread_live_ = false;
  }
  save_done_.notify_all();
}

void Trainer::run_training(const TrainingJob& job) {
  auto finish = [&](bool ok, const std::string& message) {
    const std::lock_guard<std::mutex> lock(job_mutex_);
    job_running_ = false;
    job_finished_ = true;
    job_ok_ = ok;
    job_message_ = message;
  };
  if (!store_.is_open()) {
    finish(false, "no sample file" + (storage_note_.empty() ? "" : ": " + storage_note_));
    return;
  }
  auto rows = SampleStore::read_all(store_.path(), n_in_, n_out_);
  if (!rows) {
    finish(false, rows.error());
    return;
  }
  std::vector<std::vector<double>>& stored = rows.value();
  if (job.newest > 0 && stored.size() > job.newest)
    stored.erase(stored.begin(), stored.end() - job.newest);
  const std::vector<std::vector<double>>& all = stored;
  if (all.size() < static_cast<std::size_t>(job.test) + 2) {
    finish(false, std::to_string(all.size()) + " samples stored: too few to train on with " +
                      std::to_string(job.test) + " held out for testing");
    return;
  }
  const std::size_t n_train = all.size() - job.test;
  const auto nx = static_cast<std::size_t>(n_in_), ny = static_cast<std::size_t>(n_out_);
  DataRange range;
  range.in_min.assign(nx, 1e300);
  range.in_max.assign(nx, -1e300);
  range.out_min.assign(ny, 1e300);
  range.out_max.assign(ny, -1e300);
  for (std::size_t i = 0; i < n_train; ++i) {
    for (std::size_t k = 0; k < nx; ++k) {
      range.in_min[k] = std::min(range.in_min[k], all[i][k]);
      range.in_max[k] = std::max(range.in_max[k], all[i][k]);
    }
    for (std::size_t k = 0; k < ny; ++k) {
      range.out_min[k] = std::min(range.out_min[k], all[i][nx + k]);
      range.out_max[k] = std::max(range.out_max[k], all[i][nx + k]);
    }
  }
  const MapShape shape = learner_.shape();
  if (Result r = learner_.reset(shape, &range); !r) {
    finish(false, "reset: " + r.message());
    return;
  }
  // The test set, and each output's range over it (the error's scale).
  const std::size_t t0 = job.test > 0 ? n_train : 0, t1 = all.size();
  std::vector<double> scale(ny, 0.0);
  for (std::size_t k = 0; k < ny; ++k) {
    double lo = 1e300, hi = -1e300;
    for (std::size_t i = t0; i < t1; ++i) {
      lo = std::min(lo, all[i][nx + k]);
      hi = std::max(hi, all[i][nx + k]);
    }
    scale[k] = hi > lo ? hi - lo : 1.0;
  }
  std::ostringstream curve;
  curve << "iteration";
  for (std::size_t k = 0; k < ny; ++k) curve << ",rf_" << k;
  for (std::size_t k = 0; k < ny; ++k) curve << ",error_" << k;
  curve << ",error_mean,fraction_below_0_05\n";
  std::vector<double> sample_error(t1 - t0);
  auto evaluate = [&](std::uint64_t it) {
    const std::shared_ptr<const LearnedMap> map = learner_.snapshot();
    std::vector<double> err(ny, 0.0);
    std::array<double, kMaxLearnerDims> pred{};
    std::size_t below = 0;
    for (std::size_t i = t0; i < t1; ++i) {
      (void)map->predict(all[i].data(), pred.data(), nullptr, nullptr);
      double e_sample = 0;
      for (std::size_t k = 0; k < ny; ++k) {
        const double e = std::min(1.0, std::abs(pred[k] - all[i][nx + k]) / scale[k]);
        err[k] += e;
        e_sample += e;
      }
      e_sample /= static_cast<double>(ny);
      sample_error[i - t0] = e_sample;
      if (e_sample < 0.05) ++below;
    }
    const LearnerStats st = map->stats();
    curve << it;
    for (std::size_t k = 0; k < ny; ++k)
      curve << "," << (k < st.local_models.size() ? st.local_models[k] : 0);
    double mean = 0;
    for (std::size_t k = 0; k < ny; ++k) {
      err[k] /= static_cast<double>(t1 - t0);
      mean += err[k];
      curve << "," << err[k];
    }
    curve << "," << mean / static_cast<double>(ny) << ","
          << static_cast<double>(below) / static_cast<double>(t1 - t0) << "\n";
  };
  std::mt19937_64 rng(job.seed);
  std::vector<std::size_t> order(n_train);
  std::iota(order.begin(), order.end(), std::size_t{0});
  const std::uint64_t every =
      job.curve_every > 0 ? job.curve_every : std::max<std::uint64_t>(1, job.iterations / 100);
  evaluate(0);
  for (std::uint64_t it = 0; it < job.iterations; ++it) {
    if (!running_.load(std::memory_order_acquire)) {
      finish(false, "stopped after " + std::to_string(it) + " iterations");
      publish();
      return;
    }
    if (cancel_.load(std::memory_order_acquire)) {
      publish();
      finish(false, "cancelled after " + std::to_string(it) + " of " +
                        std::to_string(job.iterations) +
                        " iterations; the model is what the run learned until then");
      return;
    }
    serve_save();
    const std::size_t pos = it % n_train;
    if (pos == 0) std::shuffle(order.begin(), order.end(), rng);
    const std::vector<double>& row = all[order[pos]];
    const Result r = learner_.update(std::span<const double>(row.data(), nx),
                                     std::span<const double>(row.data() + nx, ny));
    (r ? updated_ : rejected_).fetch_add(1, std::memory_order_relaxed);
    const std::uint64_t done = it + 1;
    if ((done <= 1000 && done % 10 == 0) || done % every == 0 || done == job.iterations) evaluate(done);
    if (done % 1000 == 0) {
      publish();
      channel_.collect();
      training_progress_.store(static_cast<double>(done) / static_cast<double>(job.iterations),
                               std::memory_order_relaxed);
    }
  }
  publish();
  training_progress_.store(1.0, std::memory_order_relaxed);
  std::string note;
  if (!options_.curve_file.empty()) {
    std::ostringstream test;
    test << "sample,error\n";
    for (std::size_t i = 0; i < sample_error.size(); ++i) test << i << "," << sample_error[i] << "\n";
    Result r = write_file_atomically(options_.curve_file, curve.str());
    if (r) r = write_file_atomically(options_.curve_file + ".test.csv", test.str());
    note = r ? "; curve in " + options_.curve_file : "; curve not written: " + r.message();
  }
  std::size_t below = 0;
  for (double e : sample_error) below += e < 0.05 ? 1 : 0;
  const LearnerStats st = learner_.stats();
  std::ostringstream msg;
  msg << job.iterations << " iterations on " << n_train << " samples, " << (t1 - t0)
      << (job.test > 0 ? " test" : " training") << " samples: "
      << 100.0 * static_cast<double>(below) / static_cast<double>(t1 - t0)
      << "% below 0.05, local models";
  for (std::size_t m : st.local_models) msg << " " << m;
  finish(true, msg.str() + note);
}

Result Trainer::save_learner(const Learner& learner, const std::string& path, bool& saved) {
  saved = false;
  if (learner.stats().samples == 0) return Result::success();  // nothing learned: keep the file
  if (Result r = learner.save(path); !r) return r;
  saved = true;
  return Result::success();
}

Result Trainer::save(const std::string& path, std::chrono::milliseconds timeout, bool* saved) {
  const std::lock_guard<std::mutex> call(save_call_mutex_);
  bool done_saved = false;
  std::unique_lock<std::mutex> lock(save_mutex_);
  if (save_pending_.load(std::memory_order_acquire)) {
    if (thread_live_) {
      return Result::failure("a save that timed out earlier is still waiting for the trainer");
    }
    save_pending_.store(false, std::memory_order_release);  // its thread is gone
  }
  if (thread_live_) {
    const std::uint64_t serial = ++save_serial_;
    save_path_ = path;
    save_pending_.store(true, std::memory_order_release);
    (void)save_done_.wait_for(lock, timeout,
                              [&] { return save_finished_ >= serial || !thread_live_; });
    if (save_finished_ >= serial) {
      if (saved != nullptr) *saved = save_saved_;
      return save_result_;
    }
    if (thread_live_) {
      return Result::failure("the trainer did not take the save within " +
                             std::to_string(timeout.count()) + " ms");
    }
    // The thread ended before it took the job: the learner is the caller's.
    save_pending_.store(false, std::memory_order_release);
  }
  // No trainer thread: the caller owns the learner (the contract above).
  // The lock stays held, so that start() cannot begin a thread meanwhile.
  Result r = save_learner(learner_, path, done_saved);
  if (saved != nullptr) *saved = done_saved;
  return r;
}

void Trainer::serve_save() {
  if (!save_pending_.load(std::memory_order_acquire)) return;
  std::string path;
  {
    const std::lock_guard<std::mutex> lock(save_mutex_);
    path = save_path_;
  }
  bool saved = false;
  Result r = save_learner(learner_, path, saved);
  {
    const std::lock_guard<std::mutex> lock(save_mutex_);
    save_result_ = std::move(r);
    save_saved_ = saved;
    save_finished_ = save_serial_;
    save_pending_.store(false, std::memory_order_release);
  }
  save_done_.notify_all();
}

bool Trainer::flush() {
  return channel_.collect();
}

}  // namespace handeye
