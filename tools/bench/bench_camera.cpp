// handeye-bench camera: what the uvc_stereo camera costs per pair at
// 1024 x 768, on an image sequence of synthetic board views through a
// distorted pair: decoding the two PNGs (the capture threads' work),
// rectifying the pair (the vision thread's grab), per-pixel depth by BM and
// SGBM, a whole grab through the component, and the eye's own frame time on
// the rectified pair, beside the frame budget at 20 FPS (50 ms).
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

#include "bench.hpp"
#include "calibration.hpp"
#include "config.hpp"
#include "eye.hpp"
#include "rectifier.hpp"
#include "synthetic.hpp"
#include "uvc_camera.hpp"

namespace handeye::bench {

namespace {

// The example pair (640 x 480) scaled to 1024 x 768.
camera::StereoCalibration pair_1024() {
  camera::StereoCalibration c = camera::example_pair();
  const double s = 1024.0 / 640.0;
  c.image_size = cv::Size(1024, 768);
  for (cv::Mat* k : {&c.left_k, &c.right_k}) {
    k->at<double>(0, 0) *= s;
    k->at<double>(1, 1) *= s;
    k->at<double>(0, 2) *= s;
    k->at<double>(1, 2) *= s;
  }
  return c;
}

double median_ms(std::vector<double> v) {
  return percentiles(std::move(v)).p50;
}

struct Options {
  bool json = false;
  int frames = 20;
};

void define(CLI::App& sub, Options& o) {
  sub.add_flag("--json", o.json, "one JSON line");
  sub.add_option("--frames", o.frames, "stereo pairs in the image sequence")
      ->check(CLI::Range(2, 100000));
}

int camera(const Options& o) {
  const bool json = o.json;
  const int frames = o.frames;
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("handeye-bench-camera-" + std::to_string(::getpid())))
                              .string();
  std::filesystem::create_directories(dir);
  const camera::StereoCalibration cal = pair_1024();
  const camera::Board board{9, 6, 0.05};
  {
    const camera::SyntheticCamera l(cv::Matx33d(cal.left_k), cal.left_d, cal.image_size);
    const camera::SyntheticCamera r(cv::Matx33d(cal.right_k), cal.right_d, cal.image_size);
    const cv::Matx33d rot(cal.rotation);
    const cv::Vec3d t(cal.translation);
    const std::vector<camera::BoardPose> views = camera::board_poses(board, frames, cv::norm(t));
    for (int i = 0; i < frames; ++i) {
      char name[40];
      const auto& v = views[static_cast<std::size_t>(i)];
      std::snprintf(name, sizeof name, "/left_%04d.png", i);
      cv::imwrite(dir + name, l.view(board, v.r, v.t));
      std::snprintf(name, sizeof name, "/right_%04d.png", i);
      cv::imwrite(dir + name, r.view(board, rot * v.r, rot * v.t + t));
    }
  }
  if (Result w = camera::write_calibration(dir + "/stereo.yaml", cal); !w) {
    std::fprintf(stderr, "handeye-bench camera: %s\n", w.message().c_str());
    return 1;
  }

  // The parts one by one.
  camera::Rectifier rect;
  if (Result r = rect.build(cal); !r) {
    std::fprintf(stderr, "handeye-bench camera: %s\n", r.message().c_str());
    return 1;
  }
  std::vector<double> decode, rectify, bm, sgbm;
  cv::Mat left(cal.image_size, CV_8UC3), right(cal.image_size, CV_8UC3);
  camera::DepthMaker depth_bm, depth_sgbm;
  Image points;
  points.allocate(cal.image_size.width, cal.image_size.height, PixelFormat::xyz32f);
  (void)depth_bm.configure(camera::DepthMode::bm, rect.intrinsics(), rect.baseline(), {}, 128, 15);
  (void)depth_sgbm.configure(camera::DepthMode::sgbm, rect.intrinsics(), rect.baseline(), {}, 128,
                             5);
  for (int i = 0; i < frames; ++i) {
    char l[40], r[40];
    std::snprintf(l, sizeof l, "/left_%04d.png", i);
    std::snprintf(r, sizeof r, "/right_%04d.png", i);
    double t0 = now_ms();
    const cv::Mat raw_l = cv::imread(dir + l, cv::IMREAD_COLOR),
                  raw_r = cv::imread(dir + r, cv::IMREAD_COLOR);
    decode.push_back(now_ms() - t0);
    t0 = now_ms();
    rect.rectify(raw_l, raw_r, left, right);
    rectify.push_back(now_ms() - t0);
    t0 = now_ms();
    depth_bm.compute(left, right, points);
    bm.push_back(now_ms() - t0);
    if (i < 5) {  // semi-global matching is slow: a few frames tell
      t0 = now_ms();
      depth_sgbm.compute(left, right, points);
      sgbm.push_back(now_ms() - t0);
    }
  }

