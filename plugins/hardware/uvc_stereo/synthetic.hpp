// Synthetic views of a chessboard through a known camera (intrinsics and
// lens distortion): what the calibration tests, the camera plugin's tests
// and the camera bench feed the code instead of a real camera, so that what
// they recover can be compared with the truth.
//
// The board lies in its own z = 0 plane; inner corner (i, j) is at
// (i * square, j * square). A view is rendered exactly in two steps: the
// board texture through the pinhole (a homography, warpPerspective) onto a
// padded ideal image, then the lens distortion by a remap whose map (each
// distorted pixel's ideal position, from undistortPoints) is built once per
// camera.
//
// Thread contract: a SyntheticCamera is immutable after construction.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "calibration.hpp"

namespace handeye::camera {

struct Board {
  int cols = 9;          ///< inner corners along x (OpenCV's pattern width)
  int rows = 6;          ///< inner corners along y
  double square = 0.03;  ///< m
};

/// The inner corners in the board frame, row by row (OpenCV's order).
std::vector<cv::Point3f> board_corners(const Board& b);

class SyntheticCamera {
 public:
  SyntheticCamera(const cv::Matx33d& k, const cv::Mat& distortion, cv::Size size);

  /// The board seen with the board frame at `r`, `t` in the camera frame
  /// (p_camera = r * p_board + t): a BGR image, grey around the board.
  cv::Mat view(const Board& b, const cv::Matx33d& r, const cv::Vec3d& t) const;
  /// Where the inner corners land (distorted pixels), for checks.
  std::vector<cv::Point2f> corners(const Board& b, const cv::Matx33d& r, const cv::Vec3d& t) const;

  const cv::Matx33d& k() const noexcept { return k_; }
  const cv::Mat& distortion() const noexcept { return d_; }
  cv::Size size() const noexcept { return size_; }

 private:
  cv::Matx33d k_;
  cv::Mat d_;
  cv::Size size_;
  int pad_ = 0;
  cv::Mat map_x_, map_y_;  // distorted pixel -> padded ideal pixel
};

/// A board pose in the left camera's frame: p_camera = r * p_board + t.
struct BoardPose {
  cv::Matx33d r;
  cv::Vec3d t;
};

/// `n` board poses that a pair `baseline` apart (the right camera along +x)
/// both see whole: tilted up to about 25 degrees, 0.55 to 0.9 m away,
/// spread over the view.
std::vector<BoardPose> board_poses(const Board& b, int n, double baseline);

/// A view of a fixed board from the head: the head's joints and the raw
/// left image.
struct SyntheticHeadView {
  double pan = 0, tilt = 0;
  cv::Mat image;
};

/// The raw left camera mounted on the head as the sim mounts it (optical z
/// along the head's x, 3 cm ahead, 5 cm left, 4 cm up of the axes'
/// crossing), a 4x4 pose in the tilted head frame.
cv::Matx44d example_mount();

/// Views of `b` fixed 0.6 m ahead and 0.3 m below the head's base, facing
/// it, through `left` mounted at `mount`, from a 3 x 3 grid of head poses
/// (pan -0.15..0.15, tilt 0.35..0.55 rad).
std::vector<SyntheticHeadView> head_views(const SyntheticCamera& left, const Board& b, const cv::Matx44d& mount);

/// A pair like a cheap UVC rig: 640 x 480, different lenses with barrel
/// distortion, a 10 cm baseline, the right camera slightly turned.
StereoCalibration example_pair();

}  // namespace handeye::camera
