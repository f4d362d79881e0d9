// The stereo camera: calibration recovered from synthetic chessboard views
// of a known pair (intrinsics, distortion, baseline), calibration files and
// their errors, and the uvc_stereo component on image sequences and on
// scripted sources (rectified rows, depth, pairing by timestamp, stalls and
// ends, missing devices).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>

#include "calibration.hpp"
#include "config.hpp"
#include "head_calibrator.hpp"
#include "rectifier.hpp"
#include "stereo_calibrator.hpp"
#include "support/test_paths.hpp"
#include "synthetic.hpp"
#include "uvc_camera.hpp"

namespace handeye::camera {
namespace {

// The example pair (synthetic.hpp) as the truth.
struct Truth {
  StereoCalibration cal = example_pair();
  cv::Size size = cal.image_size;
  cv::Matx33d kl{cal.left_k}, kr{cal.right_k};
  cv::Mat dl = cal.left_d, dr = cal.right_d;
  cv::Matx33d r{cal.rotation};
  cv::Vec3d t{cal.translation};
  Board board{9, 6, 0.03};
  StereoCalibration calibration() const { return cal; }
};

using View = BoardPose;

std::vector<View> poses(const Board& b, int n) {
  return board_poses(b, n, 0.10);
}

struct Rig {
  Truth truth;
  SyntheticCamera left{truth.kl, truth.dl, truth.size};
  SyntheticCamera right{truth.kr, truth.dr, truth.size};
  PairImages pair(const View& v, int i) const {
    PairImages p;
    p.left_name = "left_" + std::to_string(i) + ".png";
    p.right_name = "right_" + std::to_string(i) + ".png";
    p.left = left.view(truth.board, v.r, v.t);
    p.right = right.view(truth.board, truth.r * v.r, truth.r * v.t + truth.t);
    return p;
  }
};

const Rig& rig() {
  static const Rig r;
  return r;
}

TEST(Synthetic, CornersAreFoundWhereTheModelPutsThem) {
  const Rig& g = rig();
  const View v = poses(g.truth.board, 3)[1];
  const cv::Mat img = g.left.view(g.truth.board, v.r, v.t);
  std::vector<cv::Point2f> found;
  ASSERT_TRUE(find_corners(img, g.truth.board, found));
  const std::vector<cv::Point2f> truth = g.left.corners(g.truth.board, v.r, v.t);
  ASSERT_EQ(found.size(), truth.size());
  double worst = 0;
  for (std::size_t i = 0; i < found.size(); ++i) worst = std::max(worst, cv::norm(found[i] - truth[i]));
  EXPECT_LT(worst, 0.2) << "px";
}

TEST(StereoCalibration, RecoversTheIntrinsicsAndTheBaselineOfAKnownPair) {
  const Rig& g = rig();
  std::vector<PairImages> pairs;
  int i = 0;
  for (const View& v : poses(g.truth.board, 14)) pairs.push_back(g.pair(v, i++));
  StereoCalibration c;
  CalibrationReport report;
  const Result r = calibrate_stereo(pairs, g.truth.board, c, report);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(report.used, 14);
  EXPECT_TRUE(report.refused.empty());
  EXPECT_LT(c.rms_px, 0.2);
  auto rel = [](double got, double want) { return std::fabs(got - want) / std::fabs(want); };
  EXPECT_LT(rel(c.left_k.at<double>(0, 0), 610), 0.005);
  EXPECT_LT(rel(c.left_k.at<double>(1, 1), 606), 0.005);
  EXPECT_LT(rel(c.right_k.at<double>(0, 0), 604), 0.005);
  EXPECT_LT(rel(c.right_k.at<double>(1, 1), 601), 0.005);
  EXPECT_NEAR(c.left_k.at<double>(0, 2), 322.5, 2.0);
  EXPECT_NEAR(c.right_k.at<double>(1, 2), 243.8, 2.0);
  EXPECT_LT(rel(cv::norm(c.translation), cv::norm(g.truth.t)), 0.005);
  // The lens model: the estimated distortion undoes the true one wherever
  // the boards were seen (its coefficients trade off against each other, so
  // they are not compared one by one; beyond the boards it extrapolates).
  std::vector<cv::Point2f> seen;
  for (const View& v : poses(g.truth.board, 14)) {
    for (const cv::Point2f& q : g.left.corners(g.truth.board, v.r, v.t)) seen.push_back(q);
  }
  const cv::Rect covered = cv::boundingRect(seen);
  std::vector<cv::Point2f> grid;
  for (int v = covered.y; v < covered.br().y; v += 20) {
    for (int u = covered.x; u < covered.br().x; u += 20) grid.emplace_back(static_cast<float>(u), static_cast<float>(v));
  }
  EXPECT_GT(covered.area(), 640 * 480 / 2) << "the boards cover most of the image";
  std::vector<cv::Point2f> want, got;
  cv::undistortPoints(grid, want, cv::Mat(g.truth.kl), g.truth.dl, cv::noArray(), cv::Mat(g.truth.kl));
  cv::undistortPoints(grid, got, c.left_k, c.left_d, cv::noArray(), cv::Mat(g.truth.kl));
  double worst = 0;
  for (std::size_t n = 0; n < grid.size(); ++n) worst = std::max(worst, static_cast<double>(cv::norm(want[n] - got[n])));
  EXPECT_LT(worst, 1.0) << "px, the undistorted left image within " << covered;
  RecordProperty("rms_px", std::to_string(c.rms_px));
}

TEST(StereoCalibration, RefusesPairsWithoutTheBoardInBothImagesSayingWhich) {
  const Rig& g = rig();
  std::vector<PairImages> pairs;
  int i = 0;
  for (const View& v : poses(g.truth.board, 6)) pairs.push_back(g.pair(v, i++));
  pairs[2].right = cv::Mat(g.truth.size, CV_8UC3, cv::Scalar(128, 128, 128));
  StereoCalibration c;
  CalibrationReport report;
  ASSERT_TRUE(calibrate_stereo(pairs, g.truth.board, c, report).ok());
  ASSERT_EQ(report.refused.size(), 1u);
  EXPECT_EQ(report.refused[0], "left_2.png / right_2.png: no 9x6 board in the right image");
  EXPECT_EQ(report.used, 5);
  // Too few left.
  pairs.resize(3);
  const Result r = calibrate_stereo(pairs, g.truth.board, c, report);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message(), "only 2 of 3 pairs show the 9x6 board in both images; at least 5 are needed");
}

TEST(CalibrationFile, RoundTripsAndNamesWhatIsWrong) {
  const std::string dir = test::temp_dir("calfile");
  StereoCalibration c = Truth().calibration();
  c.rms_px = 0.12;
  c.pairs = 14;
  const std::string path = dir + "/stereo.yaml";
  ASSERT_TRUE(write_calibration(path, c).ok());
  StereoCalibration back;
  const Result r = read_calibration(path, back);
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(back.image_size, c.image_size);
  EXPECT_LT(cv::norm(back.left_k - c.left_k), 1e-12);
  EXPECT_LT(cv::norm(back.translation - c.translation), 1e-12);
  EXPECT_DOUBLE_EQ(back.rms_px, 0.12);
  EXPECT_FALSE(back.has_mount);

  const std::string text = test::read_file(path);
  auto broken = [&](const std::string& from, const std::string& to) {
    std::string t = text;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    const std::string p = test::write_file(dir, "broken.yaml", t);
    StereoCalibration out;
    const Result rr = read_calibration(p, out);
    EXPECT_FALSE(rr.ok());
    return rr.message();
  };
  EXPECT_EQ(broken("translation", "translatio"), dir + "/broken.yaml: translation: missing");
  EXPECT_EQ(broken("image_width: 640", "image_width: 64"),
            dir + "/broken.yaml: left_camera_matrix: the principal point (322.500000, 238.200000) is "
                  "outside the 64x480 image");
  EXPECT_NE(broken("rotation: !!opencv-matrix", "rotation: [1, 2").find(dir + "/broken.yaml: "),
            std::string::npos);
  StereoCalibration bad = c;
  bad.rotation = cv::Mat::eye(3, 3, CV_64F) * 2.0;
  const Result w = write_calibration(path, bad);
  ASSERT_FALSE(w.ok());
  EXPECT_NE(w.message().find("rotation: not a rotation"), std::string::npos) << w.message();
  ASSERT_TRUE(read_calibration(path, back).ok()) << "the old file is whole";
  StereoCalibration none;
  EXPECT_EQ(read_calibration(dir + "/none.yaml", none).message(), dir + "/none.yaml: cannot be read");
}

TEST(Rectifier, PutsBothImagesOfAPointOnOneRowAtTheDisparityOfItsDepth) {
  const Rig& g = rig();
  Rectifier rect;
  ASSERT_TRUE(rect.build(g.truth.calibration()).ok());
  EXPECT_NEAR(rect.baseline(), cv::norm(g.truth.t), 1e-3);
  const View v = poses(g.truth.board, 4)[3];
  const PairImages p = g.pair(v, 0);
  cv::Mat l(g.truth.size, CV_8UC3), r(g.truth.size, CV_8UC3);
  rect.rectify(p.left, p.right, l, r);
  std::vector<cv::Point2f> cl, cr;
  ASSERT_TRUE(find_corners(l, g.truth.board, cl));
  ASSERT_TRUE(find_corners(r, g.truth.board, cr));
  const CameraIntrinsics& k = rect.intrinsics();
  const std::vector<cv::Point3f> corners = board_corners(g.truth.board);
  double row = 0, depth = 0;
  for (std::size_t i = 0; i < cl.size(); ++i) {
    row = std::max(row, static_cast<double>(std::fabs(cl[i].y - cr[i].y)));
    const cv::Vec3d raw = v.r * cv::Vec3d(corners[i].x, corners[i].y, corners[i].z) + v.t;
    const cv::Vec3d rectified = rect.rectification() * raw;
    const double z = k.fx * rect.baseline() / (cl[i].x - cr[i].x);
    depth = std::max(depth, std::fabs(z - rectified[2]) / rectified[2]);
  }
  EXPECT_LT(row, 0.3) << "px between the rows of a corner's two images";
  EXPECT_LT(depth, 0.01) << "relative depth error from the disparity";
}

TEST(HeadCalibration, RecoversTheCamerasMountFromAFixedBoardAtSeveralHeadPoses) {
  const Rig& g = rig();
  Rectifier rect;
  ASSERT_TRUE(rect.build(g.truth.calibration()).ok());
  // The raw left camera on the head as the sim mounts it, a board fixed
  // below and ahead of the head, seen from nine head poses.
  const Board& b = g.truth.board;
  const cv::Matx44d mount = example_mount();
  const cv::Matx33d mount_r(mount(0, 0), mount(0, 1), mount(0, 2), mount(1, 0), mount(1, 1), mount(1, 2), mount(2, 0),
                            mount(2, 1), mount(2, 2));
  const cv::Vec3d mount_t(mount(0, 3), mount(1, 3), mount(2, 3));
  std::vector<HeadView> views;
  for (const SyntheticHeadView& v : head_views(g.left, b, mount)) {
    views.push_back({"pan " + std::to_string(v.pan) + " tilt " + std::to_string(v.tilt), v.pan, v.tilt, v.image});
  }
  views.push_back({"blank", 0.0, 0.4, cv::Mat(g.truth.size, CV_8UC3, cv::Scalar(128, 128, 128))});
  HeadCalibration hc;
  const Result res = calibrate_head(views, b, rect, hc);
  ASSERT_TRUE(res.ok()) << res.message();
  EXPECT_EQ(hc.used, 9);
  ASSERT_EQ(hc.refused.size(), 1u);
  EXPECT_EQ(hc.refused[0], "blank: no 9x6 board");
  EXPECT_LT(hc.rms_px, 0.5);
  // The truth for the rectified frame: the raw mount turned by the
  // rectification (p_raw = R1' p_rect).
  const cv::Matx33d want_r = mount_r * rect.rectification().t();
  double rot_err = 0;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) rot_err = std::max(rot_err, std::fabs(hc.left_in_head.rotation[r * 3 + c] - want_r(r, c)));
  }
  EXPECT_LT(rot_err, 0.005);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(hc.left_in_head.translation[i], mount_t[i], 0.003) << i;
  RecordProperty("rms_px", std::to_string(hc.rms_px));
  // Too few views, or a head that only pans: refused, saying why.
  std::vector<HeadView> few(views.begin(), views.begin() + 3);
  EXPECT_EQ(calibrate_head(few, b, rect, hc).message(), "only 3 of 3 views show the 9x6 board; at least 4 are needed");
  std::vector<HeadView> pan_only = {views[1], views[4], views[7], views[1]};
  EXPECT_NE(calibrate_head(pan_only, b, rect, hc).message().find("must turn about both axes"), std::string::npos);
}

