#include "synthetic.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "handeye/stereo_geometry.hpp"

namespace handeye::camera {

namespace {
constexpr int kTexturePxPerSquare = 64;
constexpr int kSupersample = 3;
}

std::vector<cv::Point3f> board_corners(const Board& b) {
  std::vector<cv::Point3f> out;
  out.reserve(static_cast<std::size_t>(b.cols) * static_cast<std::size_t>(b.rows));
  for (int j = 0; j < b.rows; ++j) {
    for (int i = 0; i < b.cols; ++i) {
      out.emplace_back(static_cast<float>(i * b.square), static_cast<float>(j * b.square), 0.0f);
    }
  }
  return out;
}

SyntheticCamera::SyntheticCamera(const cv::Matx33d& k, const cv::Mat& distortion, cv::Size size)
    : k_(k), d_(distortion.clone()), size_(size) {
  std::vector<cv::Point2f> pixels;
  pixels.reserve(static_cast<std::size_t>(size.area()));
  for (int v = 0; v < size.height; ++v) {
    for (int u = 0; u < size.width; ++u) pixels.emplace_back(static_cast<float>(u), static_cast<float>(v));
  }
  std::vector<cv::Point2f> ideal;
  cv::undistortPoints(pixels, ideal, cv::Mat(k_), d_, cv::noArray(), cv::Mat(k_),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 1e-6));
  // The ideal image is padded to hold every ideal position a distorted
  // pixel maps to (beyond the frame for barrel distortion).
  float over = 0;
  for (const cv::Point2f& p : ideal) {
    over = std::max({over, -p.x, -p.y, p.x - static_cast<float>(size.width), p.y - static_cast<float>(size.height)});
  }
  pad_ = static_cast<int>(std::ceil(over)) + 4;
  map_x_.create(size, CV_32FC1);
  map_y_.create(size, CV_32FC1);
  for (int v = 0; v < size.height; ++v) {
    for (int u = 0; u < size.width; ++u) {
      const cv::Point2f& p = ideal[static_cast<std::size_t>(v) * static_cast<std::size_t>(size.width) + static_cast<std::size_t>(u)];
      map_x_.at<float>(v, u) = p.x + static_cast<float>(pad_);
      map_y_.at<float>(v, u) = p.y + static_cast<float>(pad_);
    }
  }
}

cv::Mat SyntheticCamera::view(const Board& b, const cv::Matx33d& r, const cv::Vec3d& t) const {
  // The texture: a white margin of one square around (cols + 1) x (rows + 1)
  // squares, black where (a + b) is even, so that corner (0, 0) is at
  // texture pixel (2, 2) squares.
  const int q = kTexturePxPerSquare;
  const int tw = (b.cols + 3) * q, th = (b.rows + 3) * q;
  cv::Mat texture(th, tw, CV_8UC3, cv::Scalar(255, 255, 255));
  for (int y = 0; y <= b.rows; ++y) {
    for (int x = 0; x <= b.cols; ++x) {
      if ((x + y) % 2 == 0) {
        cv::rectangle(texture, cv::Rect((x + 1) * q, (y + 1) * q, q, q), cv::Scalar(0, 0, 0), cv::FILLED);
      }
    }
  }
  // Texture pixel centre (x, y) is board point ((x + 0.5) / q - 2, (y + 0.5) / q - 2) squares.
  const double s = b.square;
  const cv::Matx33d a(s / q, 0, s * (0.5 / q - 2), 0, s / q, s * (0.5 / q - 2), 0, 0, 1);
  const cv::Matx33d rt(r(0, 0), r(0, 1), t[0], r(1, 0), r(1, 1), t[1], r(2, 0), r(2, 1), t[2]);
  cv::Matx33d kp = k_;
  kp(0, 2) += pad_;
  kp(1, 2) += pad_;
  // Drawn at kSupersample times the resolution and averaged down, so that
  // edges are area-sampled as a lens and sensor would: pixel centre u of
  // the ideal image is centre k u + (k - 1) / 2 of the fine one.
  const cv::Matx33d fine(kSupersample, 0, 0.5 * (kSupersample - 1), 0, kSupersample, 0.5 * (kSupersample - 1), 0, 0, 1);
  const cv::Matx33d h = fine * kp * rt * a;
  const cv::Size ideal_size(size_.width + 2 * pad_, size_.height + 2 * pad_);
  cv::Mat big, ideal;
  cv::warpPerspective(texture, big, cv::Mat(h), ideal_size * kSupersample, cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                      cv::Scalar(128, 128, 128));
  cv::resize(big, ideal, ideal_size, 0, 0, cv::INTER_AREA);
  cv::Mat out;
  cv::remap(ideal, out, map_x_, map_y_, cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(128, 128, 128));
  return out;
}

