// Learning the saccade map (paper A III.B step 3: innate, or learned by the
// robot) from views of one still point: the head fixates it, then moves by
// known steps, and the eye reports where the point appears in each view.
//
// The views are explained by one geometry: the head kinematics and the
// camera model, with the left camera's mount turned by an unknown rotation
// (what a hand-measured mount gets wrong most), and the point near where
// the fixation saw it (its distance and 3-D position in the left optical
// frame do not depend on the mount: the stereo pair's intrinsics and
// baseline give them). The point's direction is fitted too, so that the
// fixation's head reading is one view among the others rather than an
// anchor (an encoder's unit is 0.35 degrees). Gauss-Newton on the views'
// pixel residuals finds the rotation and the direction; the map is
// then every retina cell's saccade for that geometry at the fixation's head
// pose and the point's distance. Cells the head cannot bring the point to
// (the sim's head tilts through 16.5 degrees, the outer ring needs about 29)
// get their saccade from the same fitted geometry.
//
// Thread contract: fixed-size and RT-safe (no allocation); one step per
// call so that the RT thread spreads the work over cycles.
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cmath>

#include "handeye/devices.hpp"
#include "handeye/saccades.hpp"
#include "handeye/stereo_geometry.hpp"

namespace handeye::coordination {

/// Where the point appeared (continuous pixels) with the head at (pan, tilt).
struct SaccadeView {
  double pan = 0, tilt = 0;
  double u = 0, v = 0;
};

class MountFit {
 public:
  static constexpr int kMaxViews = 40;

  /// A new fit: the point at `point` (left optical frame, m) with the head at
  /// (pan0, tilt0), for a model whose mount may be off.
  void start(const StereoModel& m, double pan0, double tilt0, const Eigen::Vector3d& point) noexcept {
    model_ = m;
    pan0_ = pan0;
    tilt0_ = tilt0;
    point_ = point;
    n_ = 0;
    x_.setZero();
    steps_ = 0;
  }
  /// False when it has all the views it can hold.
  bool add(const SaccadeView& v) noexcept {
    if (n_ >= kMaxViews) return false;
    views_[static_cast<std::size_t>(n_++)] = v;
    return true;
  }
  int views() const noexcept { return n_; }
  int steps() const noexcept { return steps_; }

  /// One Gauss-Newton step. True while it still moves (a step above 1e-10
  /// rad); false when converged, or when it cannot move (too few views, or
  /// the views say nothing about one axis).
  bool step() noexcept {
    if (n_ < 4) return false;
    Residuals r0{}, rp{}, rm{};
    if (!residuals(x_, r0)) return false;
    Eigen::Matrix<double, 2 * kMaxViews, kParams> jac;
    jac.setZero();
    const double h = 1e-6;
    for (int c = 0; c < kParams; ++c) {
      Params d = Params::Zero();
      d(c) = h;
      if (!residuals(x_ + d, rp) || !residuals(x_ - d, rm)) return false;
      for (int i = 0; i < 2 * n_; ++i) {
        jac(i, c) = (rp[static_cast<std::size_t>(i)] - rm[static_cast<std::size_t>(i)]) / (2 * h);
      }
    }
    Eigen::Matrix<double, kParams, kParams> jtj = Eigen::Matrix<double, kParams, kParams>::Zero();
    Params jtr = Params::Zero();
    for (int i = 0; i < 2 * n_; ++i) {
      const Params row = jac.row(i).transpose();
      jtj += row * row.transpose();
      jtr += row * r0[static_cast<std::size_t>(i)];
    }
    // A little damping keeps a direction the views barely see from running off.
    jtj += 1e-9 * (jtj.trace() + 1.0) * Eigen::Matrix<double, kParams, kParams>::Identity();
    const Params delta = jtj.ldlt().solve(-jtr);
    if (!delta.allFinite()) return false;
    x_ += delta;
    ++steps_;
    return delta.norm() > 1e-10;
  }

  /// The rotation found so far (rad, left optical frame).
  Eigen::Vector3d rotation() const noexcept { return x_.head<3>(); }
  /// The views' RMS residual (px) for the rotation found so far; infinite
  /// when a view would be behind the camera.
  double rms_px() const noexcept {
    Residuals r{};
    if (n_ == 0 || !residuals(x_, r)) return INFINITY;
    double s = 0;
    for (int i = 0; i < 2 * n_; ++i) s += r[static_cast<std::size_t>(i)] * r[static_cast<std::size_t>(i)];
    return std::sqrt(s / n_);
  }
  /// The model as learned.
  StereoModel model() const noexcept { return turned(model_, rotation()); }
  double pan0() const noexcept { return pan0_; }
  double tilt0() const noexcept { return tilt0_; }
  double depth() const noexcept { return point_.norm(); }

 private:
  // The mount's rotation vector, then the point's direction at the
  // fixation as a shift across the optical axis (rad).
  static constexpr int kParams = 5;
  using Params = Eigen::Matrix<double, kParams, 1>;
  using Residuals = std::array<double, 2 * kMaxViews>;
  bool residuals(const Params& x, Residuals& out) const noexcept {
    const StereoModel m = turned(model_, x.head<3>());
    const double d = point_.norm();
    const Eigen::Vector3d seen = (point_ + d * Eigen::Vector3d(x(3), x(4), 0)).normalized() * d;
    const Eigen::Vector3d root = left_camera_in_root(m, pan0_, tilt0_) * seen;
    for (int i = 0; i < n_; ++i) {
      const SaccadeView& v = views_[static_cast<std::size_t>(i)];
      const Eigen::Vector3d c = left_camera_in_root(m, v.pan, v.tilt).inverse() * root;
      double u = 0, w = 0;
      if (!project(m.intrinsics, c, u, w)) return false;
      out[static_cast<std::size_t>(2 * i)] = u - v.u;
      out[static_cast<std::size_t>(2 * i + 1)] = w - v.v;
    }
    return true;
  }

  StereoModel model_;
  double pan0_ = 0, tilt0_ = 0;
  Eigen::Vector3d point_ = Eigen::Vector3d::Zero();
  std::array<SaccadeView, kMaxViews> views_{};
  int n_ = 0, steps_ = 0;
  Params x_ = Params::Zero();
};

/// One cell's saccade (cell 0..23: inner 1..12, then outer 1..12) for a
/// geometry, about (pan0, tilt0) for a point `depth` metres away; false when
/// the head kinematics cannot foveate it.
inline bool map_cell(const StereoModel& m, double pan0, double tilt0, double depth, int cell,
                     SaccadeMap& out) noexcept {
  const RetinaConstants rc;
  const int ring = cell < SaccadeMap::kCells ? 2 : 3;
  const int j = cell % SaccadeMap::kCells + 1;
  double u = 0, v = 0, pan = 0, tilt = 0;
  rc.centre(m.intrinsics, ring, j, u, v);
  if (!foveate(m, pan0, tilt0, u, v, depth, pan, tilt)) return false;
  (ring == 2 ? out.inner_pan : out.outer_pan)[j - 1] = pan;
  (ring == 2 ? out.inner_tilt : out.outer_tilt)[j - 1] = tilt;
  return true;
}

}  // namespace handeye::coordination
