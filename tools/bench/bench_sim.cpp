// handeye-bench sim: render time of one stereo pair of the default world and
// the cost of one contact query against a ten-object world.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "bench.hpp"
#include "contact.hpp"
#include "renderer.hpp"
#include "sim_robot.hpp"
#include "world.hpp"

namespace handeye::bench {
namespace {

struct Options {
  std::string world_file = std::string(HANDEYE_SOURCE_DIR) + "/etc/worlds/default.yaml";
  std::string png_dir;
  int frames = 200;
  bool json = false;
};

void define(CLI::App& sub, Options& o) {
  sub.add_flag("--json", o.json, "one JSON line");
  sub.add_option("--frames", o.frames, "stereo pairs rendered")->check(CLI::Range(10, 1000000));
  sub.add_option("--world", o.world_file, "the world (YAML)")->check(CLI::ExistingFile);
  sub.add_option("--png", o.png_dir, "write a stereo pair and its depth there")
      ->check(CLI::ExistingDirectory);
}

void write_frame_png(const StereoFrame& frame, const std::string& dir) {
  const cv::Mat left(frame.left.height, frame.left.width, CV_8UC3,
                     const_cast<std::uint8_t*>(frame.left.data.data()));
  const cv::Mat right(frame.right.height, frame.right.width, CV_8UC3,
                      const_cast<std::uint8_t*>(frame.right.data.data()));
  cv::imwrite(dir + "/sim_left.png", left);
  cv::imwrite(dir + "/sim_right.png", right);
  // Depth as grey: near bright, far dark, no depth black.
  const cv::Mat points(frame.points.height, frame.points.width, CV_32FC3,
                       const_cast<std::uint8_t*>(frame.points.data.data()));
  cv::Mat depth(points.rows, points.cols, CV_8UC1);
  for (int v = 0; v < points.rows; ++v) {
    for (int u = 0; u < points.cols; ++u) {
      const float z = points.at<cv::Vec3f>(v, u)[2];
      depth.at<std::uint8_t>(v, u) =
          z == z ? static_cast<std::uint8_t>(std::clamp(255.0f * (1.5f - z), 0.0f, 255.0f)) : 0;
    }
  }
  cv::imwrite(dir + "/sim_depth.png", depth);
}

int run_sim(const Options& args) {
  const std::string& world_file = args.world_file;
  const std::string& png_dir = args.png_dir;
  const int frames = args.frames;
  const bool json = args.json;
  sim::World world;
  std::string error;
  if (!sim::load_world(world_file, world, error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 2;
  }
  const sim::SimConfig config = sim::default_config();
  sim::Renderer renderer(config.stereo, config.arm, world, config.render);
  StereoFrame frame;
  renderer.allocate(frame);

  // The arm moves every frame; the head holds still (the common case, which
  // reuses the world layer) or moves every frame (everything drawn anew).
  sim::SceneState s;
  const auto& cal = config.calibration;
  auto pose = [&](int i, bool move_head) {
    s.sequence = static_cast<std::uint64_t>(i);
    s.arm[0] = cal[sim::kJ1].to_rad(450 + (i * 7) % 60);
    s.arm[1] = cal[sim::kJ2].to_rad(500 + (i * 13) % 120);
    s.arm[2] = cal[sim::kJ3].to_rad(550 + (i * 17) % 150);
    s.pan = cal[sim::kPan].to_rad(move_head ? 500 + (i * 11) % 80 : 534.5);
    s.tilt = cal[sim::kTilt].to_rad(move_head ? 655 + (i * 3) % 40 : 674);
  };
  pose(0, false);
  renderer.render(s, frame);  // first frame: sizes everything
  std::vector<double> steady, moving;
  for (int i = 1; i <= frames; ++i) {
    pose(i, false);
    const double t0 = now_ms();
    renderer.render(s, frame);
    steady.push_back(now_ms() - t0);
  }
  for (int i = 1; i <= frames / 4; ++i) {
    pose(i, true);
    const double t0 = now_ms();
    renderer.render(s, frame);
    moving.push_back(now_ms() - t0);
  }
  if (!png_dir.empty()) {
    pose(0, false);
    s.arm[1] = cal[sim::kJ2].to_rad(560);
    s.arm[2] = cal[sim::kJ3].to_rad(600);
    renderer.render(s, frame);
    write_frame_png(frame, png_dir);
  }

  // Ten objects: the default world's and more of each shape around it.
  sim::World ten = world;
  for (int i = 0; static_cast<int>(ten.objects.size()) < 10; ++i) {
    sim::Object o;
    o.name = "extra" + std::to_string(i);
    o.shape = i % 3 == 0 ? sim::Shape::sphere : i % 3 == 1 ? sim::Shape::box : sim::Shape::cylinder;
    o.radius = 0.03;
    o.height = 0.1;
    o.size = Eigen::Vector3d(0.05, 0.06, 0.07);
    o.position = Eigen::Vector3d(0.2 + 0.05 * i, -0.2 + 0.04 * i, 0.05 + 0.01 * i);
    ten.objects.push_back(o);
  }
  std::vector<double> query;
  int hits = 0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d hand(0.15 + 0.0002 * (i % 1000), -0.2 + 0.0004 * (i % 1000),
                               0.01 + 0.0001 * (i % 997));
    const auto t0 = std::chrono::steady_clock::now();
    const bool hit = sim::sphere_against_world(hand, config.arm.touch_radius, ten).penetrating;
    query.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
    hits += hit ? 1 : 0;
  }
  const Percentiles r = percentiles(steady), m = percentiles(moving), q = percentiles(query);
  if (json) {
    tools::print_json({{"render_ms", percentiles_json(r, 3)},
                       {"render_head_moving_ms", percentiles_json(m, 3)},
                       {"contact_query_us", percentiles_json(q, 3)},
                       {"width", config.stereo.intrinsics.width},
                       {"height", config.stereo.intrinsics.height},
                       {"objects_in_query", ten.objects.size()},
                       {"query_hits", hits}});
  } else {
    std::printf("stereo pair %dx%d, head still: p50 %.2f ms  p99 %.2f ms\n",
                config.stereo.intrinsics.width, config.stereo.intrinsics.height, r.p50, r.p99);
    std::printf("stereo pair, head moving:       p50 %.2f ms  p99 %.2f ms\n", m.p50, m.p99);
    std::printf("contact query, %zu objects:      p50 %.2f us  p99 %.2f us\n", ten.objects.size(),
                q.p50, q.p99);
  }
  return 0;
}

}  // namespace

void add_sim(CLI::App& app, Run& chosen) {
  add<Options>(app, chosen, "sim", "stereo render time and contact query cost of the simulator",
               define, run_sim);
}

}  // namespace handeye::bench
