// Vision in the daemon: the eye sees through the simulated robot's camera on
// its own thread, percepts reach a reader without locks, and a hardware
// recovery (which replaces the camera) brings the eye back.
#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <thread>

#include "daemon.hpp"
#include "support/test_paths.hpp"

namespace handeye {
namespace {

std::string config_text(const std::string& hardware, const std::string& eye_extra = "") {
  return "daemon:\n  plugin_path: [" + test::plugin_dir() +
         "]\n  stats_period_s: 0\n"
         "executive:\n  period_s: 0.001\ncomponents:\n" +
         hardware + "  - name: eye\n    plugin: eye\n    kind: vision\n" + eye_extra;
}

std::string sim() {
  return "  - name: robot\n    plugin: sim\n    kind: hardware\n    params:\n      world: " +
         test::source_dir() + "/etc/worlds/default.yaml\n      ball_in_gripper: false\n";
}

bool wait_for(Daemon& d, const std::function<bool()>& pred,
              std::chrono::seconds timeout = std::chrono::seconds(10)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    d.poll();
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

TEST(DaemonVision, PerceptsOfTheSimulatedCameraReachAReader) {
  auto cfg = parse_config(config_text(sim()), "test.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  ASSERT_TRUE(d.start().ok());
  ASSERT_NE(d.vision("eye"), nullptr);
  PerceptSet seen;
  ASSERT_TRUE(
      wait_for(d, [&] { return d.vision("eye")->percepts().try_read(seen) && seen.count > 0; }));
  // The target ball of the default world, orange: one red percept.
  EXPECT_EQ(seen.items[0].colour, 0);
  EXPECT_GT(seen.items[0].area_px, 20);
  const std::uint64_t first = seen.sequence;
  PerceptSet later;
  ASSERT_TRUE(wait_for(d, [&] {
    return d.vision("eye")->percepts().try_read(later) && later.sequence > first;
  })) << "frames keep coming";
  const std::uint64_t before = d.vision("eye")->frames();
  // Recovering the hardware replaces its camera; the eye stops first and
  // sees again after.
  ASSERT_TRUE(d.reload("robot").ok());
  ASSERT_NE(d.vision("eye"), nullptr);
  ASSERT_TRUE(wait_for(d, [&] { return d.vision("eye")->frames() > 3; }));
  EXPECT_GT(before, 0u);
  d.stop();
  EXPECT_EQ(d.vision("eye"), nullptr);
}

TEST(DaemonVision, AnEyeWithoutACameraIsRefusedByName) {
  const std::string mock =
      "  - name: arm\n    plugin: mock_hardware\n    kind: hardware\n    params: {joints: [J1], "
      "min_position: [-1], "
      "max_position: [1], max_velocity: [1]}\n";
  auto cfg = parse_config(config_text(mock), "test.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  const Result r = d.start();
  EXPECT_FALSE(r.ok());
  d.stop();
  auto bad = parse_config(config_text(sim(), "    params: {colours: [purple]}\n"), "test.yaml");
  ASSERT_TRUE(bad.ok());
  Daemon d2(bad.value(), bad.value().plugin_path);
  EXPECT_FALSE(d2.start().ok());
  d2.stop();
}

}  // namespace
}  // namespace handeye
