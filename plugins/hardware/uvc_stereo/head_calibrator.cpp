#include "head_calibrator.hpp"

#include <cmath>
#include <opencv2/calib3d.hpp>

#include "handeye/stereo_geometry.hpp"

#include "stereo_calibrator.hpp"

namespace handeye::camera {

namespace {

cv::Matx44d to44(const cv::Matx33d& r, const cv::Vec3d& t) {
  return cv::Matx44d(r(0, 0), r(0, 1), r(0, 2), t[0], r(1, 0), r(1, 1), r(1, 2), t[1], r(2, 0), r(2, 1), r(2, 2), t[2],
                     0, 0, 0, 1);
}
cv::Matx33d rot(const cv::Matx44d& m) {
  return cv::Matx33d(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2));
}
cv::Vec3d trans(const cv::Matx44d& m) {
  return cv::Vec3d(m(0, 3), m(1, 3), m(2, 3));
}
cv::Matx44d inverse(const cv::Matx44d& m) {
  const cv::Matx33d rt = rot(m).t();
  return to44(rt, -(rt * trans(m)));
}
// The rotation nearest to `m` (SVD).
cv::Matx33d orthonormal(const cv::Matx33d& m) {
  const cv::Mat a(m);
  cv::SVD svd(a);
  cv::Mat r = svd.u * svd.vt;
  if (cv::determinant(r) < 0) r = -r;
  return cv::Matx33d(r);
}

}  // namespace

cv::Matx44d head_motion(double pan, double tilt) {
  // The head's kinematics (stereo_geometry.hpp), the base at the origin.
  const Eigen::Matrix3d m = head_frame(StereoModel{}, pan, tilt).linear();
  return to44(cv::Matx33d(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2)),
              cv::Vec3d(0, 0, 0));
}

Result calibrate_head(const std::vector<HeadView>& views, const Board& board, const Rectifier& rectifier,
                      HeadCalibration& out) {
  out = {};
  const CameraIntrinsics& k = rectifier.intrinsics();
  // OpenCV's pixel centres are at integers: its cx is ours less a half.
  const cv::Matx33d kk(k.fx, 0, k.cx - 0.5, 0, k.fy, k.cy - 0.5, 0, 0, 1);
  const std::vector<cv::Point3f> object = board_corners(board);
  const std::string pattern = std::to_string(board.cols) + "x" + std::to_string(board.rows);
  std::vector<cv::Mat> r_head, t_head, r_board, t_board;
  std::vector<cv::Matx44d> motions, boards;
  std::vector<std::vector<cv::Point2f>> seen;
  for (const HeadView& v : views) {
    if (v.left.empty() || v.left.size() != rectifier.size()) {
      out.refused.push_back(v.name + ": " + (v.left.empty() ? "empty or unreadable" : "not of the calibration's size"));
      continue;
    }
    cv::Mat left(rectifier.size(), CV_8UC3), right(rectifier.size(), CV_8UC3);
    rectifier.rectify(v.left, v.left, left, right);
    std::vector<cv::Point2f> corners;
    if (!find_corners(left, board, corners)) {
      out.refused.push_back(v.name + ": no " + pattern + " board");
      continue;
    }
    cv::Vec3d rv, tv;
    if (!cv::solvePnP(object, corners, cv::Mat(kk), cv::noArray(), rv, tv)) {
      out.refused.push_back(v.name + ": the board's pose cannot be solved");
      continue;
    }
    cv::Mat rm;
    cv::Rodrigues(rv, rm);
    const cv::Matx44d g = head_motion(v.pan, v.tilt);
    r_head.push_back(cv::Mat(rot(g)).clone());
    t_head.push_back(cv::Mat(trans(g)).clone());
    r_board.push_back(rm.clone());
    t_board.push_back(cv::Mat(tv).clone());
    motions.push_back(g);
    boards.push_back(to44(cv::Matx33d(rm), tv));
    seen.push_back(corners);
  }
  out.used = static_cast<int>(motions.size());
  if (out.used < 4) {
    return Result::failure("only " + std::to_string(out.used) + " of " + std::to_string(views.size()) +
                           " views show the " + pattern + " board; at least 4 are needed");
  }
  double pan_lo = 1e9, pan_hi = -1e9, tilt_lo = 1e9, tilt_hi = -1e9;
  for (const HeadView& v : views) {
    pan_lo = std::min(pan_lo, v.pan);
    pan_hi = std::max(pan_hi, v.pan);
    tilt_lo = std::min(tilt_lo, v.tilt);
    tilt_hi = std::max(tilt_hi, v.tilt);
  }
  if (pan_hi - pan_lo < 0.05 || tilt_hi - tilt_lo < 0.05) {
    return Result::failure("the head must turn about both axes between views (pan spans " +
                           std::to_string(pan_hi - pan_lo) + " rad, tilt " + std::to_string(tilt_hi - tilt_lo) +
                           " rad; at least 0.05 each)");
  }
  cv::Mat rx, tx;
  try {
    cv::calibrateHandEye(r_head, t_head, r_board, t_board, rx, tx, cv::CALIB_HAND_EYE_PARK);
  } catch (const cv::Exception& e) {
    return Result::failure("hand-eye calibration failed: " + e.err);
  }
  const cv::Matx44d x = to44(orthonormal(cv::Matx33d(rx)), cv::Vec3d(tx));
  // The board in the base frame: the mean over the views of G X B.
  cv::Matx33d rsum = cv::Matx33d::zeros();
  cv::Vec3d tsum(0, 0, 0);
  for (std::size_t i = 0; i < motions.size(); ++i) {
    const cv::Matx44d p = motions[i] * x * boards[i];
    rsum += rot(p);
    tsum += trans(p);
  }
  const cv::Matx44d board_in_base = to44(orthonormal(rsum), tsum * (1.0 / static_cast<double>(motions.size())));
  double sq = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < motions.size(); ++i) {
    const cv::Matx44d b = inverse(motions[i] * x) * board_in_base;
    cv::Vec3d rv;
    cv::Rodrigues(cv::Mat(rot(b)), rv);
    std::vector<cv::Point2f> proj;
    cv::projectPoints(object, rv, trans(b), cv::Mat(kk), cv::noArray(), proj);
    for (std::size_t j = 0; j < proj.size(); ++j) {
      const cv::Point2f d = proj[j] - seen[i][j];
      sq += d.dot(d);
      ++n;
    }
  }
  out.rms_px = std::sqrt(sq / static_cast<double>(n));
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.left_in_head.rotation[r * 3 + c] = x(r, c);
    out.left_in_head.translation[r] = x(r, 3);
  }
  return Result::success();
}

}  // namespace handeye::camera
