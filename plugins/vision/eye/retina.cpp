#include "retina.hpp"

#include <cmath>

#include "handeye/stereo_geometry.hpp"

namespace handeye::vision {

Retina::Retina(const CameraIntrinsics& k, const RetinaConstants& rc)
    : scale_(k.width / rc.paper_width), rc_(rc), cu_(k.cx), cv_(k.cy) {
  central_ = distance(2) - radius(2);
  for (int j = 1; j <= 12; ++j) {
    const double beta = j * M_PI / 6.0;
    for (int i = 2; i <= 3; ++i) {
      RetinaCell& cell = (i == 2 ? inner_ : outer_)[static_cast<std::size_t>(j - 1)];
      cell.beta = beta;
      cell.radius = radius(i);
      cell.u = cu_ + distance(i) * std::cos(beta);
      cell.v = cv_ - distance(i) * std::sin(beta);
    }
  }
}

double Retina::distance(int i) const noexcept {
  return scale_ * rc_.d_o * (std::pow(rc_.mu, i) - 1.0);
}

double Retina::radius(int i) const noexcept {
  return distance(i) * M_PI * rc_.c;
}

Retina::Where Retina::classify(double u, double v) const noexcept {
  const double du = u - cu_, dv = v - cv_;
  if (du * du + dv * dv < central_ * central_) return {RetinaArea::central, -1};
  for (const auto* ring : {&inner_, &outer_}) {
    int best = -1;
    double best_d2 = 0;
    for (int j = 0; j < 12; ++j) {
      const RetinaCell& c = (*ring)[static_cast<std::size_t>(j)];
      const double d2 = (u - c.u) * (u - c.u) + (v - c.v) * (v - c.v);
      if (d2 <= c.radius * c.radius && (best < 0 || d2 < best_d2)) {
        best = j;
        best_d2 = d2;
      }
    }
    if (best >= 0) return {ring == &inner_ ? RetinaArea::inner : RetinaArea::outer, best};
  }
  return {RetinaArea::outside, -1};
}

void Retina::saccade(double u, double v, double& pan, double& tilt) const noexcept {
  pan = tilt = 0;
  const Where w = classify(u, v);
  if (w.area == RetinaArea::central) return;
  int cell = w.cell;
  const auto* ring = w.area == RetinaArea::inner ? &inner_ : &outer_;
  if (w.area == RetinaArea::outside) {
    // The outer cell in the point's direction.
    const double beta = std::atan2(-(v - cv_), u - cu_);
    cell = static_cast<int>(std::lround(beta / (M_PI / 6.0))) - 1;
    cell = ((cell % 12) + 12) % 12;
  }
  pan = (*ring)[static_cast<std::size_t>(cell)].pan;
  tilt = (*ring)[static_cast<std::size_t>(cell)].tilt;
}

bool foveate(const StereoModel& m, double pan0, double tilt0, double u, double v, double depth,
             double& pan, double& tilt) {
  const CameraIntrinsics& k = m.intrinsics;
  const Eigen::Vector3d target = left_camera_in_root(m, pan0, tilt0) * (ray(k, u, v) * depth);
  // Residual: where the target appears, minus the image centre.
  auto residual = [&](double p, double t) {
    const Eigen::Vector3d c = left_camera_in_root(m, pan0 + p, tilt0 + t).inverse() * target;
    double pu = 0, pv = 0;
    if (!project(k, c, pu, pv)) return Eigen::Vector2d(1e9, 1e9);
    return Eigen::Vector2d(pu - k.cx, pv - k.cy);
  };
  double p = 0, t = 0;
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

void Retina::build_saccade_map(const StereoModel& m, double pan0, double tilt0, double depth) {
  for (auto* ring : {&inner_, &outer_}) {
    for (RetinaCell& c : *ring) {
      if (!foveate(m, pan0, tilt0, c.u, c.v, depth, c.pan, c.tilt)) c.pan = c.tilt = 0;
    }
  }
}

}  // namespace handeye::vision
