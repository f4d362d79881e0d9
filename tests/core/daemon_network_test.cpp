// Networks in the daemon: a learner component learns the network its entry
// names, swapped by configuration; its model persists in state_dir across
// restarts, and a model file that cannot be used is reported and left alone.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "daemon.hpp"
#include "support/test_paths.hpp"

namespace handeye {
namespace {

namespace fs = std::filesystem;

const char* const kArm = R"(
  - name: arm
    plugin: mock_hardware
    kind: hardware
    params:
      joints: [J1]
      min_position: [-1]
      max_position: [1]
      max_velocity: [1]
)";

std::string learner(const std::string& plugin, const std::string& params,
                    const std::string& model = "") {
  return "\n  - name: forward\n    plugin: " + plugin +
         "\n    kind: learner\n    inputs: [x, y]\n    outputs: [j1]\n" +
         (model.empty() ? "" : "    model: " + model + "\n") + "    params: " + params + "\n";
}

const char* const kLwpr = "{init_D: 25, init_alpha: 100, w_gen: 0.2}";
const char* const kGp = "{features: 100, lengthscales: 0.5, noise: 0.05}";

class DaemonNetwork : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("handeye-network-" + std::to_string(::getpid()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  Expected<DaemonConfig> parse(const std::string& components) {
    return parse_config(
        "daemon:\n  plugin_path: [" + test::plugin_dir() + "]\n  state_dir: " + dir_.string() +
            "\n  stats_period_s: 0\nexecutive:\n  period_s: 0.001\ncomponents:" + kArm + components,
        "test.yaml");
  }

  // Starts the daemon, trains `samples` of y = sin(x) cos(y) through the
  // network's trainer, and stops (which saves the model).
  std::uint64_t train(const std::string& components, int samples) {
    auto cfg = parse(components);
    EXPECT_TRUE(cfg.ok()) << (cfg.ok() ? "" : cfg.error());
    Daemon d(cfg.value(), cfg.value().plugin_path);
    EXPECT_TRUE(d.start().ok());
    Trainer* t = d.trainer("forward");
    EXPECT_NE(t, nullptr);
    if (t == nullptr) return 0;
    for (int k = 0; k < samples;) {
      const double x[2] = {std::sin(k * 0.37), std::cos(k * 0.91)};
      const double y[1] = {std::sin(x[0]) * std::cos(x[1])};
      if (t->submit(x, y))
        ++k;
      else
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    d.stop();
    EXPECT_EQ(d.trainer("forward"), nullptr);
    return samples;
  }

  std::string bytes(const fs::path& p) {
    std::ifstream in(p, std::ios::binary);
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
  }

  fs::path dir_;
};

TEST_F(DaemonNetwork, ModelPersistsAcrossRestarts) {
  train(learner("lwpr", kLwpr), 500);
  const fs::path model = dir_ / "forward.model";
  ASSERT_TRUE(fs::exists(model));
  // The second run starts from the saved model and adds to it.
  train(learner("lwpr", kLwpr), 200);
  auto cfg = parse(learner("lwpr", kLwpr));
  ASSERT_TRUE(cfg.ok());
  Daemon d(cfg.value(), cfg.value().plugin_path);
  ASSERT_TRUE(d.start().ok());
  const auto map = d.trainer("forward")->latest();
  ASSERT_NE(map, nullptr);
  EXPECT_EQ(map->stats().samples, 700u);
  EXPECT_EQ(map->shape().inputs, (std::vector<std::string>{"x", "y"}));
  d.stop();
}

TEST_F(DaemonNetwork, AnOfflineNetworkStoresItsSamplesWithoutLearningThem) {
  const std::string offline = learner("lwpr", kLwpr) + "    online: false\n";
  train(offline, 300);
  auto cfg = parse(offline);
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  ASSERT_TRUE(d.start().ok());
  EXPECT_EQ(d.trainer("forward")->stored(), 300u);
  EXPECT_EQ(d.trainer("forward")->latest()->stats().samples, 0u);
  d.stop();
}

TEST_F(DaemonNetwork, LearnersSwapByConfiguration) {
  train(learner("lwpr", kLwpr), 300);
  // Another learner for the same network, with its own model file.
  train(learner("issgpr", kGp, "forward_gp.model"), 300);
  EXPECT_TRUE(fs::exists(dir_ / "forward.model"));
  EXPECT_TRUE(fs::exists(dir_ / "forward_gp.model"));
  auto cfg = parse(learner("issgpr", kGp, "forward_gp.model"));
  ASSERT_TRUE(cfg.ok());
  Daemon d(cfg.value(), cfg.value().plugin_path);
  ASSERT_TRUE(d.start().ok());
  const auto map = d.trainer("forward")->latest();
  ASSERT_NE(map, nullptr);
  EXPECT_EQ(map->stats().samples, 300u);
  EXPECT_EQ(map->stats().local_models, (std::vector<std::size_t>{101}));
  const double x[2] = {0.3, 0.4};
  double y = 0;
  map->predict(x, &y, nullptr, nullptr);
  EXPECT_NEAR(y, std::sin(0.3) * std::cos(0.4), 0.05);
  d.stop();
}

TEST_F(DaemonNetwork, AnUnusableModelFileIsReportedAndLeftAlone) {
  // Another learner's file, then a corrupted one: each time the daemon
  // starts with an empty model, keeps running, and does not write over it.
  train(learner("issgpr", kGp), 100);
  const fs::path model = dir_ / "forward.model";
  for (int round = 0; round < 2; ++round) {
    if (round == 1) {
      std::string b = bytes(model);
      b[b.size() / 2] = static_cast<char>(b[b.size() / 2] ^ 1);
      std::ofstream(model, std::ios::binary | std::ios::trunc) << b;
    }
    const std::string before = bytes(model);
    auto cfg = parse(learner("lwpr", kLwpr));
    ASSERT_TRUE(cfg.ok());
    Daemon d(cfg.value(), cfg.value().plugin_path);
    ASSERT_TRUE(d.start().ok());
    Trainer* t = d.trainer("forward");
    ASSERT_NE(t, nullptr);
    EXPECT_EQ(t->latest()->stats().samples, 0u);
    const double x[2] = {0.1, 0.2}, y[1] = {0.3};
    EXPECT_TRUE(t->submit(x, y));
    EXPECT_FALSE(d.save_model("forward").ok());
    d.stop();
    EXPECT_EQ(bytes(model), before) << "round " << round;
  }
}

TEST_F(DaemonNetwork, AModelOfAnotherShapeIsRefusedSayingBothShapes) {
  train(learner("lwpr", kLwpr), 100);  // [x, y] -> [j1]
  const fs::path model = dir_ / "forward.model";
  const std::string before = bytes(model);
  // The same network, now configured with a third input.
  auto cfg = parse("\n  - name: forward\n    plugin: lwpr\n    kind: learner\n"
                   "    inputs: [x, y, z]\n    outputs: [j1]\n    params: " +
                   std::string(kLwpr) + "\n");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  ASSERT_TRUE(d.start().ok());
  EXPECT_EQ(d.trainer("forward")->latest()->stats().samples, 0u) << "it starts empty";
  const Result r = d.load_model("forward", "forward.model");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find(model.string() + ": the model's inputs and outputs, [x, y] -> [j1], "
                             "are not the network's, [x, y, z] -> [j1]"),
            std::string::npos)
      << r.message();
  EXPECT_FALSE(d.save_model("forward").ok()) << "the file it could not load is not written over";
  d.stop();
  EXPECT_EQ(bytes(model), before);
}

TEST_F(DaemonNetwork, NetworkEntriesAreValidatedByName) {
  auto c = parse("\n  - name: forward\n    plugin: lwpr\n    kind: learner\n    outputs: [j1]\n");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("components.forward.inputs: a learner needs its network's inputs"),
            std::string::npos)
      << c.error();
  c = parse("\n  - name: hold\n    plugin: hold\n    kind: behaviour\n    inputs: [x]\n");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("components.hold.inputs: only learners have inputs"), std::string::npos)
      << c.error();
  c = parse("\n  - name: hold\n    plugin: hold\n    kind: behaviour\n    online: false\n");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("components.hold.online: only learners have online"), std::string::npos)
      << c.error();
  c = parse(learner("lwpr", kLwpr) + "    online: sometimes\n");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("components.forward.online"), std::string::npos) << c.error();
  c = parse(learner("lwpr", kLwpr) + "    replay: 5000\n");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("components.forward.replay"), std::string::npos) << c.error();
  c = parse("\n  - name: hold\n    plugin: hold\n    kind: behaviour\n    replay: 3\n");
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.error().find("components.hold.replay: only learners have replay"), std::string::npos)
      << c.error();
  c = parse(learner("lwpr", kLwpr) + "    replay: 20\n");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c.value().components.back().replay, 20u);
  c = parse(learner("lwpr", kLwpr, "../escape.model"));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(
      c.error().find("components.forward.model: '../escape.model' is not a file name in state_dir"),
      std::string::npos)
      << c.error();
  // Parameters that do not fit the network fail the learner by name.
  auto cfg = parse(learner("lwpr", "{init_D: [1, 2, 3]}"));
  ASSERT_TRUE(cfg.ok());
  Daemon d(cfg.value(), cfg.value().plugin_path);
  const Result r = d.start();
  ASSERT_FALSE(r.ok());
  d.stop();
}

}  // namespace
}  // namespace handeye