TEST(PairStep, TakesPairsWithinTheSkewAndDropsTheOlderOtherwise) {
  const std::int64_t ms = 1'000'000;
  EXPECT_EQ(pair_step(false, 0, true, 0, 10 * ms), PairStep::wait);
  EXPECT_EQ(pair_step(true, 100 * ms, true, 105 * ms, 10 * ms), PairStep::take);
  EXPECT_EQ(pair_step(true, 100 * ms, true, 111 * ms, 10 * ms), PairStep::drop_left);
  EXPECT_EQ(pair_step(true, 130 * ms, true, 111 * ms, 10 * ms), PairStep::drop_right);
}

// --- the component -------------------------------------------------------

Params params_of(const std::string& yaml) {
  const std::string text = "components:\n  - name: eyes\n    plugin: uvc_stereo\n    kind: hardware\n    params:\n" + yaml;
  auto c = parse_config(text, "robot.yaml");
  EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.error());
  return c.ok() ? c.value().components[0].params : Params();
}

const char* kMount =
    "      head_base_in_root: {xyz: [-0.12, 0, 0.62], rpy: [0, 0, 0]}\n"
    "      left_in_head: {xyz: [0.03, 0.05, 0.04], rpy: [-1.5707963, 0, -1.5707963]}\n";

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

