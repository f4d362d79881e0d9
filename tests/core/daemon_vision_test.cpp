// Vision in the daemon: the eye sees through the simulated robot's camera on
// its own thread, percepts reach a reader without locks, and a hardware
// recovery (which replaces the camera) brings the eye back. A stereo camera
// of its own beside the head's driver (uvc_stereo replaying the sim's view)
// sees what the sim's camera sees, placed by the head's readings.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "calibration.hpp"
#include "daemon.hpp"
#include "renderer.hpp"
#include "sim_robot.hpp"
#include "support/test_paths.hpp"
#include "world.hpp"

namespace handeye {
namespace {

std::string daemon_text(const std::string& components) {
  return "daemon:\n  plugin_path: [" + test::plugin_dir() +
         "]\n  stats_period_s: 0\n"
         "executive:\n  period_s: 0.001\ncomponents:\n" + components;
}

std::string config_text(const std::string& hardware, const std::string& eye_extra = "") {
  return daemon_text(hardware + "  - name: eye\n    plugin: eye\n    kind: vision\n" + eye_extra);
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

// The sim's first frame (arm and head at their initial pose), written as an
// image sequence in `dir` with a calibration of the sim's ideal pair: the
// config of a uvc_stereo component `eyes` that replays it beside the sim,
// which drives the head.
std::string uvc_replay(const std::string& dir, bool loop) {
  const std::string world_file = test::source_dir() + "/etc/worlds/default.yaml";
  sim::SimConfig c = sim::default_config();
  c.stereo.left_in_head.translation[1] = 0.5 * c.stereo.baseline;  // as the plugin places it
  sim::World w;
  std::string error;
  EXPECT_TRUE(sim::load_world(world_file, w, error)) << error;
  sim::Renderer renderer(c.stereo, c.arm, w, c.render);
  StereoFrame f;
  renderer.allocate(f);
  sim::SceneState s;
  for (int j = 0; j < 3; ++j) s.arm[j] = c.calibration[j].to_rad(c.initial_pw[j]);
  s.pan = s.measured_pan = c.calibration[sim::kPan].to_rad(c.initial_pw[sim::kPan]);
  s.tilt = s.measured_tilt = c.calibration[sim::kTilt].to_rad(c.initial_pw[sim::kTilt]);
  s.ball_in_gripper = false;
  renderer.render(s, f);
  const CameraIntrinsics& k = c.stereo.intrinsics;
  cv::imwrite(dir + "/left_0000.png", cv::Mat(k.height, k.width, CV_8UC3, f.left.data.data()));
  cv::imwrite(dir + "/right_0000.png", cv::Mat(k.height, k.width, CV_8UC3, f.right.data.data()));
  camera::StereoCalibration cal;
  cal.image_size = cv::Size(k.width, k.height);
  cal.left_k = (cv::Mat_<double>(3, 3) << k.fx, 0, k.cx - 0.5, 0, k.fy, k.cy - 0.5, 0, 0, 1);  // pixel centres
  cal.right_k = cal.left_k.clone();
  cal.left_d = cv::Mat::zeros(1, 5, CV_64F);
  cal.right_d = cal.left_d.clone();
  cal.rotation = cv::Mat::eye(3, 3, CV_64F);
  cal.translation = (cv::Mat_<double>(3, 1) << -c.stereo.baseline, 0, 0);
  EXPECT_TRUE(camera::write_calibration(dir + "/stereo.yaml", cal).ok());
  const auto& base = c.stereo.head_base_in_root.translation;
  const auto& left = c.stereo.left_in_head.translation;
  auto num = [](double v) { return std::to_string(v); };
  return "  - name: eyes\n    plugin: uvc_stereo\n    kind: hardware\n    params:\n"
         "      left: " + dir + "/left_%04d.png\n      right: " + dir + "/right_%04d.png\n"
         "      width: " + std::to_string(k.width) + "\n      height: " + std::to_string(k.height) + "\n"
         "      fps: 20\n      stall_s: 0.5\n      loop: " + (loop ? "true" : "false") +
         "\n      calibration: " + dir + "/stereo.yaml\n"
         "      head_base_in_root: {xyz: [" + num(base[0]) + ", " + num(base[1]) + ", " + num(base[2]) + "], rpy: [0, 0, 0]}\n"
         "      left_in_head: {xyz: [" + num(left[0]) + ", " + num(left[1]) + ", " + num(left[2]) + "], "
         "rpy: [-1.5707963267948966, 0, -1.5707963267948966]}\n";
}

TEST(DaemonVision, AStereoCameraBesideTheHeadsDriverSeesWhatTheSimsCameraSees) {
  const std::string dir = test::temp_dir("uvc_beside_sim");
  const std::string uvc = uvc_replay(dir, true);
  // Exact encoders: the head reads what the replayed image was drawn at.
  const std::string text = daemon_text(sim() + "      encoder_noise_units: 0\n" + uvc +
                           "  - name: eye\n    plugin: eye\n    kind: vision\n    depends_on: [robot]\n"
                           "  - name: eye_uvc\n    plugin: eye\n    kind: vision\n    depends_on: [eyes]\n");
  auto cfg = parse_config(text, "test.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  const Result started = d.start();
  ASSERT_TRUE(started.ok()) << started.message();
  PerceptSet sim_seen, uvc_seen;
  // (Two eyes on 1024 x 768 frames: slow under ThreadSanitizer beside other suites.)
  ASSERT_TRUE(wait_for(
      d,
      [&] {
        return (sim_seen.count > 0 || d.vision("eye")->percepts().try_read(sim_seen)) &&
               d.vision("eye_uvc")->percepts().try_read(uvc_seen) && uvc_seen.count > 0;
      },
      std::chrono::seconds(60)));
  // The head's readings at the frame's time, from the sim's encoders.
  EXPECT_NEAR(uvc_seen.head_pan, sim_seen.head_pan, 1e-9);
  EXPECT_NEAR(uvc_seen.head_tilt, sim_seen.head_tilt, 1e-9);
  ASSERT_EQ(uvc_seen.count, sim_seen.count);
  const Percept& a = sim_seen.items[0];
  const Percept& b = uvc_seen.items[0];
  EXPECT_EQ(b.colour, a.colour);
  // (The sim's eye also has the sim's per-pixel 3-D image, and places a
  // ball by the sphere it fits there; the replay has no 3-D image.)
  EXPECT_NEAR(b.u, a.u, 2.0) << "px";
  EXPECT_NEAR(b.v, a.v, 2.0) << "px";
  EXPECT_EQ(b.area, a.area);
  EXPECT_EQ(b.cell, a.cell);
  EXPECT_NEAR(b.saccade_pan, a.saccade_pan, 0.01);
  EXPECT_NEAR(b.saccade_tilt, a.saccade_tilt, 0.01);
  // Only frames captured before the RT thread's first cycle had no head
  // reading to be placed by.
  EXPECT_LE(d.vision("eye_uvc")->unplaced(), 3u);
  d.stop();
}

TEST(DaemonVision, AnEyeWhoseCameraFailsStopsAndSaysItIsBlind) {
  // The replay ends after its one frame: the camera fails, and the eye
  // stops and says why (the control loop's refusals: control_loop_test).
  const std::string dir = test::temp_dir("uvc_blind");
  const std::string text = daemon_text(sim() + uvc_replay(dir, false) +
                           "  - name: eye_uvc\n    plugin: eye\n    kind: vision\n    depends_on: [eyes]\n");
  auto cfg = parse_config(text, "test.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  const Result started = d.start();
  ASSERT_TRUE(started.ok()) << started.message();
  std::vector<Event> notices;
  ASSERT_TRUE(wait_for(d, [&] {
    for (const Event& e : d.take_notices()) notices.push_back(e);
    return d.vision("eye_uvc") == nullptr;
  })) << "the eye stops";
  EXPECT_EQ(d.component("eyes")->state(), LifecycleState::error);
  // Whichever of the two sequences ends first.
  auto ended = [&](const std::string& t, const std::string& prefix) {
    return t == prefix + dir + "/left_%04d.png: the sequence ended after 1 frames" ||
           t == prefix + dir + "/right_%04d.png: the sequence ended after 1 frames";
  };
  bool camera = false, eye = false;
  for (const Event& e : notices) {
    camera = camera || (std::string(e.source) == "eyes" && ended(e.text, ""));
    eye = eye || (std::string(e.source) == "eye_uvc" && ended(e.text, "blind: eyes: "));
  }
  EXPECT_TRUE(camera) << "the camera's fault is an event";
  EXPECT_TRUE(eye) << "the eye says it is blind, and why";
  d.stop();
}

}  // namespace
}  // namespace handeye
