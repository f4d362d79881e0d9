// Vision in the daemon: the eye sees through the simulated robot's camera on
// its own thread, percepts reach a reader without locks, and a hardware
// recovery (which replaces the camera) brings the eye back. A stereo camera
// of its own beside the head's driver (uvc_stereo replaying the sim's view)
// sees what the sim's camera sees, placed by the head's readings. A saccade
// map learned on a miscalibrated robot is kept, used, and read back.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <thread>

#include "calibration.hpp"
#include "daemon.hpp"
#include "handeye/files.hpp"
#include "handeye/saccades.hpp"
#include "saccade_file.hpp"
#include "renderer.hpp"
#include "sim_robot.hpp"
#include "retina.hpp"
#include "support/saccade_count.hpp"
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

TEST(DaemonVision, TheEyeDrawsItsViewOnlyWhileImagesAreWantedAndAtTheirRate) {
  auto cfg = parse_config(config_text(sim()), "test.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  ASSERT_TRUE(d.start().ok());
  ImageExchange& images = d.images();
  ASSERT_TRUE(wait_for(d, [&] { return d.vision("eye")->frames() > 10; }));
  EXPECT_EQ(images.images(), 0u) << "nobody watches: nothing is drawn";
  ViewImage got;
  EXPECT_FALSE(images.take(got, 0));
  // 5 images a second, from frames at the camera's 20 Hz: for at least
  // 1.2 s and until three are drawn (under a sanitizer on a loaded machine
  // they can take longer), then at most the rate asked over the time taken.
  images.want(0.2, 80);
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(wait_for(
      d,
      [&] {
        return images.images() >= 3 && std::chrono::steady_clock::now() - t0 >= std::chrono::milliseconds(1200);
      },
      std::chrono::seconds(30)))
      << "images are drawn while wanted";
  const std::uint64_t drawn = images.images();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(drawn, 3u);
  EXPECT_LE(static_cast<double>(drawn), seconds / 0.2 + 1.0) << "at most the rate asked";
  ASSERT_TRUE(images.take(got, 0));
  EXPECT_EQ(got.sequence, drawn);
  EXPECT_FALSE(images.take(got, got.sequence)) << "taken: nothing newer yet";
  // A JPEG of the left image, 1024 x 768, with the retina drawn on it.
  ASSERT_GT(got.jpeg.size(), 1000u);
  EXPECT_EQ(got.jpeg[0], 0xFF);
  EXPECT_EQ(got.jpeg[1], 0xD8);
  const cv::Mat img = cv::imdecode(got.jpeg, cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 1024);
  ASSERT_EQ(img.rows, 768);
  EXPECT_EQ(got.width, 1024);
  EXPECT_GT(got.frame, 0u);
  EXPECT_GT(got.draw_us, 0.0);
  // The central area's circle is white at its top (radius from the retina):
  // brighter than the image 12 px inside it.
  const vision::Retina retina(sim::default_config().stereo.intrinsics);
  const int u = static_cast<int>(std::lround(retina.centre_u()));
  const int v = static_cast<int>(std::lround(retina.centre_v() - retina.central_radius()));
  int line = 0;
  for (int dv = -2; dv <= 2; ++dv) {
    const cv::Vec3b p = img.at<cv::Vec3b>(v + dv, u);
    line = std::max(line, p[0] + p[1] + p[2]);
  }
  const cv::Vec3b inside = img.at<cv::Vec3b>(v + 12, u);
  EXPECT_GT(line, inside[0] + inside[1] + inside[2] + 150) << "the central area is drawn";
  // Nobody watches any more: the drawing stops.
  images.want(0, 80);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // a frame being drawn ends
  const std::uint64_t stopped = images.images();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(images.images(), stopped);
  d.stop();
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
  // Whichever of the two sequences ends first; or, where the machine is
  // slow enough (ThreadSanitizer) that a capture thread does not come back
  // for the end within stall_s, the stall it is seen as first.
  auto stopped = [&](const std::string& t) {
    for (const char* side : {"left", "right"}) {
      const std::string seq = dir + "/" + side + "_%04d.png";
      if (t == seq + ": the sequence ended after 1 frames" ||
          t == std::string(side) + " camera " + seq + ": no frame for 0.5 s (stall_s)")
        return true;
    }
    return false;
  };
  bool camera = false, eye = false;
  std::string why;
  for (const Event& e : notices) {
    if (std::string(e.source) == "eyes" && stopped(e.text)) {
      camera = true;
      why = e.text;
    }
  }
  // The eye says it is blind with the camera's own reason.
  for (const Event& e : notices) eye = eye || (std::string(e.source) == "eye_uvc" && e.text == "blind: eyes: " + why);
  EXPECT_TRUE(camera) << "the camera's fault is an event";
  EXPECT_TRUE(eye) << "the eye says it is blind, and why";
  d.stop();
}


// ---- the learned saccade map -------------------------------------------------

// The sim told a camera mount 10 degrees off what it renders with; the
// only salience is the ball in its fingers; gaze learns the saccades.
const double kMountError[3] = {3.0, -4.0, 8.5};  // deg

std::string miscalibrated(const std::string& state) {
  return "daemon:\n  plugin_path: [" + test::plugin_dir() + "]\n  stats_period_s: 0\n  state_dir: " + state +
         "\nexecutive:\n  period_s: 0.001\ncomponents:\n"
         "  - name: robot\n    plugin: sim\n    kind: hardware\n    params:\n      world: " +
         test::source_dir() + "/etc/worlds/babble.yaml\n      ball_in_gripper: true\n"
         "      camera.mount_error_deg: [3.0, -4.0, 8.5]\n"
         "  - name: eye\n    plugin: eye\n    kind: vision\n"
         "  - name: gaze\n    plugin: gaze\n    kind: behaviour\n    params: {saccade_s: 0.15, lost_s: 10}\n";
}

Goal goal_of(GoalKind kind, std::uint64_t id) {
  Goal g;
  g.kind = kind;
  std::strcpy(g.ticket.client, "test");
  g.ticket.request_id = id;
  return g;
}

// The goal's end (done or failed), the events about it gathered in `seen`.
bool goal_end(Daemon& d, std::uint64_t id, Event& end, std::chrono::seconds timeout) {
  return wait_for(
      d,
      [&] {
        Event e;
        while (d.loop()->pop_event(e)) {
          if (e.ticket.request_id == id && (e.kind == EventKind::goal_done || e.kind == EventKind::goal_failed ||
                                            e.kind == EventKind::goal_rejected)) {
            end = e;
            return true;
          }
        }
        return false;
      },
      timeout);
}

// A percept of the ball off the centre (in an inner or outer cell): the
// head looks at a point beside the fixated ball.
Percept ball_off_centre(Daemon& d, const Eigen::Vector3d& beside, std::uint64_t id) {
  Goal look = goal_of(GoalKind::look, id);
  for (int i = 0; i < 3; ++i) look.target[i] = beside(i);
  EXPECT_TRUE(d.loop()->push_goal(look));
  Event end;
  EXPECT_TRUE(goal_end(d, id, end, std::chrono::seconds(10)));
  EXPECT_EQ(end.kind, EventKind::goal_done) << end.text;
  PerceptSet seen;
  const std::uint64_t after = d.vision("eye")->frames() + 3;  // frames of the head at rest
  EXPECT_TRUE(wait_for(d, [&] {
    return d.vision("eye")->frames() > after && d.vision("eye")->percepts().try_read(seen) && seen.count > 0;
  }));
  return seen.items[0];
}

TEST(DaemonVision, ASaccadeMapLearnedOnAMiscalibratedRobotIsKeptUsedAndReadBack) {
  const std::string state = test::temp_dir("saccade_map");
  const std::string file = state + "/eye.saccades";
  auto cfg = parse_config(miscalibrated(state), "test.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  SaccadeMap learned;
  Eigen::Vector3d beside;
  Percept innate_view;
  {
    Daemon d(cfg.value(), cfg.value().plugin_path);
    const Result started = d.start();
    ASSERT_TRUE(started.ok()) << started.message();
    // About 10 s here; a sanitizer build's eye is many times slower.
    Goal calibrate = goal_of(GoalKind::calibrate_saccades, 1);
    calibrate.timeout_s = 600;
    ASSERT_TRUE(d.loop()->push_goal(calibrate));
    Event end;
    ASSERT_TRUE(goal_end(d, 1, end, std::chrono::seconds(600)));
    ASSERT_EQ(end.kind, EventKind::goal_done) << end.text;
    std::printf("%s\n", end.text);
    ASSERT_TRUE(wait_for(d, [&] { return read_saccade_map(file, learned).ok(); })) << "kept in the state directory";
    // The learned mount undoes the error the sim was told.
    const Eigen::Vector3d r(learned.mount_rotation[0], learned.mount_rotation[1], learned.mount_rotation[2]);
    const Eigen::Vector3d want = -Eigen::Vector3d(kMountError[0], kMountError[1], kMountError[2]) * (M_PI / 180.0);
    std::printf("mount rotation learned (deg): %.3f %.3f %.3f, the error undone: %.3f %.3f %.3f; rms %.2f px, %d views\n",
                r(0) * 180 / M_PI, r(1) * 180 / M_PI, r(2) * 180 / M_PI, want(0) * 180 / M_PI,
                want(1) * 180 / M_PI, want(2) * 180 / M_PI, learned.rms_px, learned.views);
    // The head's encoders read whole units of 0.35 deg with noise: each
    // view's head is uncertain by about 0.15 deg. Alone this comes out
    // 0.1-0.3 deg; beside two CPU-bound suites on two cores, 0.94 deg was
    // seen (rms 2.1 px: frames placed by head readings that lag). Against
    // the 10 deg error undone, 1.5 deg is the bound.
    EXPECT_LT((r - want).norm() * 180 / M_PI, 1.5) << "deg";
    EXPECT_LT(learned.rms_px, 3.0);
    // 27 planned; a slow build can miss a few (lost_s without a frame).
    EXPECT_GE(learned.views, 12);
    // Every cell's saccade against the true camera's, beside the innate
    // map's from the mount the sim was told.
    const StereoModel truth = sim::default_config().stereo;
    const StereoModel& told = d.component("robot")->component()->as_hardware()->stereo_camera()->stereo_model();
    double worst_learned = 0, worst_innate = 0;
    const RetinaConstants rc;
    for (int ring = 2; ring <= 3; ++ring) {
      for (int j = 1; j <= 12; ++j) {
        double u = 0, v = 0, tp = 0, tt = 0, wp = 0, wt = 0;
        rc.centre(truth.intrinsics, ring, j, u, v);
        ASSERT_TRUE(foveate(truth, learned.pan0, learned.tilt0, u, v, learned.depth, tp, tt));
        ASSERT_TRUE(foveate(told, learned.pan0, learned.tilt0, u, v, learned.depth, wp, wt));
        const double lp = ring == 2 ? learned.inner_pan[j - 1] : learned.outer_pan[j - 1];
        const double lt = ring == 2 ? learned.inner_tilt[j - 1] : learned.outer_tilt[j - 1];
        worst_learned = std::max(worst_learned, std::hypot(lp - tp, lt - tt));
        worst_innate = std::max(worst_innate, std::hypot(wp - tp, wt - tt));
      }
    }
    std::printf("worst cell saccade against the true camera's: learned %.4f rad, innate %.4f rad\n", worst_learned,
                worst_innate);
    EXPECT_LT(worst_learned, 0.01);
    EXPECT_GT(worst_innate, 0.05);
    // Fewer saccades to the central area with it, from head poses all
    // around the ball.
    vision::Retina with_learned(truth.intrinsics), with_innate(told.intrinsics);
    ASSERT_TRUE(with_learned.use_saccade_map(learned));
    with_innate.build_saccade_map(told, 0, 0.8, 0.5);  // the eye's innate map
    const Eigen::Vector3d seen_ball = left_camera_in_root(truth, learned.pan0, learned.tilt0) *
                                      Eigen::Vector3d(0, 0, learned.depth);
    const test::SaccadeCount n =
        test::compare_saccades(with_learned, with_innate, truth, seen_ball, learned.pan0, learned.tilt0, 200);
    std::printf("saccades to the central area from %d head poses: learned %d, innate %d (%d where learned took more)\n",
                n.points, n.first, n.second, n.first_worse);
    EXPECT_LT(n.first, n.second);

    // The eye uses it: a percept's saccade is its cell's in the learned map.
    // The head looks 0.1 m beside where the ball was fixated.
    const Eigen::Vector3d ball = left_camera_in_root(told, learned.pan0, learned.tilt0) *
                                 Eigen::Vector3d(0, 0, learned.depth);
    beside = ball + Eigen::Vector3d(0, 0.1, 0);
    const Percept p = ball_off_centre(d, beside, 2);
    ASSERT_TRUE(p.area == RetinaArea::inner || p.area == RetinaArea::outer) << static_cast<int>(p.area);
    const auto j = static_cast<std::size_t>(p.cell);
    EXPECT_EQ(p.saccade_pan, p.area == RetinaArea::inner ? learned.inner_pan[j] : learned.outer_pan[j]);
    EXPECT_EQ(p.saccade_tilt, p.area == RetinaArea::inner ? learned.inner_tilt[j] : learned.outer_tilt[j]);
    d.stop();
  }
  {
    // A new daemon reads it back from the state directory.
    Daemon d(cfg.value(), cfg.value().plugin_path);
    ASSERT_TRUE(d.start().ok());
    const Percept p = ball_off_centre(d, beside, 3);
    const auto j = static_cast<std::size_t>(p.cell);
    EXPECT_EQ(p.saccade_pan, p.area == RetinaArea::inner ? learned.inner_pan[j] : learned.outer_pan[j]);
    d.stop();
  }
  {
    // A torn or foreign file: the daemon runs on with the innate map, the
    // log names the file and line, and the file stays for the user.
    ASSERT_TRUE(write_file_atomically(file, "format 1\nimage 1024 768\nviews many\n").ok());
    testing::internal::CaptureStderr();
    Daemon d(cfg.value(), cfg.value().plugin_path);
    ASSERT_TRUE(d.start().ok());
    const std::string log = testing::internal::GetCapturedStderr();
    EXPECT_NE(log.find(file + ":3: views: 'many' is not a finite number; it uses its innate saccade map"),
              std::string::npos)
        << log;
    innate_view = ball_off_centre(d, beside, 4);
    const auto j = static_cast<std::size_t>(innate_view.cell);
    const double learned_pan = innate_view.area == RetinaArea::inner ? learned.inner_pan[j] : learned.outer_pan[j];
    EXPECT_GT(std::fabs(innate_view.saccade_pan - learned_pan), 1e-3) << "the innate map's saccade";
    d.stop();
    std::string text;
    ASSERT_TRUE(read_file(file, text).ok());
    EXPECT_EQ(text, "format 1\nimage 1024 768\nviews many\n");
  }
}

}  // namespace
}  // namespace handeye
