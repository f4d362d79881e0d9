// The stereo pair's mount on the pan/tilt head (StereoModel::left_in_head)
// from views of a fixed chessboard at several head poses: each view's board
// pose in the rectified left camera (solvePnP on the rectified image) and
// the head's motion from the joint readings (pan about the base's z, tilt
// about the panned y) make the hand-eye problem AX = XB, which OpenCV's
// calibrateHandEye solves (the head is the "gripper", the head's base the
// "base"). The board's pose in the base frame follows, and with it the
// reprojection error of the whole fit.
//
// Thread contract: any non-RT thread.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "handeye/devices.hpp"
#include "rectifier.hpp"
#include "synthetic.hpp"

namespace handeye::camera {

struct HeadView {
  std::string name;   ///< for messages
  double pan = 0;     ///< head joints when the image was taken, rad
  double tilt = 0;
  cv::Mat left;       ///< the raw left image (rectified here)
};

struct HeadCalibration {
  Pose left_in_head;   ///< the rectified left optical frame in the tilted head frame
  double rms_px = 0;   ///< reprojection error of board, head motion and mount together
  int used = 0;
  std::vector<std::string> refused;  ///< views without the whole board
};

/// At least 4 views with the board, from head poses that turn about both
/// axes. A failure says why.
Result calibrate_head(const std::vector<HeadView>& views, const Board& board, const Rectifier& rectifier,
                      HeadCalibration& out);

/// The tilted head frame's pose in the head's base frame: Rz(pan) Ry(tilt).
cv::Matx44d head_motion(double pan, double tilt);

}  // namespace handeye::camera
