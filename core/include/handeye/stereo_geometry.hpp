// The stereo head's geometry (StereoModel in devices.hpp) as Eigen
// transforms: where the head and the left camera are for given pan and tilt,
// and the pinhole projection. Shared by the simulator, which draws with it,
// and vision, which inverts it (saccade maps, 3-D positions in the root
// frame).
//
// Head kinematics: pan turns about the head base's z axis, tilt about the
// panned y axis, positive tilt looks down. The left optical frame is fixed
// in the tilted head frame (left_in_head): optical z forward, x right, y
// down. The right camera is `baseline` along the left's optical x.
//
// Thread contract: pure functions, any thread, RT-safe (no allocation).
#pragma once

#include <Eigen/Geometry>

#include "handeye/devices.hpp"

namespace handeye {

inline Eigen::Isometry3d to_isometry(const Pose& p) noexcept {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) t.linear()(r, c) = p.rotation[r * 3 + c];
    t.translation()(r) = p.translation[r];
  }
  return t;
}

inline Pose to_pose(const Eigen::Isometry3d& t) noexcept {
  Pose p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.rotation[r * 3 + c] = t.linear()(r, c);
    p.translation[r] = t.translation()(r);
  }
  return p;
}

/// The tilted head frame in the root frame.
inline Eigen::Isometry3d head_frame(const StereoModel& m, double pan, double tilt) noexcept {
  Eigen::Isometry3d t = to_isometry(m.head_base_in_root);
  t.rotate(Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ()));
  t.rotate(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()));  // +tilt pitches x down
  return t;
}

/// The left camera's optical frame in the root frame.
inline Eigen::Isometry3d left_camera_in_root(const StereoModel& m, double pan,
                                             double tilt) noexcept {
  return head_frame(m, pan, tilt) * to_isometry(m.left_in_head);
}

/// The model with its left camera turned on its mount by rotation vector
/// `r` (rad, in the left optical frame): a mount that is off, or its
/// correction.
inline StereoModel turned(const StereoModel& m, const Eigen::Vector3d& r) noexcept {
  StereoModel t = m;
  Eigen::Isometry3d left = to_isometry(m.left_in_head);
  const double a = r.norm();
  if (a > 0) left.rotate(Eigen::AngleAxisd(a, r / a));
  t.left_in_head = to_pose(left);
  return t;
}

/// Pixel coordinates (continuous: pixel u spans [u, u + 1)) of a point in the
/// left optical frame; false behind the camera.
inline bool project(const CameraIntrinsics& k, const Eigen::Vector3d& p, double& u,
                    double& v) noexcept {
  if (!(p.z() > 1e-9)) return false;
  u = k.fx * p.x() / p.z() + k.cx;
  v = k.fy * p.y() / p.z() + k.cy;
  return true;
}

/// The unit ray through pixel coordinates (u, v), left optical frame.
inline Eigen::Vector3d ray(const CameraIntrinsics& k, double u, double v) noexcept {
  return Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0).normalized();
}

/// The head angles (pan, tilt) that bring the root-frame point `target` to
/// the left image's centre, starting the search from (pan0, tilt0): Newton
/// on the head kinematics. False when it does not converge (the point
/// cannot be fixated).
inline bool fixation(const StereoModel& m, const Eigen::Vector3d& target, double pan0,
                     double tilt0, double& pan, double& tilt) noexcept {
  const CameraIntrinsics& k = m.intrinsics;
  auto residual = [&](double p, double t) {
    const Eigen::Vector3d c = left_camera_in_root(m, p, t).inverse() * target;
    double pu = 0, pv = 0;
    if (!project(k, c, pu, pv)) return Eigen::Vector2d(1e9, 1e9);
    return Eigen::Vector2d(pu - k.cx, pv - k.cy);
  };
  double p = pan0, t = tilt0;
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector2d r = residual(p, t);
    if (r.norm() < 1e-6) break;
    const double h = 1e-6;
    Eigen::Matrix2d jac;
    jac.col(0) = (residual(p + h, t) - residual(p - h, t)) / (2 * h);
    jac.col(1) = (residual(p, t + h) - residual(p, t - h)) / (2 * h);
    const Eigen::Vector2d step = jac.colPivHouseholderQr().solve(r);
    if (!step.allFinite()) return false;
    p -= step.x();
    t -= step.y();
  }
  pan = p;
  tilt = t;
  return residual(p, t).norm() < 1e-3;
}

/// The head displacement (from pan0, tilt0) that brings the point `depth`
/// metres along the ray through (u, v) to the image centre (a saccade):
/// Newton on the head kinematics. False if it does not converge.
inline bool foveate(const StereoModel& m, double pan0, double tilt0, double u, double v,
                    double depth, double& pan, double& tilt) noexcept {
  const Eigen::Vector3d target =
      left_camera_in_root(m, pan0, tilt0) * (ray(m.intrinsics, u, v) * depth);
  double p = 0, t = 0;
  if (!fixation(m, target, pan0, tilt0, p, t)) return false;
  pan = p - pan0;
  tilt = t - tilt0;
  return true;
}

}  // namespace handeye
