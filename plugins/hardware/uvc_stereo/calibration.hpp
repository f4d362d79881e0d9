// A stereo pair's calibration: each camera's intrinsics and distortion, the
// right camera's pose relative to the left, and (when calibrated) the pair's
// mount on the pan/tilt head. `handeye-calibrate` writes it; the uvc_stereo
// plugin's `calibration:` reads it. The file is OpenCV FileStorage YAML.
//
// Conventions (OpenCV's, pixel u's centre at u): a camera matrix K = [fx 0 cx; 0 fy cy; 0 0 1] in
// pixels, distortion (k1, k2, p1, p2, k3[, ...]), and p_right = R * p_left + T
// in metres. The mount is given for the rectified left optical frame (what
// the eye sees): `left_in_head` places it in the tilted head frame and
// `head_base_in_root` the head's base in the robot's root frame, with the
// head kinematics of StereoModel (devices.hpp).
//
// Thread contract: any non-RT thread.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "handeye/devices.hpp"
#include "handeye/result.hpp"

namespace handeye::camera {

struct StereoCalibration {
  cv::Size image_size;         ///< of one camera's image, pixels
  cv::Mat left_k, left_d;      ///< CV_64F 3x3, 1xN
  cv::Mat right_k, right_d;
  cv::Mat rotation;            ///< CV_64F 3x3: right from left
  cv::Mat translation;         ///< CV_64F 3x1, m
  double rms_px = 0;           ///< reprojection error of the calibration
  int pairs = 0;               ///< image pairs it came from
  bool has_mount = false;
  Pose head_base_in_root;      ///< valid when has_mount
  Pose left_in_head;           ///< the rectified left optical frame in the tilted head frame
  double mount_rms_px = 0;     ///< the mount's reprojection error (head calibration)
};

/// Reads `path`; a failure names the file and what is wrong in it (a missing
/// or malformed key, a matrix of the wrong size, a rotation that is not one).
Result read_calibration(const std::string& path, StereoCalibration& out);

/// Writes `c` to `path` atomically (the old file stays whole if this fails).
Result write_calibration(const std::string& path, const StereoCalibration& c);

/// Checks sizes and values (positive focal lengths, a proper rotation, a
/// non-zero baseline); the message names the field.
Result validate(const StereoCalibration& c);

}  // namespace handeye::camera
