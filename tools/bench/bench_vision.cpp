// handeye-bench vision: the eye's per-frame pipeline (colour salience, 3-D
// from the per-pixel image, retina areas and saccades) on a 1024 x 768 frame
// of the simulated platform with the ball in view, and one hand-tracking
// step (optical flow, the head's motion taken out) on a recorded reach.
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "bench.hpp"
#include "eye.hpp"
#include "hand_tracker.hpp"
#include "handeye/stereo_geometry.hpp"
#include "overlay.hpp"
#include "renderer.hpp"
#include "sim_robot.hpp"
#include "world.hpp"

namespace handeye::bench {

namespace {

struct Options {
  bool json = false;
  int frames = 300;
  std::string png;
};

void define(CLI::App& sub, Options& o) {
  sub.add_flag("--json", o.json, "one JSON line");
  sub.add_option("--frames", o.frames, "frames timed")->check(CLI::Range(1, 1000000));
  sub.add_option("--png", o.png, "write the frame with the retina drawn on it there")
      ->check(CLI::ExistingDirectory);
}

int vision(const Options& o) {
  const bool json = o.json;
  const int frames = o.frames;
  const std::string& png = o.png;
  sim::World world;
  std::string error;
  if (!sim::load_world(std::string(HANDEYE_SOURCE_DIR) + "/etc/worlds/default.yaml", world,
                       error)) {
    std::fprintf(stderr, "handeye-bench vision: %s\n", error.c_str());
    return 1;
  }
  sim::SimConfig c = sim::default_config();
  sim::Renderer renderer(c.stereo, c.arm, world, c.render);
  StereoFrame frame;
  renderer.allocate(frame);
  // Look at the target ball.
  const sim::Object* ball = world.find("target_ball");
  double pan = 0, tilt = 0.8;
  if (ball != nullptr) {
    const Eigen::Vector3d cam = left_camera_in_root(c.stereo, 0, 0.8).inverse() * ball->position;
    double u = 0, v = 0;
    project(c.stereo.intrinsics, cam, u, v);
    double dp = 0, dt = 0;
    if (foveate(c.stereo, 0, 0.8, u, v, cam.norm(), dp, dt)) {
      pan = dp;
      tilt = 0.8 + dt;
    }
  }
  const auto& cal = c.calibration;
  sim::SceneState s;
  s.arm[0] = cal[sim::kJ1].to_rad(470);
  s.arm[1] = cal[sim::kJ2].to_rad(560);
  s.arm[2] = cal[sim::kJ3].to_rad(640);
  s.pan = s.measured_pan = pan;
  s.tilt = s.measured_tilt = tilt;
  renderer.render(s, frame);
  frame.head_pan = pan;
  frame.head_tilt = tilt;

  // The shipped eye, and beside it in the same run the eye without the
  // outline's circle fit (the centroid alone), for what the fit costs.
  vision::Eye eye(c.stereo, vision::EyeParams{});
  vision::EyeParams centroid_only;
  centroid_only.fit_circles = false;
  vision::Eye plain(c.stereo, centroid_only);
  PerceptSet out, plain_out;
  eye.process(frame, out);  // the first frame sizes what it needs
  plain.process(frame, plain_out);
  std::vector<double> frame_ms, plain_ms;
  for (int k = 0; k < frames; ++k) {
    double t0 = now_ms();
    eye.process(frame, out);
    frame_ms.push_back(now_ms() - t0);
    t0 = now_ms();
    plain.process(frame, plain_out);
    plain_ms.push_back(now_ms() - t0);
  }
  if (!png.empty() &&
      !cv::imwrite(png + "/eye_overlay.png", vision::overlay(frame, eye.retina(), out))) {
    std::fprintf(stderr, "handeye-bench vision: cannot write %s/eye_overlay.png\n", png.c_str());
    return 1;
  }
  // Hand tracking on a reach: frames drawn first, tracking timed.
  const int reach = 60;
  std::vector<StereoFrame> recorded(static_cast<std::size_t>(reach));
  for (int f = 0; f < reach; ++f) {
    StereoFrame& r = recorded[static_cast<std::size_t>(f)];
    renderer.allocate(r);
    const double a = f / static_cast<double>(reach);
    s.arm[0] = cal[sim::kJ1].to_rad(470 + 30 * a);
    s.arm[1] = cal[sim::kJ2].to_rad(560 - 40 * a);
    s.arm[2] = cal[sim::kJ3].to_rad(640 - 80 * a);
    renderer.render(s, r);
    r.head_pan = pan;
    r.head_tilt = tilt;
  }
  vision::HandTracker tracker(c.stereo);
  std::vector<double> track_ms;
  for (int round = 0; round < std::max(1, frames / reach); ++round) {
    for (const StereoFrame& r : recorded) {
      const double t0 = now_ms();
      (void)tracker.step(r);
      track_ms.push_back(now_ms() - t0);
    }
  }
  // The camera topic's image: the live view drawn and encoded (JPEG, the
  // daemon's default quality 80), as the vision thread does while someone
  // watches; beside it the frame's processing above.
  std::vector<double> view_ms;
  std::vector<std::uint8_t> jpeg;
  for (int k = 0; k < std::max(1, frames / 4); ++k) {
    const double t0 = now_ms();
    const cv::Mat img = vision::live_view(frame, eye.retina(), out);
    (void)cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, 80});
    view_ms.push_back(now_ms() - t0);
  }
  const Percentiles f = percentiles(frame_ms), h = percentiles(track_ms), n = percentiles(plain_ms),
                    v = percentiles(view_ms);
  if (json) {
    tools::print_json({{"frame_ms", percentiles_json(f, 3)},
                       {"frame_without_circle_fit_ms", percentiles_json(n, 3)},
                       {"hand_track_ms", percentiles_json(h, 3)},
                       {"width", c.stereo.intrinsics.width},
                       {"height", c.stereo.intrinsics.height},
                       {"percepts", out.count},
                       {"camera_image_ms", percentiles_json(v, 3)},
                       {"camera_image_bytes", jpeg.size()}});
  } else {
    std::printf("eye, %dx%d, %d percept(s): p50 %.2f ms  p99 %.2f ms\n", c.stereo.intrinsics.width,
                c.stereo.intrinsics.height, out.count, f.p50, f.p99);
    std::printf("  without the circle fit:      p50 %.2f ms  p99 %.2f ms\n", n.p50, n.p99);
    std::printf("hand tracking step:            p50 %.2f ms  p99 %.2f ms\n", h.p50, h.p99);
    std::printf(
        "camera image (draw + JPEG 80): p50 %.2f ms  p99 %.2f ms, %zu bytes (%.0f KB/s at 5 Hz)\n",
        v.p50, v.p99, jpeg.size(), static_cast<double>(jpeg.size()) * 5 / 1000);
  }
  return 0;
}

}  // namespace

void add_vision(CLI::App& app, Run& chosen) {
  add<Options>(app, chosen, "vision",
               "the eye's per-frame pipeline (salience, 3-D, retina) and a hand-tracking step",
               define, vision);
}

}  // namespace handeye::bench
