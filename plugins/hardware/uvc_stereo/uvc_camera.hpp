// A stereo pair of UVC cameras (two V4L2 devices, or one device that gives
// both images side by side), or image sequences standing in for them, as a
// hardware component with no joints and a StereoCamera.
//
// Threads: one capture thread per source decodes frames and publishes the
// newest, stamped, under a mutex (never the RT thread's). The vision
// thread's grab() matches a pair by timestamp (further apart than
// max_skew_ms: the older is dropped and counted), rectifies it into the
// frame's preallocated images and, with `depth`, computes per-pixel 3-D.
// The RT thread's read() only compares the newest frame's time with
// stall_s and fails the component when a camera stopped delivering; the
// fault names it. Head joints come from the host: frames leave head_pan
// and head_tilt NaN, and the daemon fills in the head's readings at the
// frame's capture time.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "calibration.hpp"
#include "frame_source.hpp"
#include "handeye/devices.hpp"
#include "rectifier.hpp"

namespace handeye::camera {

/// How two cameras' newest frames pair up.
enum class PairStep { wait, take, drop_left, drop_right };
/// Both present and within `max_skew_ns`: take; otherwise drop the older
/// (it can never pair better than with a newer frame of the other side).
PairStep pair_step(bool have_left, std::int64_t left_ns, bool have_right, std::int64_t right_ns,
                   std::int64_t max_skew_ns) noexcept;

struct UvcConfig {
  bool side_by_side = false;
  std::string left, right, device;  // pair: left/right; side_by_side: device
  cv::Size size{640, 480};          // one camera's image
  double fps = 30;
  PixelEncoding encoding = PixelEncoding::mjpg;
  std::string calibration;
  double max_skew_s = 0.010;
  double stall_s = 2.0;
  double reconnect_s = 0;
  bool paced = true;  // rate: native (true) or free
  bool loop = false;
  DepthMode depth = DepthMode::none;
  cv::Rect depth_roi;
  int disparities = 64, block_size = 9;
  bool mount_given = false;  // head_base_in_root / left_in_head in params
  Pose head_base_in_root, left_in_head;
};

class UvcStereo final : public Hardware, public StereoCamera {
 public:
  /// Makes the source for a `left`, `right` or `device` value; the default
  /// opens image sequences and V4L2 devices. Tests give their own.
  using SourceFactory = std::function<std::unique_ptr<FrameSource>(const std::string& name, const UvcConfig&)>;
  explicit UvcStereo(SourceFactory factory = {}) : factory_(std::move(factory)) {}
  ~UvcStereo() override;

  Result check_params(Params& p) override;
  Result on_configure(Params& p) override;
  Result on_activate() override;
  Result on_deactivate() override;
  Result on_cleanup() override;

  std::span<const JointInfo> joints() const noexcept override { return {}; }
  ReturnType read(const CycleContext& ctx, std::span<JointState> state) noexcept override;
  ReturnType write(const CycleContext&, std::span<const double>) noexcept override {
    return ReturnType::ok;
  }
  std::string fault() const override;
  double reconnect_after_s() const noexcept override { return config_.reconnect_s; }
  /// exchanges: pairs delivered; bad_replies: frames dropped for skew.
  Counters counters() const noexcept override;
  StereoCamera* stereo_camera() noexcept override { return this; }

  const StereoModel& stereo_model() const noexcept override { return model_; }
  void prepare(StereoFrame& frame) const override;
  bool grab(StereoFrame& frame, std::int64_t timeout_ns) noexcept override;

  /// Counters, for tests and the bench.
  std::uint64_t pairs() const noexcept { return pairs_.load(std::memory_order_relaxed); }
  std::uint64_t dropped() const noexcept { return dropped_.load(std::memory_order_relaxed); }
  const Rectifier& rectifier() const noexcept { return rectifier_; }

 private:
  struct Side {
    std::unique_ptr<FrameSource> source;
    std::thread thread;
    cv::Mat latest;                 // guarded by mutex_
    std::int64_t stamp_ns = 0;      // guarded
    std::uint64_t seq = 0, taken = 0;  // guarded
    std::atomic<std::int64_t> last_ns{0};  // newest frame's arrival (stall check)
    std::atomic<bool> ended{false};
    std::string why;  // guarded; set when ended
  };
  /// The parameters and the calibration file they name, every error through `p`.
  Result read_config(Params& p, UvcConfig& c, StereoCalibration& cal) const;
  void capture(Side& side);
  void stop_threads();

  SourceFactory factory_;
  UvcConfig config_;
  StereoCalibration calibration_;
  Rectifier rectifier_;
  DepthMaker depth_;
  StereoModel model_;
  Side sides_[2];  // [0] left (or the side-by-side device), [1] right
  int side_count_ = 2;
  mutable std::mutex mutex_;
  std::condition_variable arrived_, taken_;
  std::atomic<bool> running_{false};
  std::int64_t stall_ns_ = 0;
  // The RT read's verdict, for fault() (lifecycle thread): which side, why.
  std::atomic<int> fault_side_{-1};
  std::atomic<int> fault_kind_{0};  // 1 stalled, 2 ended or failed
  std::atomic<std::uint64_t> pairs_{0}, dropped_{0};
  cv::Mat raw_[2];           // the pair being rectified (vision thread)
  std::uint64_t sequence_ = 0;  // vision thread
};

}  // namespace handeye::camera