TEST(UvcStereo, ImageSequencesComeOutRectifiedWithTheRectifiedModelAndDepth) {
  const Rig& g = rig();
  const std::string dir = test::temp_dir("uvcseq");
  ASSERT_TRUE(write_calibration(dir + "/stereo.yaml", g.truth.calibration()).ok());
  const std::vector<View> views = poses(g.truth.board, 3);
  for (std::size_t i = 0; i < views.size(); ++i) {
    const PairImages p = g.pair(views[i], static_cast<int>(i));
    char name[64];
    std::snprintf(name, sizeof name, "/left_%04zu.png", i);
    cv::imwrite(dir + name, p.left);
    std::snprintf(name, sizeof name, "/right_%04zu.png", i);
    cv::imwrite(dir + name, p.right);
  }
  UvcStereo cam;
  Params p = params_of("      left: " + dir + "/left_%04d.png\n      right: " + dir + "/right_%04d.png\n" +
                       "      calibration: " + dir + "/stereo.yaml\n      rate: free\n      depth: sgbm\n"
                       "      disparities: 128\n" + kMount);
  const Result c = cam.on_configure(p);
  ASSERT_TRUE(c.ok()) << c.message();
  EXPECT_TRUE(cam.joints().empty());
  const StereoModel& m = cam.stereo_model();
  EXPECT_NEAR(m.baseline, cv::norm(g.truth.t), 1e-3);
  EXPECT_EQ(m.intrinsics.width, 640);
  EXPECT_DOUBLE_EQ(m.intrinsics.fx, cam.rectifier().intrinsics().fx);
  ASSERT_TRUE(cam.on_activate().ok());
  StereoFrame f;
  cam.prepare(f);
  for (std::size_t i = 0; i < views.size(); ++i) {
    ASSERT_TRUE(cam.grab(f, 2'000'000'000)) << i;
    EXPECT_EQ(f.sequence, i + 1);
    EXPECT_TRUE(std::isnan(f.head_pan)) << "the host fills in the head";
    ASSERT_TRUE(f.has_points);
  }
  // The last frame: the board's corners on one row in both images, and the
  // per-pixel depth at a corner's neighbourhood near the truth.
  const cv::Mat l(480, 640, CV_8UC3, f.left.data.data()), r(480, 640, CV_8UC3, f.right.data.data());
  std::vector<cv::Point2f> cl, cr;
  ASSERT_TRUE(find_corners(l, g.truth.board, cl));
  ASSERT_TRUE(find_corners(r, g.truth.board, cr));
  for (std::size_t i = 0; i < cl.size(); ++i) EXPECT_LT(std::fabs(cl[i].y - cr[i].y), 0.3) << i;
  const cv::Mat xyz(480, 640, CV_32FC3, f.points.data.data());
  const std::vector<cv::Point3f> corners = board_corners(g.truth.board);
  const View& v = views.back();
  int checked = 0;
  for (std::size_t i = 0; i < cl.size(); i += 7) {
    const cv::Vec3d truth = cam.rectifier().rectification() *
                            (v.r * cv::Vec3d(corners[i].x, corners[i].y, corners[i].z) + v.t);
    // A textured pixel beside the corner (the corner itself is ambiguous).
    const cv::Vec3f got = xyz.at<cv::Vec3f>(cvRound(cl[i].y) + 3, cvRound(cl[i].x) + 3);
    if (!std::isfinite(got[2])) continue;
    EXPECT_NEAR(got[2], truth[2], 0.03 * truth[2]) << i;
    ++checked;
  }
  EXPECT_GE(checked, 4);
  // A sequence that ends is a fault that says so.
  CycleContext ctx;
  bool failed = false;
  for (int k = 0; k < 200 && !failed; ++k) {
    ctx.now_ns = now_ns();
    failed = cam.read(ctx, {}) == ReturnType::error;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_TRUE(failed);
  EXPECT_EQ(cam.fault(), dir + "/left_%04d.png: the sequence ended after 3 frames");
  EXPECT_TRUE(cam.on_deactivate().ok());
  EXPECT_TRUE(cam.on_cleanup().ok());
}

// A source the test drives: frames with the stamps it is given, or none.
struct Script {
  std::mutex m;
  std::condition_variable cv;
  std::vector<std::int64_t> stamps[2];  // queued per side
  bool closed = false;
};

class ScriptedSource final : public FrameSource {
 public:
  ScriptedSource(Script& s, int side, cv::Size size) : s_(s), side_(side), size_(size) {}
  Result open(std::int64_t) override { return Result::success(); }
  bool read(cv::Mat& out, std::int64_t& stamp) override {
    std::unique_lock<std::mutex> lock(s_.m);
    s_.cv.wait(lock, [&] { return s_.closed || !s_.stamps[side_].empty(); });
    if (s_.closed) return false;
    stamp = s_.stamps[side_].front();
    s_.stamps[side_].erase(s_.stamps[side_].begin());
    out = cv::Mat(size_, CV_8UC3, cv::Scalar(side_ * 100, 50, 50));
    return true;
  }
  std::string why() const override { return "closed"; }
  void close() override {}
  cv::Size size() const override { return size_; }

 private:
  Script& s_;
  int side_;
  cv::Size size_;
};

struct ScriptedRig {
  Script script;
  std::string dir = test::temp_dir("uvcscript");
  UvcStereo cam{[this](const std::string& name, const UvcConfig& c) -> std::unique_ptr<FrameSource> {
    return std::make_unique<ScriptedSource>(script, name == "R" ? 1 : 0, c.size);
  }};
  Result configure(const std::string& extra) {
    EXPECT_TRUE(write_calibration(dir + "/stereo.yaml", Truth().calibration()).ok());
    Params p = params_of("      left: L\n      right: R\n      calibration: " + dir + "/stereo.yaml\n" + kMount + extra);
    return cam.on_configure(p);
  }
  void push(int side, std::int64_t stamp) {
    {
      const std::lock_guard<std::mutex> lock(script.m);
      script.stamps[side].push_back(stamp);
    }
    script.cv.notify_all();
  }
  ~ScriptedRig() {
    {
      const std::lock_guard<std::mutex> lock(script.m);
      script.closed = true;
    }
    script.cv.notify_all();
    (void)cam.on_deactivate();
    (void)cam.on_cleanup();
  }
};

TEST(UvcStereo, PairsFramesByTimestampAndCountsWhatItDrops) {
  ScriptedRig g;
  ASSERT_TRUE(g.configure("      max_skew_ms: 5\n").ok());
  ASSERT_TRUE(g.cam.on_activate().ok());
  StereoFrame f;
  g.cam.prepare(f);
  const std::int64_t ms = 1'000'000, t0 = now_ns();
  g.push(0, t0);
  g.push(1, t0 + 2 * ms);  // within 5 ms: a pair
  ASSERT_TRUE(g.cam.grab(f, 2'000'000'000));
  EXPECT_EQ(f.stamp_ns, t0 + 1 * ms) << "the pair's time is its frames' mean";
  EXPECT_EQ(g.cam.dropped(), 0u);
  // The right frame of 33 ms never came: the left one cannot pair with the
  // right one of 66 ms and is dropped; the next left one pairs.
  bool got = false;
  std::thread eye([&] { got = g.cam.grab(f, 2'000'000'000); });
  g.push(0, t0 + 33 * ms);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  g.push(1, t0 + 66 * ms);
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  g.push(0, t0 + 67 * ms);
  eye.join();
  ASSERT_TRUE(got);
  EXPECT_EQ(f.stamp_ns, t0 + 66 * ms + ms / 2);
  EXPECT_EQ(g.cam.dropped(), 1u) << "the left frame at 33 ms had no partner";
  EXPECT_EQ(g.cam.pairs(), 2u);
  EXPECT_FALSE(g.cam.grab(f, 50'000'000)) << "nothing new: no frame";
}

TEST(UvcStereo, ACameraThatStopsDeliveringFailsTheComponentNamingIt) {
  ScriptedRig g;
  ASSERT_TRUE(g.configure("      stall_s: 0.2\n      fps: 20\n").ok());
  ASSERT_TRUE(g.cam.on_activate().ok());
  CycleContext ctx;
  ctx.now_ns = now_ns();
  EXPECT_EQ(g.cam.read(ctx, {}), ReturnType::ok);
  // Only the left camera delivers.
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  ReturnType rc = ReturnType::ok;
  while (rc == ReturnType::ok && std::chrono::steady_clock::now() < until) {
    g.push(0, now_ns());
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ctx.now_ns = now_ns();
    rc = g.cam.read(ctx, {});
  }
  ASSERT_EQ(rc, ReturnType::error);
  EXPECT_EQ(g.cam.fault(), "right camera R: no frame for 0.2 s (stall_s)");
}

TEST(UvcStereo, ConfigurationErrorsNameTheKey) {
  UvcStereo cam;
  const std::string dir = test::temp_dir("uvcbad");
  Params p = params_of("      left: " + dir + "/l_%s.png\n      layout: triple\n      depth: laser\n      fps: 10\n"
                       "      stall_s: 0.1\n");
  const Result r = cam.on_configure(p);
  ASSERT_FALSE(r.ok());
  const std::string m = r.message();
  EXPECT_NE(m.find("robot.yaml:6: components.eyes.params.left: '" + dir +
                   "/l_%s.png': the only conversion allowed is one %d (or %04d)"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("components.eyes.params.layout: 'triple' is not one of pair, side_by_side"), std::string::npos) << m;
  EXPECT_NE(m.find("components.eyes.params.right: missing"), std::string::npos) << m;
  EXPECT_NE(m.find("components.eyes.params.depth: 'laser' is not one of none, bm, sgbm"), std::string::npos) << m;
  EXPECT_NE(m.find("components.eyes.params.calibration: missing"), std::string::npos) << m;
  EXPECT_NE(m.find("components.eyes.params.stall_s: must be at least two frame periods"), std::string::npos) << m;

  // A calibration for another size, and none with no mount.
  ASSERT_TRUE(write_calibration(dir + "/stereo.yaml", Truth().calibration()).ok());
  Params q = params_of("      left: /dev/video0\n      right: /dev/video1\n      width: 1280\n      height: 720\n"
                       "      calibration: " + dir + "/stereo.yaml\n" + kMount);
  EXPECT_EQ(cam.on_configure(q).message(),
            "calibration: " + dir + "/stereo.yaml is for 640x480 images, the camera is set to 1280x720");
  Params n = params_of("      left: /dev/video0\n      right: /dev/video1\n      calibration: " + dir + "/stereo.yaml\n");
  EXPECT_NE(cam.on_configure(n).message().find("has no head mount"), std::string::npos);
}

TEST(UvcStereo, AMissingDeviceIsAnErrorNamingIt) {
  UvcStereo cam;
  const std::string dir = test::temp_dir("uvcmissing");
  ASSERT_TRUE(write_calibration(dir + "/stereo.yaml", Truth().calibration()).ok());
  Params p = params_of("      left: /dev/handeye-no-such-camera\n      right: /dev/null\n      calibration: " + dir +
                       "/stereo.yaml\n" + kMount);
  ASSERT_TRUE(cam.on_configure(p).ok());
  const Result r = cam.on_activate();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.message(), "left: /dev/handeye-no-such-camera: No such file or directory (is the camera plugged in?)");
  EXPECT_TRUE(cam.on_cleanup().ok());
}

}  // namespace
}  // namespace handeye::camera
