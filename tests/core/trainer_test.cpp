// Learner snapshots across threads: MapChannel (trainer -> RT reader) and the
// Trainer thread, with the real lwpr and issgpr plugins. Run under ThreadSanitizer by
// tools/test.
#include "trainer.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "config.hpp"
#include "learner_plugin.hpp"
#include "support/test_paths.hpp"

namespace handeye {
namespace {

// A map that answers its own serial number: which snapshot a reader holds.
class Numbered final : public LearnedMap {
 public:
  explicit Numbered(int n, std::atomic<int>* alive) : n_(n), alive_(alive) { alive_->fetch_add(1); }
  ~Numbered() override { alive_->fetch_sub(1); }
  const MapShape& shape() const noexcept override { return shape_; }
  bool has_jacobian() const noexcept override { return false; }
  bool predict(const double*, double* y, double*, double*) const noexcept override {
    y[0] = n_;
    return true;
  }
  LearnerStats stats() const override { return {}; }

 private:
  int n_;
  std::atomic<int>* alive_;
  MapShape shape_{{"x"}, {"n"}};
};

TEST(MapChannel, ReaderSeesSnapshotsInOrderAndNothingLeaks) {
  std::atomic<int> alive{0};
  {
    MapChannel ch;
    EXPECT_EQ(ch.acquire(), nullptr);
    constexpr int kMaps = 20000;
    std::atomic<bool> done{false};
    std::thread reader([&] {
      double last = -1, y = 0;
      std::uint64_t seen = 0;
      while (!done.load(std::memory_order_acquire) || last < kMaps - 1) {
        if (const LearnedMap* m = ch.acquire()) {
          m->predict(nullptr, &y, nullptr, nullptr);
          EXPECT_GE(y, last) << "a reader never goes back to an older snapshot";
          if (y > last) ++seen;
          last = y;
        }
      }
      EXPECT_GT(seen, 0u);
    });
    for (int i = 0; i < kMaps; ++i) {
      (void)ch.publish(std::make_shared<Numbered>(i, &alive));
    }
    // The last one is kept until the reader has room for it.
    while (!ch.collect()) std::this_thread::yield();
    done.store(true, std::memory_order_release);
    reader.join();
    EXPECT_LE(alive.load(), 9) << "snapshots are freed as the reader gives them back";
  }
  EXPECT_EQ(alive.load(), 0) << "the channel frees every snapshot it holds";
}

LoadedLearner learner(const std::string& name, int n_in, int n_out) {
  const std::vector<std::string> settings =
      name == "lwpr" ? std::vector<std::string>{"init_D=25", "init_alpha=100", "w_gen=0.2"}
                     : std::vector<std::string>{"features=100", "lengthscales=0.5", "noise=0.05"};
  auto params = load_params("", settings, "params");
  EXPECT_TRUE(params.ok());
  auto l = open_learner(name, {test::plugin_dir()}, std::move(params.value()));
  EXPECT_TRUE(l.ok()) << (l.ok() ? "" : l.error());
  MapShape shape;
  for (int i = 0; i < n_in; ++i)
    shape.inputs.push_back(std::string(1, 'x').append(std::to_string(i)));
  for (int i = 0; i < n_out; ++i)
    shape.outputs.push_back(std::string(1, 'y').append(std::to_string(i)));
  EXPECT_TRUE(l.value().learner->reset(shape, nullptr).ok());
  return l.value();
}

double target(double a, double b) {
  return std::sin(2 * a) * std::cos(b);
}

// One producer (the RT thread's role) submits samples and reads the newest
// snapshot through the channel; two other threads predict on latest() at the
// same time; the trainer thread updates in between.
void trains_off_the_rt_thread_while_others_predict(const std::string& name) {
  LoadedLearner l = learner(name, 2, 1);
  TrainerOptions o;
  o.publish_every = 50;
  o.idle_sleep_ns = 200'000;
  Trainer trainer(*l.learner, o);
  trainer.start();
  constexpr int kSamples = 6000;
  std::atomic<bool> done{false};
  std::vector<std::thread> predictors;
  std::atomic<std::uint64_t> predictions{0};
  for (int t = 0; t < 2; ++t) {
    predictors.emplace_back([&] {
      std::uint64_t last = 0;
      while (!done.load(std::memory_order_acquire)) {
        const auto map = trainer.latest();
        if (!map) continue;
        const std::uint64_t n = map->stats().samples;
        EXPECT_GE(n, last);
        last = n;
        const double x[2] = {0.3, -0.2};
        double y = 0, conf = 0, J[2] = {0, 0};
        map->predict(x, &y, &conf, J);
        EXPECT_TRUE(std::isfinite(y));
        predictions.fetch_add(1, std::memory_order_relaxed);
      }
    });
  }
  std::uint64_t rt_reads = 0, rt_last = 0;
  std::uint32_t seed = 7;
  auto uniform = [&seed] {
    seed = seed * 1664525u + 1013904223u;
    return static_cast<double>(seed >> 8) / static_cast<double>(1u << 24) * 2.0 - 1.0;
  };
  for (int k = 0; k < kSamples;) {
    const double x[2] = {uniform(), uniform()};
    const double y[1] = {target(x[0], x[1])};
    if (trainer.submit(x, y)) {
      ++k;
    } else {
      std::this_thread::yield();  // full: the trainer is behind, try again
    }
    if (const LearnedMap* m = trainer.channel().acquire()) {
      const std::uint64_t n = m->stats().samples;
      EXPECT_GE(n, rt_last);
      rt_last = n;
      ++rt_reads;
    }
  }
  trainer.stop();
  done.store(true, std::memory_order_release);
  for (auto& t : predictors) t.join();
  while (!trainer.flush()) {
    (void)trainer.channel().acquire();
  }
  const TrainerCounters c = trainer.counters();
  EXPECT_EQ(c.updated, static_cast<std::uint64_t>(kSamples));
  EXPECT_EQ(c.rejected, 0u);
  EXPECT_GT(c.published, 1u);
  EXPECT_GT(predictions.load(), 0u);
  EXPECT_GT(rt_reads, 0u);
  // The RT side ends with the final model, and it has learned the map.
  const LearnedMap* final_map = trainer.channel().acquire();
  ASSERT_NE(final_map, nullptr);
  EXPECT_EQ(final_map->stats().samples, static_cast<std::uint64_t>(kSamples));
  double se = 0;
  for (int i = 0; i < 100; ++i) {
    const double x[2] = {uniform() * 0.8, uniform() * 0.8};
    double y = 0;
    final_map->predict(x, &y, nullptr, nullptr);
    se += (y - target(x[0], x[1])) * (y - target(x[0], x[1]));
  }
  EXPECT_LT(std::sqrt(se / 100), 0.1);
  EXPECT_EQ(trainer.latest()->stats().samples, static_cast<std::uint64_t>(kSamples));
}

TEST(Trainer, TrainsLwprOffTheRtThreadWhileOthersPredict) {
  trains_off_the_rt_thread_while_others_predict("lwpr");
}

TEST(Trainer, TrainsIssgprOffTheRtThreadWhileOthersPredict) {
  trains_off_the_rt_thread_while_others_predict("issgpr");
}

TEST(Trainer, RefusedSamplesAreCountedAndChangeNothing) {
  LoadedLearner l = learner("lwpr", 2, 1);
  Trainer trainer(*l.learner);
  trainer.start();
  const double good[2] = {0.1, 0.2}, bad[2] = {NAN, 0.2}, y[1] = {1.0};
  ASSERT_TRUE(trainer.submit(good, y));
  ASSERT_TRUE(trainer.submit(bad, y));
  trainer.stop();
  EXPECT_EQ(trainer.counters().updated, 1u);
  EXPECT_EQ(trainer.counters().rejected, 1u);
  EXPECT_EQ(trainer.latest()->stats().samples, 1u);
}

TEST(Trainer, ReplayLearnsEarlierOnlineSamplesAgainAndStoresEachOnce) {
  LoadedLearner l = learner("lwpr", 2, 1);
  TrainerOptions options;
  options.replay = 3;
  options.sample_file = test::temp_dir("trainer-replay") + "/forward.samples";
  Trainer trainer(*l.learner, options);
  trainer.start();
  for (int k = 0; k < 10; ++k) {
    const double x[2] = {0.1 * k, -0.05 * k}, y[1] = {0.3 * k};
    ASSERT_TRUE(trainer.submit(x, y));
  }
  trainer.stop();
  // Each sample: its own update and 3 replayed ones; counted and stored once.
  EXPECT_EQ(trainer.counters().updated, 10u);
  EXPECT_EQ(trainer.latest()->stats().samples, 40u);
  EXPECT_EQ(trainer.stored(), 10u);
}

TEST(Trainer, OfflineOnlyStoresTheSamplesAndTrainingLearnsThem) {
  // online: false (paper A's protocol): babbling only collects; the model
  // learns nothing until an offline run.
  LoadedLearner l = learner("lwpr", 2, 1);
  TrainerOptions options;
  options.online = false;
  options.sample_file = test::temp_dir("trainer-offline") + "/forward.samples";
  Trainer trainer(*l.learner, options);
  trainer.start();
  constexpr int kSamples = 60;
  for (int k = 0; k < kSamples;) {
    const double x[2] = {std::sin(k * 0.37), std::cos(k * 0.91)};
    const double y[1] = {x[0] * x[1]};
    if (trainer.submit(x, y))
      ++k;
    else
      std::this_thread::yield();
  }
  for (int i = 0; i < 5000 && trainer.stored() < kSamples; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(trainer.stored(), static_cast<std::uint64_t>(kSamples));
  EXPECT_EQ(trainer.counters().updated, 0u);
  EXPECT_EQ(trainer.latest()->stats().samples, 0u);
  TrainingJob job;
  job.iterations = 600;
  job.test = 10;
  ASSERT_TRUE(trainer.train(job));
  std::string message;
  bool ok = false;
  for (int i = 0; i < 20000 && !trainer.training_finished(message, ok); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_TRUE(ok) << message;
  trainer.stop();
  EXPECT_EQ(trainer.latest()->stats().samples, 600u) << message;
}

// A save asked for while the network learns online (handeye save during
// babbling) is carried out by the trainer thread, between two updates: the
// file on disk is always a whole model, and nothing else touches the learner
// (ThreadSanitizer runs this).
void saves_while_learning(const std::string& name) {
  LoadedLearner l = learner(name, 2, 1);
  TrainerOptions o;
  o.idle_sleep_ns = 100'000;
  Trainer trainer(*l.learner, o);
  const std::string path = test::temp_dir("trainer-save-" + name) + "/model";
  bool saved = true;
  ASSERT_TRUE(trainer.save(path, std::chrono::seconds(5), &saved).ok());
  EXPECT_FALSE(saved) << "an empty model is not written";
  trainer.start();
  std::atomic<bool> done{false};
  std::thread producer([&] {
    std::uint32_t seed = 11;
    while (!done.load(std::memory_order_acquire)) {
      seed = seed * 1664525u + 1013904223u;
      const double x[2] = {static_cast<double>(seed >> 8) / (1u << 24) - 0.5,
                           static_cast<double>(seed & 0xffff) / 65536.0 - 0.5};
      const double y[1] = {target(x[0], x[1])};
      if (!trainer.submit(x, y)) std::this_thread::yield();
    }
  });
  while (trainer.counters().updated < 50) std::this_thread::yield();
  std::uint64_t last = 0;
  for (int i = 0; i < 30; ++i) {
    const Result r = trainer.save(path, std::chrono::seconds(10), &saved);
    ASSERT_TRUE(r.ok()) << r.message();
    EXPECT_TRUE(saved);
    LoadedLearner check = learner(name, 2, 1);
    const Result loaded = check.learner->load(path);
    ASSERT_TRUE(loaded.ok()) << loaded.message();
    const std::uint64_t n = check.learner->stats().samples;
    EXPECT_GE(n, last) << "each save is of the model as it is then";
    last = n;
  }
  done.store(true, std::memory_order_release);
  producer.join();
  trainer.stop();
  EXPECT_GT(last, 0u);
  // Stopped: the caller owns the learner and saves it itself.
  ASSERT_TRUE(trainer.save(path, std::chrono::milliseconds(1), &saved).ok());
  EXPECT_TRUE(saved);
}

TEST(Trainer, LwprSavesWhileLearningOnItsOwnThread) {
  saves_while_learning("lwpr");
}

TEST(Trainer, IssgprSavesWhileLearningOnItsOwnThread) {
  saves_while_learning("issgpr");
}

}  // namespace
}  // namespace handeye
