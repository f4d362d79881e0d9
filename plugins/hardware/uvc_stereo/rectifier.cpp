#include "rectifier.hpp"

#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace handeye::camera {

Result Rectifier::build(const StereoCalibration& c) {
  if (Result r = validate(c); !r) return r;
  size_ = c.image_size;
  cv::Mat r1, r2, p1, p2, q;
  try {
    // Both images on one row, zero disparity at infinity, only valid pixels
    // (alpha 0: no black borders for the salience to see).
    cv::stereoRectify(c.left_k, c.left_d, c.right_k, c.right_d, size_, c.rotation, c.translation, r1,
                      r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0.0, size_);
    cv::initUndistortRectifyMap(c.left_k, c.left_d, r1, p1, size_, CV_16SC2, map_l1_, map_l2_);
    cv::initUndistortRectifyMap(c.right_k, c.right_d, r2, p2, size_, CV_16SC2, map_r1_, map_r2_);
  } catch (const cv::Exception& e) {
    return Result::failure("rectification: " + e.err);
  }
  intrinsics_.width = size_.width;
  intrinsics_.height = size_.height;
  intrinsics_.fx = p1.at<double>(0, 0);
  intrinsics_.fy = p1.at<double>(1, 1);
  // OpenCV puts pixel u's centre at u; handeye's pixels are continuous
  // (pixel u spans [u, u + 1), devices.hpp), its centre at u + 0.5.
  intrinsics_.cx = p1.at<double>(0, 2) + 0.5;
  intrinsics_.cy = p1.at<double>(1, 2) + 0.5;
  // P2 = [f 0 cx -f b; ...]: the right camera `b` along the left's x.
  baseline_ = -p2.at<double>(0, 3) / p2.at<double>(0, 0);
  r1_ = cv::Matx33d(r1);
  if (!(baseline_ > 0)) {
    return Result::failure("rectification: the right camera is not to the right of the left one "
                           "(rectified baseline " + std::to_string(baseline_) +
                           " m); are left and right swapped?");
  }
  return Result::success();
}

void Rectifier::rectify(const cv::Mat& left_raw, const cv::Mat& right_raw, cv::Mat& left,
                        cv::Mat& right) const {
  cv::remap(left_raw, left, map_l1_, map_l2_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  cv::remap(right_raw, right, map_r1_, map_r2_, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
}

Result DepthMaker::configure(DepthMode mode, const CameraIntrinsics& k, double baseline, cv::Rect roi,
                             int disparities, int block_size) {
  mode_ = mode;
  k_ = k;
  baseline_ = baseline;
  const cv::Rect whole(0, 0, k.width, k.height);
  roi_ = roi.area() > 0 ? (roi & whole) : whole;
  if (mode == DepthMode::none) return Result::success();
  if (roi_.area() == 0) return Result::failure("depth_roi: outside the image");
  if (disparities <= 0 || disparities % 16 != 0) {
    return Result::failure("disparities: must be a positive multiple of 16");
  }
  if (block_size < 3 || block_size % 2 == 0) return Result::failure("block_size: must be odd and at least 3");
  if (mode == DepthMode::bm) {
    matcher_ = cv::StereoBM::create(disparities, block_size);
  } else {
    const int area = block_size * block_size;
    matcher_ = cv::StereoSGBM::create(0, disparities, block_size, 8 * 3 * area, 32 * 3 * area, 1, 63, 10,
                                      100, 2, cv::StereoSGBM::MODE_SGBM);
  }
  gray_l_.create(roi_.size(), CV_8UC1);
  gray_r_.create(roi_.size(), CV_8UC1);
  disparity_.create(roi_.size(), CV_16SC1);
  return Result::success();
}

void DepthMaker::compute(const cv::Mat& left, const cv::Mat& right, Image& points) {
  if (mode_ == DepthMode::none) return;
  cv::cvtColor(left(roi_), gray_l_, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right(roi_), gray_r_, cv::COLOR_BGR2GRAY);
  matcher_->compute(gray_l_, gray_r_, disparity_);
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  cv::Mat xyz(points.height, points.width, CV_32FC3, points.data.data());
  xyz.setTo(cv::Scalar(kNaN, kNaN, kNaN));
  const double fb = k_.fx * baseline_;
  for (int v = 0; v < roi_.height; ++v) {
    const auto* d = disparity_.ptr<std::int16_t>(v);
    auto* out = xyz.ptr<cv::Vec3f>(v + roi_.y) + roi_.x;
    for (int u = 0; u < roi_.width; ++u) {
      if (d[u] <= 0) continue;  // no match (negative) or at infinity
      const double z = fb / (d[u] / 16.0);
      const double x = (u + roi_.x + 0.5 - k_.cx) * z / k_.fx;  // pixel centres
      const double y = (v + roi_.y + 0.5 - k_.cy) * z / k_.fy;
      out[u] = cv::Vec3f(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
    }
  }
}

}  // namespace handeye::camera
