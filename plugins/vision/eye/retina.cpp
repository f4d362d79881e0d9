#include "retina.hpp"

#include <cmath>

#include "handeye/stereo_geometry.hpp"

namespace handeye::vision {

Retina::Retina(const CameraIntrinsics& k, const RetinaConstants& rc)
    : rc_(rc), width_(k.width), height_(k.height), cu_(k.cx), cv_(k.cy) {
  central_ = distance(2) - radius(2);
  for (int j = 1; j <= 12; ++j) {
    for (int i = 2; i <= 3; ++i) {
      RetinaCell& cell = (i == 2 ? inner_ : outer_)[static_cast<std::size_t>(j - 1)];
      cell.beta = j * M_PI / 6.0;
      cell.radius = radius(i);
      rc_.centre(k, i, j, cell.u, cell.v);
    }
  }
}

double Retina::distance(int i) const noexcept {
  return rc_.distance(i, width_);
}

double Retina::radius(int i) const noexcept {
  return rc_.radius(i, width_);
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

void Retina::build_saccade_map(const StereoModel& m, double pan0, double tilt0, double depth) {
  for (auto* ring : {&inner_, &outer_}) {
    for (RetinaCell& c : *ring) {
      if (!foveate(m, pan0, tilt0, c.u, c.v, depth, c.pan, c.tilt)) c.pan = c.tilt = 0;
    }
  }
}

SaccadeMap Retina::saccade_map() const noexcept {
  SaccadeMap m;
  m.width = width_;
  m.height = height_;
  for (std::size_t j = 0; j < 12; ++j) {
    m.inner_pan[j] = inner_[j].pan;
    m.inner_tilt[j] = inner_[j].tilt;
    m.outer_pan[j] = outer_[j].pan;
    m.outer_tilt[j] = outer_[j].tilt;
  }
  return m;
}

bool Retina::use_saccade_map(const SaccadeMap& m) noexcept {
  if (m.width != width_ || m.height != height_ || !m.plausible()) return false;
  for (std::size_t j = 0; j < 12; ++j) {
    inner_[j].pan = m.inner_pan[j];
    inner_[j].tilt = m.inner_tilt[j];
    outer_[j].pan = m.outer_pan[j];
    outer_[j].tilt = m.outer_tilt[j];
  }
  return true;
}

}  // namespace handeye::vision
