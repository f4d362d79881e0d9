#include "uvc_camera.hpp"

#include <pthread.h>
#include <time.h>

#include <chrono>
#include <cmath>
#include <limits>

#include "handeye/stereo_geometry.hpp"

namespace handeye::camera {

namespace {

/// A pose from `key.xyz` (m) and `key.rpy` (rad, roll about x, then pitch
/// about y, then yaw about z, all fixed axes); false when neither is given.
bool read_pose(Params& p, const std::string& key, Pose& out) {
  const bool given = p.has(key + ".xyz") || p.has(key + ".rpy");
  const std::vector<double> xyz = p.numbers(key + ".xyz", {0, 0, 0}, -100, 100);
  const std::vector<double> rpy = p.numbers(key + ".rpy", {0, 0, 0}, -10, 10);
  if (xyz.size() != 3) p.fail(key + ".xyz", "expected 3 numbers [x, y, z] in metres");
  if (rpy.size() != 3) p.fail(key + ".rpy", "expected 3 numbers [roll, pitch, yaw] in radians");
  if (xyz.size() != 3 || rpy.size() != 3) return given;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.translation() = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
  t.linear() = (Eigen::AngleAxisd(rpy[2], Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(rpy[1], Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(rpy[0], Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  out = to_pose(t);
  return given;
}

}  // namespace

PairStep pair_step(bool have_left, std::int64_t left_ns, bool have_right, std::int64_t right_ns,
                   std::int64_t max_skew_ns) noexcept {
  if (!have_left || !have_right) return PairStep::wait;
  const std::int64_t skew = left_ns - right_ns;
  if (skew > max_skew_ns) return PairStep::drop_right;
  if (-skew > max_skew_ns) return PairStep::drop_left;
  return PairStep::take;
}

UvcStereo::~UvcStereo() {
  stop_threads();
}

Result UvcStereo::read_config(Params& p, UvcConfig& c, StereoCalibration& cal) const {
  const std::string layout = p.string("layout", "pair");
  if (layout == "side_by_side") {
    c.side_by_side = true;
  } else if (layout != "pair") {
    p.fail("layout", "'" + layout + "' is not one of pair, side_by_side");
  }
  auto source = [&](const char* key, std::string& out) {
    out = p.string(key, "");
    if (out.empty()) {
      p.fail(key, "missing: a V4L2 device (/dev/v4l/by-id/...) or an image sequence (dir/left_%04d.png)");
    } else if (is_sequence(out)) {
      if (Result r = check_pattern(out); !r) p.fail(key, r.message());
    }
  };
  if (c.side_by_side) {
    source("device", c.device);
  } else {
    source("left", c.left);
    source("right", c.right);
  }
  c.size.width = static_cast<int>(p.integer("width", 640, 16, 8192));
  c.size.height = static_cast<int>(p.integer("height", 480, 16, 8192));
  c.fps = p.number("fps", 30, 0.5, 240);
  const std::string format = p.string("format", "MJPG");
  if (format == "YUYV") {
    c.encoding = PixelEncoding::yuyv;
  } else if (format != "MJPG") {
    p.fail("format", "'" + format + "' is not one of MJPG, YUYV");
  }
  c.calibration = p.string("calibration", "");
  if (c.calibration.empty()) {
    p.fail("calibration", "missing: the file handeye-calibrate stereo wrote");
  } else if (Result r = read_calibration(c.calibration, cal); !r) {
    p.fail("calibration", r.message());
  }
  c.max_skew_s = p.number("max_skew_ms", 10, 0, 1000) * 1e-3;
  c.stall_s = p.number("stall_s", 2.0, 0.05, 600);
  if (c.stall_s < 2.0 / c.fps) p.fail("stall_s", "must be at least two frame periods (" + std::to_string(2.0 / c.fps) + " s)");
  c.reconnect_s = p.number("reconnect_s", 0.0, 0.0, 3600);
  const std::string rate = p.string("rate", "native");
  if (rate == "free") {
    c.paced = false;
  } else if (rate != "native") {
    p.fail("rate", "'" + rate + "' is not one of native, free");
  }
  c.loop = p.boolean("loop", false);
  const std::string depth = p.string("depth", "none");
  if (depth == "bm") {
    c.depth = DepthMode::bm;
  } else if (depth == "sgbm") {
    c.depth = DepthMode::sgbm;
  } else if (depth != "none") {
    p.fail("depth", "'" + depth + "' is not one of none, bm, sgbm");
  }
  const std::vector<double> roi = p.numbers("depth_roi", {}, 0, 8192);
  if (!roi.empty() && roi.size() != 4) {
    p.fail("depth_roi", "expected [x, y, width, height] in pixels");
  } else if (roi.size() == 4) {
    c.depth_roi = cv::Rect(static_cast<int>(roi[0]), static_cast<int>(roi[1]), static_cast<int>(roi[2]),
                           static_cast<int>(roi[3]));
  }
  c.disparities = static_cast<int>(p.integer("disparities", 64, 16, 512));
  c.block_size = static_cast<int>(p.integer("block_size", c.depth == DepthMode::sgbm ? 5 : 9, 3, 51));
  const bool base = read_pose(p, "head_base_in_root", c.head_base_in_root);
  const bool left = read_pose(p, "left_in_head", c.left_in_head);
  if (base != left) {
    p.fail(base ? "left_in_head" : "head_base_in_root", "missing: the mount needs both poses");
  }
  c.mount_given = base && left;
  return p.finish();
}

Result UvcStereo::check_params(Params& p) {
  UvcConfig c;
  StereoCalibration cal;
  return read_config(p, c, cal);
}

Result UvcStereo::on_configure(Params& p) {
  UvcConfig c;
  StereoCalibration cal;
  if (Result r = read_config(p, c, cal); !r) return r;
  if (cal.image_size != c.size) {
    return Result::failure("calibration: " + c.calibration + " is for " + std::to_string(cal.image_size.width) +
                           "x" + std::to_string(cal.image_size.height) + " images, the camera is set to " +
                           std::to_string(c.size.width) + "x" + std::to_string(c.size.height));
  }
  if (!cal.has_mount && !c.mount_given) {
    return Result::failure("mount: " + c.calibration +
                           " has no head mount (handeye-calibrate head writes one); give "
                           "head_base_in_root and left_in_head ({xyz, rpy}) in params");
  }
  Rectifier rect;
  if (Result r = rect.build(cal); !r) return Result::failure("calibration: " + c.calibration + ": " + r.message());
  StereoModel m;
  m.intrinsics = rect.intrinsics();
  m.baseline = rect.baseline();
  m.frame_period_s = 1.0 / c.fps;
  if (c.mount_given) {
    // A hand-measured mount is the physical left camera's; the eye sees the
    // rectified one, turned by the rectification: p_raw = R1' p_rect.
    m.head_base_in_root = c.head_base_in_root;
    Eigen::Isometry3d left = to_isometry(c.left_in_head);
    Eigen::Matrix3d r1;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) r1(i, j) = rect.rectification()(i, j);
    }
    left.linear() = left.linear() * r1.transpose();
    m.left_in_head = to_pose(left);
  } else {
    m.head_base_in_root = cal.head_base_in_root;
    m.left_in_head = cal.left_in_head;
  }
  DepthMaker depth;
  if (Result r = depth.configure(c.depth, m.intrinsics, m.baseline, c.depth_roi, c.disparities, c.block_size); !r) {
    return r;
  }
  side_count_ = c.side_by_side ? 1 : 2;
  const cv::Size device_size = c.side_by_side ? cv::Size(2 * c.size.width, c.size.height) : c.size;
  const std::string names[2] = {c.side_by_side ? c.device : c.left, c.right};
  for (int i = 0; i < side_count_; ++i) {
    if (factory_) {
      sides_[i].source = factory_(names[i], c);
    } else if (is_sequence(names[i])) {
      sides_[i].source = make_sequence_source(names[i], c.fps, c.paced, c.loop);
    } else {
      sides_[i].source = make_device_source(names[i], device_size, c.fps, c.encoding);
    }
  }
  config_ = c;
  calibration_ = cal;
  rectifier_ = rect;
  depth_ = depth;
  model_ = m;
  stall_ns_ = static_cast<std::int64_t>(c.stall_s * 1e9);
  return Result::success();
}

Result UvcStereo::on_activate() {
  stop_threads();
  const std::int64_t start = monotonic_ns() + 20'000'000;
  const cv::Size want = config_.side_by_side ? cv::Size(2 * config_.size.width, config_.size.height) : config_.size;
  const char* side_name[2] = {config_.side_by_side ? "device" : "left", "right"};
  for (int i = 0; i < side_count_; ++i) {
    Side& s = sides_[i];
    if (Result r = s.source->open(start); !r) {
      for (int k = 0; k < i; ++k) sides_[k].source->close();
      return Result::failure(std::string(side_name[i]) + ": " + r.message());
    }
    if (s.source->size() != want) {
      for (int k = 0; k <= i; ++k) sides_[k].source->close();
      return Result::failure(std::string(side_name[i]) + ": its images are " + std::to_string(s.source->size().width) +
                             "x" + std::to_string(s.source->size().height) + ", the configuration expects " +
                             std::to_string(want.width) + "x" + std::to_string(want.height));
    }
    s.seq = s.taken = 0;
    s.why.clear();
    s.ended.store(false, std::memory_order_relaxed);
    s.last_ns.store(monotonic_ns(), std::memory_order_relaxed);
  }
  fault_side_.store(-1, std::memory_order_relaxed);
  fault_kind_.store(0, std::memory_order_relaxed);
  running_.store(true, std::memory_order_release);
  for (int i = 0; i < side_count_; ++i) {
    sides_[i].thread = std::thread([this, i] {
      pthread_setname_np(pthread_self(), i == 0 ? "handeye-cam-l" : "handeye-cam-r");
      capture(sides_[i]);
    });
  }
  return Result::success();
}

void UvcStereo::capture(Side& side) {
  cv::Mat frame;
  while (running_.load(std::memory_order_acquire)) {
    if (side.source->paced_by_consumer()) {
      // A free-running sequence: the next frame once the last was taken.
      std::unique_lock<std::mutex> lock(mutex_);
      taken_.wait_for(lock, std::chrono::milliseconds(100), [&] {
        return side.taken == side.seq || !running_.load(std::memory_order_acquire);
      });
      if (side.taken != side.seq) {
        // A frame waits for the consumer: not a stalled camera.
        side.last_ns.store(monotonic_ns(), std::memory_order_release);
        continue;
      }
    }
    std::int64_t stamp = 0;
    if (!side.source->read(frame, stamp)) {
      const std::lock_guard<std::mutex> lock(mutex_);
      side.why = side.source->why();
      side.ended.store(true, std::memory_order_release);
      arrived_.notify_all();
      return;
    }
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      cv::swap(side.latest, frame);  // the old buffer is reused for the next read
      side.stamp_ns = stamp;
      ++side.seq;
    }
    side.last_ns.store(monotonic_ns(), std::memory_order_release);
    arrived_.notify_all();
  }
}

void UvcStereo::stop_threads() {
  running_.store(false, std::memory_order_release);
  taken_.notify_all();
  for (int i = 0; i < 2; ++i) {
    // A blocking device read returns within a frame period, or with an
    // error once the device is closed.
    if (sides_[i].thread.joinable()) sides_[i].thread.join();
  }
}

Result UvcStereo::on_deactivate() {
  stop_threads();
  for (int i = 0; i < side_count_; ++i) {
    if (sides_[i].source) sides_[i].source->close();
  }
  return Result::success();
}

Result UvcStereo::on_cleanup() {
  stop_threads();
  for (Side& s : sides_) {
    s.source.reset();
    s.latest.release();
  }
  raw_[0].release();
  raw_[1].release();
  return Result::success();
}

ReturnType UvcStereo::read(const CycleContext& ctx, std::span<JointState>) noexcept {
  for (int i = 0; i < side_count_; ++i) {
    const Side& s = sides_[i];
    int kind = 0;
    if (s.ended.load(std::memory_order_acquire)) {
      kind = 2;
    } else if (ctx.now_ns - s.last_ns.load(std::memory_order_acquire) > stall_ns_) {
      kind = 1;
    }
    if (kind != 0) {
      fault_side_.store(i, std::memory_order_relaxed);
      fault_kind_.store(kind, std::memory_order_release);
      return ReturnType::error;
    }
  }
  return ReturnType::ok;
}

std::string UvcStereo::fault() const {
  const int kind = fault_kind_.load(std::memory_order_acquire);
  const int i = fault_side_.load(std::memory_order_relaxed);
  if (kind == 0 || i < 0) return {};
  const std::string name =
      config_.side_by_side ? config_.device : (i == 0 ? "left camera " + config_.left : "right camera " + config_.right);
  if (kind == 2) {
    const std::lock_guard<std::mutex> lock(mutex_);
    return sides_[i].why.empty() ? name + ": stopped" : sides_[i].why;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.1f", config_.stall_s);
  return name + ": no frame for " + buf + " s (stall_s)";
}

Hardware::Counters UvcStereo::counters() const noexcept {
  Counters c;
  c.exchanges = pairs_.load(std::memory_order_relaxed);
  c.bad_replies = dropped_.load(std::memory_order_relaxed);
  return c;
}

void UvcStereo::prepare(StereoFrame& frame) const {
  const CameraIntrinsics& k = model_.intrinsics;
  frame.left.allocate(k.width, k.height, PixelFormat::bgr8);
  frame.right.allocate(k.width, k.height, PixelFormat::bgr8);
  if (config_.depth != DepthMode::none) {
    frame.points.allocate(k.width, k.height, PixelFormat::xyz32f);
  } else {
    frame.points = Image{};
  }
  frame.has_points = false;
}

bool UvcStereo::grab(StereoFrame& frame, std::int64_t timeout_ns) noexcept {
  try {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
    std::int64_t stamp = 0;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      const std::int64_t skew = static_cast<std::int64_t>(config_.max_skew_s * 1e9);
      for (;;) {
        Side& l = sides_[0];
        Side& r = sides_[1];
        const bool have_l = l.seq != l.taken;
        const bool have_r = side_count_ == 1 ? have_l : r.seq != r.taken;
        const PairStep step =
            side_count_ == 1 ? (have_l ? PairStep::take : PairStep::wait)
                             : pair_step(have_l, l.stamp_ns, have_r, r.stamp_ns, skew);
        if (step == PairStep::take) break;
        if (step == PairStep::drop_left || step == PairStep::drop_right) {
          Side& old = step == PairStep::drop_left ? l : r;
          old.taken = old.seq;
          dropped_.fetch_add(1, std::memory_order_relaxed);
          taken_.notify_all();
          continue;
        }
        if (arrived_.wait_until(lock, deadline) == std::cv_status::timeout) return false;
        if (!running_.load(std::memory_order_acquire)) return false;
      }
      for (int i = 0; i < side_count_; ++i) {
        cv::swap(raw_[i], sides_[i].latest);
        sides_[i].taken = sides_[i].seq;
      }
      stamp = side_count_ == 1 ? sides_[0].stamp_ns : (sides_[0].stamp_ns + sides_[1].stamp_ns) / 2;
    }
    taken_.notify_all();
    const CameraIntrinsics& k = model_.intrinsics;
    cv::Mat left(k.height, k.width, CV_8UC3, frame.left.data.data());
    cv::Mat right(k.height, k.width, CV_8UC3, frame.right.data.data());
    if (side_count_ == 1) {
      const cv::Mat whole = raw_[0];
      rectifier_.rectify(whole(cv::Rect(0, 0, k.width, k.height)), whole(cv::Rect(k.width, 0, k.width, k.height)),
                         left, right);
    } else {
      rectifier_.rectify(raw_[0], raw_[1], left, right);
    }
    if (config_.depth != DepthMode::none) {
      depth_.compute(left, right, frame.points);
      frame.has_points = true;
    }
    frame.sequence = ++sequence_;
    frame.stamp_ns = stamp;
    // The head's readings at `stamp` are the host's to fill in.
    frame.head_pan = std::numeric_limits<double>::quiet_NaN();
    frame.head_tilt = std::numeric_limits<double>::quiet_NaN();
    pairs_.fetch_add(1, std::memory_order_relaxed);
    return true;
  } catch (const std::exception&) {
    return false;  // a frame lost; a camera that keeps failing stalls
  }
}

}  // namespace handeye::camera
