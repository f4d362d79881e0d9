// Stereo calibration from chessboard image pairs (what handeye-calibrate
// stereo runs): the inner corners in each image (findChessboardCorners,
// refined to sub-pixel), each camera's intrinsics and distortion
// (calibrateCamera), then both together with the right camera's pose
// (stereoCalibrate). Pairs where the board is not found in both images are
// left out, each with the reason.
//
// Thread contract: any non-RT thread.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "calibration.hpp"
#include "synthetic.hpp"

namespace handeye::camera {

struct PairImages {
  std::string left_name, right_name;  ///< for messages
  cv::Mat left, right;                ///< BGR or grey, one camera's size
};

struct CalibrationReport {
  std::vector<std::string> refused;  ///< "left_0003.png / right_0003.png: no 9x6 board in the right image"
  int used = 0;
};

/// The inner corners of `board` in `image`, to sub-pixel accuracy; false
/// when the whole board is not found.
bool find_corners(const cv::Mat& image, const Board& board, std::vector<cv::Point2f>& corners);

struct CalibrationOptions {
  int min_pairs = 5;  ///< with the board in both images
  bool k3 = false;    ///< estimate the third radial coefficient (wide lenses)
};

/// Calibrates from `pairs`. A failure says why (too few usable pairs,
/// images of different sizes); `report` lists every pair left out either
/// way.
Result calibrate_stereo(const std::vector<PairImages>& pairs, const Board& board, StereoCalibration& out,
                        CalibrationReport& report, const CalibrationOptions& options = {});

}  // namespace handeye::camera
