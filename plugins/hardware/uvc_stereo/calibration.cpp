#include "calibration.hpp"

#include <cmath>
#include <opencv2/core/persistence.hpp>

#include "handeye/files.hpp"

namespace handeye::camera {

namespace {

bool is_matrix(const cv::Mat& m, int rows, int cols) {
  return m.type() == CV_64F && m.rows == rows && m.cols == cols;
}

Result check_k(const cv::Mat& k, const std::string& name, cv::Size size) {
  if (!is_matrix(k, 3, 3)) return Result::failure(name + ": expected a 3x3 matrix of reals");
  const double fx = k.at<double>(0, 0), fy = k.at<double>(1, 1);
  const double cx = k.at<double>(0, 2), cy = k.at<double>(1, 2);
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    return Result::failure(name + ": focal lengths must be positive, got fx " + std::to_string(fx) +
                           ", fy " + std::to_string(fy));
  }
  if (!(cx > 0 && cx < size.width && cy > 0 && cy < size.height)) {
    return Result::failure(name + ": the principal point (" + std::to_string(cx) + ", " +
                           std::to_string(cy) + ") is outside the " + std::to_string(size.width) +
                           "x" + std::to_string(size.height) + " image");
  }
  return Result::success();
}

Result check_d(const cv::Mat& d, const std::string& name) {
  const bool shape = d.type() == CV_64F && (d.rows == 1 || d.cols == 1) &&
                     (d.total() == 4 || d.total() == 5 || d.total() == 8 || d.total() == 12 ||
                      d.total() == 14);
  if (!shape) return Result::failure(name + ": expected 4, 5, 8, 12 or 14 distortion coefficients");
  for (std::size_t i = 0; i < d.total(); ++i) {
    if (!std::isfinite(d.at<double>(static_cast<int>(i)))) {
      return Result::failure(name + ": coefficient " + std::to_string(i) + " is not finite");
    }
  }
  return Result::success();
}

Result check_rotation(const cv::Mat& r, const std::string& name) {
  if (!is_matrix(r, 3, 3)) return Result::failure(name + ": expected a 3x3 matrix of reals");
  const double off = cv::norm(r * r.t() - cv::Mat::eye(3, 3, CV_64F));
  if (!(off < 1e-4) || !(cv::determinant(r) > 0)) {
    return Result::failure(name + ": not a rotation (R R' - I has norm " + std::to_string(off) + ")");
  }
  return Result::success();
}

cv::Mat to_mat(const Pose& p) {
  cv::Mat m = cv::Mat::eye(4, 4, CV_64F);
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m.at<double>(r, c) = p.rotation[r * 3 + c];
    m.at<double>(r, 3) = p.translation[r];
  }
  return m;
}

Result to_pose(const cv::Mat& m, const std::string& name, Pose& out) {
  if (!is_matrix(m, 4, 4)) return Result::failure(name + ": expected a 4x4 matrix of reals");
  if (Result r = check_rotation(m(cv::Rect(0, 0, 3, 3)).clone(), name); !r) return r;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.rotation[r * 3 + c] = m.at<double>(r, c);
    out.translation[r] = m.at<double>(r, 3);
    if (!std::isfinite(out.translation[r])) return Result::failure(name + ": translation is not finite");
  }
  return Result::success();
}

}  // namespace

Result validate(const StereoCalibration& c) {
  if (c.image_size.width <= 0 || c.image_size.height <= 0) {
    return Result::failure("image_width, image_height: must be positive");
  }
  if (Result r = check_k(c.left_k, "left_camera_matrix", c.image_size); !r) return r;
  if (Result r = check_k(c.right_k, "right_camera_matrix", c.image_size); !r) return r;
  if (Result r = check_d(c.left_d, "left_distortion"); !r) return r;
  if (Result r = check_d(c.right_d, "right_distortion"); !r) return r;
  if (Result r = check_rotation(c.rotation, "rotation"); !r) return r;
  if (!is_matrix(c.translation, 3, 1)) return Result::failure("translation: expected a 3x1 matrix of reals");
  const double b = cv::norm(c.translation);
  if (!(b > 1e-4) || !std::isfinite(b)) {
    return Result::failure("translation: the baseline must be over 0.1 mm, got " + std::to_string(b) + " m");
  }
  return Result::success();
}

