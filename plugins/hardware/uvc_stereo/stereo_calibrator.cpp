#include "stereo_calibrator.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

namespace handeye::camera {

bool find_corners(const cv::Mat& image, const Board& board, std::vector<cv::Point2f>& corners) {
  cv::Mat gray;
  if (image.channels() == 3) {
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  } else {
    gray = image;
  }
  const cv::Size pattern(board.cols, board.rows);
  if (!cv::findChessboardCorners(gray, pattern, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    return false;
  }
  cv::cornerSubPix(gray, corners, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-3));
  return true;
}

Result calibrate_stereo(const std::vector<PairImages>& pairs, const Board& board, StereoCalibration& out,
                        CalibrationReport& report, const CalibrationOptions& options) {
  const int min_pairs = options.min_pairs;
  report = {};
  if (pairs.empty()) return Result::failure("no image pairs");
  const cv::Size size = pairs.front().left.size();
  const std::string pattern = std::to_string(board.cols) + "x" + std::to_string(board.rows);
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> left_points, right_points;
  const std::vector<cv::Point3f> corners3 = board_corners(board);
  for (const PairImages& p : pairs) {
    const std::string name = p.left_name + " / " + p.right_name;
    if (p.left.empty() || p.right.empty()) {
      report.refused.push_back(name + ": an image is empty or unreadable");
      continue;
    }
    if (p.left.size() != size || p.right.size() != size) {
      return Result::failure(name + ": images of " + std::to_string(p.left.cols) + "x" + std::to_string(p.left.rows) +
                             " and " + std::to_string(p.right.cols) + "x" + std::to_string(p.right.rows) +
                             ", the first pair's are " + std::to_string(size.width) + "x" +
                             std::to_string(size.height));
    }
    std::vector<cv::Point2f> l, r;
    const bool in_left = find_corners(p.left, board, l);
    const bool in_right = find_corners(p.right, board, r);
    if (!in_left || !in_right) {
      report.refused.push_back(name + ": no " + pattern + " board in the " +
                               (!in_left && !in_right ? "left and right images" : !in_left ? "left image" : "right image"));
      continue;
    }
    object.push_back(corners3);
    left_points.push_back(l);
    right_points.push_back(r);
  }
  report.used = static_cast<int>(object.size());
  if (report.used < min_pairs) {
    return Result::failure("only " + std::to_string(report.used) + " of " + std::to_string(pairs.size()) +
                           " pairs show the " + pattern + " board in both images; at least " +
                           std::to_string(min_pairs) + " are needed");
  }
  StereoCalibration c;
  c.image_size = size;
  try {
    std::vector<cv::Mat> rv, tv;
    cv::Mat kl, dl, kr, dr;
    // k3 only when asked for: with boards that do not reach the image's
    // corners it runs away there.
    const int flags = options.k3 ? 0 : cv::CALIB_FIX_K3;
    cv::calibrateCamera(object, left_points, size, kl, dl, rv, tv, flags);
    cv::calibrateCamera(object, right_points, size, kr, dr, rv, tv, flags);
    cv::Mat r, t, e, f;
    c.rms_px = cv::stereoCalibrate(object, left_points, right_points, kl, dl, kr, dr, size, r, t, e, f,
                                   cv::CALIB_USE_INTRINSIC_GUESS | flags,
                                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-7));
    c.left_k = kl;
    c.left_d = dl.reshape(1, 1);
    c.right_k = kr;
    c.right_d = dr.reshape(1, 1);
    c.rotation = r;
    c.translation = t.reshape(1, 3);
  } catch (const cv::Exception& ex) {
    return Result::failure("calibration failed: " + ex.err);
  }
  c.pairs = report.used;
  if (Result v = validate(c); !v) return Result::failure("calibration gave an unusable result: " + v.message());
  out = c;
  return Result::success();
}

}  // namespace handeye::camera
