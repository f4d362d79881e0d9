// Device interfaces a hardware component may provide besides its joints:
// a touch sensor, a gripper and a stereo camera. A driver for real hardware
// implements the same interfaces, so it replaces the simulator one for one.
// Units are SI; frames are named where they matter.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "handeye/component.hpp"

namespace handeye {

/// A contact sensor at the hand (paper A Fig. 2-B).
struct TouchState {
  bool contact = false;
  bool point_known = false;
  double point[3] = {0, 0, 0};  ///< contact point in the robot root frame, m
  std::int64_t stamp_ns = 0;
};

class TouchSensor {
 public:
  virtual ~TouchSensor() = default;
  /// RT thread, after the component's read() of the same cycle: the contact
  /// as of this cycle. RT-safe.
  virtual TouchState touch() const noexcept = 0;
};

class Gripper {
 public:
  virtual ~Gripper() = default;
  /// RT thread: open (false) or close (true); the device moves on its own.
  virtual void command_gripper(bool close) noexcept = 0;
  /// RT thread: whether it is closed now.
  virtual bool gripper_closed() const noexcept = 0;
};

/// A pinhole camera: intrinsics in pixels, distortion-free (rectified).
struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
};

/// A rigid transform: p_parent = rotation * p_child + translation.
struct Pose {
  double rotation[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  ///< row-major
  double translation[3] = {0, 0, 0};
};

/// The stereo pair on its pan/tilt head: both cameras rectified with the
/// same intrinsics; the right camera sits `baseline` metres along the left
/// camera's +x axis. Head kinematics: the pan joint turns about the z axis of
/// `head_base_in_root`, the tilt joint about the y axis of the panned frame
/// (positive tilt looks down); the left optical frame (x right, y down,
/// z forward) is fixed in the tilted frame by `left_in_head`.
struct StereoModel {
  CameraIntrinsics intrinsics;
  double baseline = 0;
  Pose head_base_in_root;
  Pose left_in_head;
  double frame_period_s = 0.05;  ///< 20 FPS
};

enum class PixelFormat : int { bgr8 = 0, xyz32f = 1 };

/// An owned image with a fixed size: allocated once, written in place.
struct Image {
  int width = 0;
  int height = 0;
  PixelFormat format = PixelFormat::bgr8;
  std::vector<std::uint8_t> data;  ///< row-major, rows packed (stride = width * bytes per pixel)

  static constexpr std::size_t bytes_per_pixel(PixelFormat f) noexcept {
    return f == PixelFormat::bgr8 ? 3 : 12;
  }
  std::size_t stride() const noexcept { return static_cast<std::size_t>(width) * bytes_per_pixel(format); }
  /// Allocates for a size and format (setup only).
  void allocate(int w, int h, PixelFormat f) {
    width = w;
    height = h;
    format = f;
    data.assign(static_cast<std::size_t>(h) * stride(), 0);
  }
};

/// One capture of the stereo pair. `points` holds, per left-image pixel, the
/// 3-D point in the left optical frame in metres, NaN where the device has no
/// depth; it is empty when the device gives none (then: stereo matching).
struct StereoFrame {
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;     ///< capture time, executive clock (CLOCK_MONOTONIC)
  /// Head joints at capture, rad. A camera that does not read the head
  /// (its own component beside the head's driver) leaves them NaN, and the
  /// host fills in the head's readings at stamp_ns before vision sees it.
  double head_pan = 0;
  double head_tilt = 0;
  Image left, right, points;
  bool has_points = false;
};

class StereoCamera {
 public:
  virtual ~StereoCamera() = default;
  /// The pair's model; valid from on_configure until on_cleanup.
  virtual const StereoModel& stereo_model() const noexcept = 0;
  /// Allocates `frame`'s images for this camera (setup, not RT).
  virtual void prepare(StereoFrame& frame) const = 0;
  /// Vision thread (not RT): waits up to `timeout_ns` for the next frame and
  /// writes it into `frame`, which prepare() sized. Returns false when no
  /// frame came in time (the caller keeps its previous frame).
  virtual bool grab(StereoFrame& frame, std::int64_t timeout_ns) noexcept = 0;
};

}  // namespace handeye