Result read_calibration(const std::string& path, StereoCalibration& out) {
  std::string text;
  if (Result r = read_file(path, text); !r) return r;
  StereoCalibration c;
  try {
    cv::FileStorage fs(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
    if (!fs.isOpened()) return Result::failure(path + ": not an OpenCV YAML file");
    for (const char* key : {"image_width", "image_height", "left_camera_matrix", "left_distortion",
                            "right_camera_matrix", "right_distortion", "rotation", "translation"}) {
      if (fs[key].empty()) return Result::failure(path + ": " + key + ": missing");
    }
    c.image_size.width = static_cast<int>(fs["image_width"]);
    c.image_size.height = static_cast<int>(fs["image_height"]);
    fs["left_camera_matrix"] >> c.left_k;
    fs["left_distortion"] >> c.left_d;
    fs["right_camera_matrix"] >> c.right_k;
    fs["right_distortion"] >> c.right_d;
    fs["rotation"] >> c.rotation;
    fs["translation"] >> c.translation;
    if (!fs["rms_px"].empty()) c.rms_px = static_cast<double>(fs["rms_px"]);
    if (!fs["pairs"].empty()) c.pairs = static_cast<int>(fs["pairs"]);
    const bool base = !fs["head_base_in_root"].empty(), left = !fs["left_in_head"].empty();
    if (base != left) {
      return Result::failure(path + ": " + (base ? "left_in_head" : "head_base_in_root") +
                             ": missing (the mount needs both)");
    }
    if (base) {
      cv::Mat b, l;
      fs["head_base_in_root"] >> b;
      fs["left_in_head"] >> l;
      if (Result r = to_pose(b, "head_base_in_root", c.head_base_in_root); !r) {
        return Result::failure(path + ": " + r.message());
      }
      if (Result r = to_pose(l, "left_in_head", c.left_in_head); !r) {
        return Result::failure(path + ": " + r.message());
      }
      c.has_mount = true;
      if (!fs["mount_rms_px"].empty()) c.mount_rms_px = static_cast<double>(fs["mount_rms_px"]);
    }
  } catch (const cv::Exception& e) {
    return Result::failure(path + ": not a calibration file: " + e.err);
  }
  if (Result r = validate(c); !r) return Result::failure(path + ": " + r.message());
  out = c;
  return Result::success();
}

Result write_calibration(const std::string& path, const StereoCalibration& c) {
  if (Result r = validate(c); !r) return Result::failure(path + ": not written: " + r.message());
  std::string text;
  try {
    cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs.writeComment(" handeye stereo calibration (handeye-calibrate); p_right = R p_left + T, metres");
    fs << "image_width" << c.image_size.width << "image_height" << c.image_size.height;
    fs << "left_camera_matrix" << c.left_k << "left_distortion" << c.left_d;
    fs << "right_camera_matrix" << c.right_k << "right_distortion" << c.right_d;
    fs << "rotation" << c.rotation << "translation" << c.translation;
    fs << "rms_px" << c.rms_px << "pairs" << c.pairs;
    if (c.has_mount) {
      fs.writeComment(" the rectified left optical frame's mount on the pan/tilt head");
      fs << "head_base_in_root" << to_mat(c.head_base_in_root) << "left_in_head" << to_mat(c.left_in_head);
      fs << "mount_rms_px" << c.mount_rms_px;
    }
    text = fs.releaseAndGetString();
  } catch (const cv::Exception& e) {
    return Result::failure(path + ": not written: " + e.err);
  }
  return write_file_atomically(path, text);
}

}  // namespace handeye::camera
