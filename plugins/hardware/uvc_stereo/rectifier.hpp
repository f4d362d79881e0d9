// From a calibration to what the eye needs: undistortion and rectification
// maps built once (initUndistortRectifyMap) and applied per frame into
// preallocated images, the rectified pair's model (one set of intrinsics,
// the baseline), and optional per-pixel 3-D from block matching on the
// rectified pair, so that a UVC pair can stand in for a camera that gives
// a 3-D image.
//
// Thread contract: build() and allocate on the lifecycle thread; rectify()
// and depth() on one thread at a time (the vision thread's grab).
#pragma once

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "calibration.hpp"
#include "handeye/devices.hpp"
#include "handeye/result.hpp"

namespace handeye::camera {

class Rectifier {
 public:
  /// Builds the maps and the rectified model for images of the
  /// calibration's size.
  Result build(const StereoCalibration& c);

  /// Raw BGR images of the calibration's size in; rectified BGR images out,
  /// written into `left` and `right`, which must be of that size already.
  void rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat& left, cv::Mat& right) const;

  /// The rectified pair's, in handeye's continuous pixels (devices.hpp).
  const CameraIntrinsics& intrinsics() const noexcept { return intrinsics_; }
  double baseline() const noexcept { return baseline_; }
  /// p_rectified = rectification() * p_raw, for the left camera.
  const cv::Matx33d& rectification() const noexcept { return r1_; }
  cv::Size size() const noexcept { return size_; }

 private:
  cv::Size size_;
  cv::Mat map_l1_, map_l2_, map_r1_, map_r2_;
  CameraIntrinsics intrinsics_;
  double baseline_ = 0;
  cv::Matx33d r1_ = cv::Matx33d::eye();
};

enum class DepthMode { none, bm, sgbm };

/// Per-pixel 3-D from a rectified pair: disparity by block matching (BM or
/// semi-global), then X = (u - cx) Z / fx, Y = (v - cy) Z / fy, Z = fx b / d,
/// in the left optical frame; NaN where there is no match or outside the
/// region.
class DepthMaker {
 public:
  /// `roi` empty: the whole image. `disparities` a multiple of 16.
  Result configure(DepthMode mode, const CameraIntrinsics& k, double baseline, cv::Rect roi,
                   int disparities, int block_size);
  DepthMode mode() const noexcept { return mode_; }
  /// Writes `points` (the frame's xyz32f image, allocated at the full size).
  void compute(const cv::Mat& left, const cv::Mat& right, Image& points);

 private:
  DepthMode mode_ = DepthMode::none;
  CameraIntrinsics k_;
  double baseline_ = 0;
  cv::Rect roi_;
  cv::Ptr<cv::StereoMatcher> matcher_;
  cv::Mat gray_l_, gray_r_, disparity_;
};

}  // namespace handeye::camera