std::vector<cv::Point2f> SyntheticCamera::corners(const Board& b, const cv::Matx33d& r,
                                                  const cv::Vec3d& t) const {
  cv::Vec3d rvec;
  cv::Rodrigues(cv::Mat(r), rvec);
  std::vector<cv::Point2f> out;
  cv::projectPoints(board_corners(b), rvec, t, cv::Mat(k_), d_, out);
  return out;
}

std::vector<BoardPose> board_poses(const Board& b, int n, double baseline) {
  std::vector<BoardPose> out;
  const cv::Vec3d centre(0.5 * (b.cols - 1) * b.square, 0.5 * (b.rows - 1) * b.square, 0);
  for (int k = 0; k < n; ++k) {
    const double a = 0.45 * std::sin(1.7 * k + 0.3), c = 0.4 * std::cos(1.3 * k);
    cv::Mat rm;
    cv::Rodrigues(cv::Vec3d(a, c, 0.15 * std::sin(0.9 * k)), rm);
    const cv::Matx33d r(rm);
    const double z = 0.55 + 0.35 * (k % 5) / 4.0;
    // Around the middle between the cameras, nearer the edges when further.
    const double spread = 0.3 * z / 0.9;
    const cv::Vec3d where(0.5 * baseline + spread * std::sin(2.3 * k) * z, spread * std::cos(1.9 * k) * z, z);
    out.push_back({r, where - r * centre});
  }
  return out;
}

StereoCalibration example_pair() {
  StereoCalibration c;
  c.image_size = cv::Size(640, 480);
  c.left_k = (cv::Mat_<double>(3, 3) << 610, 0, 322.5, 0, 606, 238.2, 0, 0, 1);
  c.right_k = (cv::Mat_<double>(3, 3) << 604, 0, 317.1, 0, 601, 243.8, 0, 0, 1);
  c.left_d = (cv::Mat_<double>(1, 5) << -0.21, 0.06, 0.0008, -0.0004, 0.0);
  c.right_d = (cv::Mat_<double>(1, 5) << -0.19, 0.05, -0.0006, 0.0005, 0.0);
  cv::Rodrigues(cv::Vec3d(0.005, 0.02, -0.003), c.rotation);
  c.translation = (cv::Mat_<double>(3, 1) << -0.10, 0.001, 0.0005);
  return c;
}

cv::Matx44d example_mount() {
  return cv::Matx44d(0, 0, 1, 0.03, -1, 0, 0, 0.05, 0, -1, 0, 0.04, 0, 0, 0, 1);
}

std::vector<SyntheticHeadView> head_views(const SyntheticCamera& left, const Board& b, const cv::Matx44d& mount) {
  // The head's kinematics (stereo_geometry.hpp), the base at the origin.
  auto motion = [](double pan, double tilt) {
    const Eigen::Matrix3d m = head_frame(StereoModel{}, pan, tilt).linear();
    return cv::Matx33d(m(0, 0), m(0, 1), m(0, 2), m(1, 0), m(1, 1), m(1, 2), m(2, 0), m(2, 1), m(2, 2));
  };
  const cv::Matx33d mount_r(mount(0, 0), mount(0, 1), mount(0, 2), mount(1, 0), mount(1, 1), mount(1, 2), mount(2, 0),
                            mount(2, 1), mount(2, 2));
  const cv::Vec3d mount_t(mount(0, 3), mount(1, 3), mount(2, 3));
  // The board faces a camera tilted 0.45 rad down, centred on its target.
  const cv::Matx33d board_r = motion(0, 0.45) * mount_r;
  const cv::Vec3d centre(0.5 * (b.cols - 1) * b.square, 0.5 * (b.rows - 1) * b.square, 0);
  const cv::Vec3d board_t = cv::Vec3d(0.6, 0.0, -0.3) - board_r * centre;
  std::vector<SyntheticHeadView> out;
  for (double pan : {-0.15, 0.0, 0.15}) {
    for (double tilt : {0.35, 0.45, 0.55}) {
      // The board in the camera: (G X)^-1 B.
      const cv::Matx33d gr = motion(pan, tilt) * mount_r;
      const cv::Vec3d gt = motion(pan, tilt) * mount_t;
      out.push_back({pan, tilt, left.view(b, gr.t() * board_r, gr.t() * (board_t - gt))});
    }
  }
  return out;
}

}  // namespace handeye::camera