  // A whole grab through the component (a free-running sequence: each pair
  // decoded on the capture threads while the last one is rectified), and
  // the eye on what it gives.
  std::vector<double> grab, eye_ms;
  {
    camera::UvcStereo cam;
    const std::string text =
        "components:\n  - name: eyes\n    plugin: uvc_stereo\n    kind: hardware\n    params:\n"
        "      left: " +
        dir + "/left_%04d.png\n      right: " + dir +
        "/right_%04d.png\n"
        "      width: 1024\n      height: 768\n      rate: free\n      loop: true\n"
        "      calibration: " +
        dir +
        "/stereo.yaml\n"
        "      head_base_in_root: {xyz: [-0.12, 0, 0.62], rpy: [0, 0, 0]}\n"
        "      left_in_head: {xyz: [0.03, 0.05, 0.04], rpy: [-1.5707963, 0, -1.5707963]}\n";
    auto cfg = parse_config(text, "bench.yaml");
    if (!cfg.ok()) {
      std::fprintf(stderr, "handeye-bench camera: %s\n", cfg.error().c_str());
      return 1;
    }
    Params p = cfg.value().components[0].params;
    if (Result r = cam.on_configure(p); !r) {
      std::fprintf(stderr, "handeye-bench camera: %s\n", r.message().c_str());
      return 1;
    }
    if (Result r = cam.on_activate(); !r) {
      std::fprintf(stderr, "handeye-bench camera: %s\n", r.message().c_str());
      return 1;
    }
    StereoFrame f;
    cam.prepare(f);
    vision::Eye eye(cam.stereo_model(), vision::EyeParams{});
    PerceptSet out;
    for (int i = 0; i < frames + 1; ++i) {
      const double t0 = now_ms();
      if (!cam.grab(f, 2'000'000'000)) break;
      const double t1 = now_ms();
      f.head_pan = f.head_tilt = 0;
      eye.process(f, out);
      if (i > 0) {  // the first includes the threads' start
        grab.push_back(t1 - t0);
        eye_ms.push_back(now_ms() - t1);
      }
    }
    (void)cam.on_deactivate();
    (void)cam.on_cleanup();
  }
  std::filesystem::remove_all(dir);

  const double budget = 50.0;
  if (json) {
    tools::print_json({{"width", 1024},
                       {"height", 768},
                       {"frames", frames},
                       {"decode_pair_ms", tools::rounded(median_ms(decode), 3)},
                       {"rectify_pair_ms", tools::rounded(median_ms(rectify), 3)},
                       {"depth_bm_ms", tools::rounded(median_ms(bm), 3)},
                       {"depth_sgbm_ms", tools::rounded(median_ms(sgbm), 3)},
                       {"grab_ms", tools::rounded(median_ms(grab), 3)},
                       {"eye_frame_ms", tools::rounded(median_ms(eye_ms), 3)},
                       {"budget_ms", tools::rounded(budget, 1)}});
  } else {
    std::printf("uvc_stereo at 1024 x 768, %d pairs (medians, ms)\n", frames);
    std::printf("  decode a PNG pair (capture threads)   %8.2f\n", median_ms(decode));
    std::printf("  rectify the pair (grab)               %8.2f\n", median_ms(rectify));
    std::printf("  depth, BM 128 disparities             %8.2f\n", median_ms(bm));
    std::printf("  depth, SGBM 128 disparities           %8.2f\n", median_ms(sgbm));
    std::printf("  grab through the component            %8.2f\n", median_ms(grab));
    std::printf("  the eye's frame                       %8.2f\n", median_ms(eye_ms));
    std::printf("  frame budget at 20 FPS                %8.2f\n", budget);
  }
  return 0;
}

}  // namespace

void add_camera(CLI::App& app, Run& chosen) {
  add<Options>(app, chosen, "camera",
               "the uvc_stereo camera at 1024 x 768 on an image sequence: decoding, rectification, "
               "depth, a grab",
               define, camera);
}

}  // namespace handeye::bench
