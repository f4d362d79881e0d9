#include "eye.hpp"

#include <algorithm>
#include <cmath>

#include "handeye/stereo_geometry.hpp"

namespace handeye::vision {

Eye::Eye(const StereoModel& model, const EyeParams& p)
    : model_(model), p_(p), retina_(model.intrinsics) {
  retina_.build_saccade_map(model_, p_.map_pan, p_.map_tilt, p_.map_depth);
  for (const SalienceParams& c : p_.colours) {
    salience_.emplace_back(c, model_.intrinsics.width, model_.intrinsics.height);
  }
  const auto side = static_cast<std::size_t>(2 * p_.window + 1);
  zs_.resize(side * side);
}

bool Eye::locate(const StereoFrame& f, const Salience& s, const Blob& b, Percept& p) noexcept {
  if (!f.has_points || f.points.width != s.width() || f.points.height != s.height()) return false;
  const auto* pts = reinterpret_cast<const float*>(f.points.data.data());
  const int w = s.width(), h = s.height();
  const int cu = static_cast<int>(std::floor(b.u)), cv = static_cast<int>(std::floor(b.v));
  std::size_t n = 0;
  for (int v = std::max(0, cv - p_.window); v <= std::min(h - 1, cv + p_.window); ++v) {
    for (int u = std::max(0, cu - p_.window); u <= std::min(w - 1, cu + p_.window); ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      if (s.labels()[i] != b.label) continue;
      const float z = pts[3 * i + 2];
      if (std::isfinite(z) && z > 0) zs_[n++] = z;
    }
  }
  if (n == 0) return false;
  std::nth_element(zs_.begin(), zs_.begin() + static_cast<std::ptrdiff_t>(n / 2), zs_.begin() + static_cast<std::ptrdiff_t>(n));
  const double z_surface = zs_[n / 2];
  const CameraIntrinsics& k = model_.intrinsics;
  const Eigen::Vector3d dir = ray(k, b.u, b.v);
  // The surface point on the centroid's ray at that depth, then half the
  // object's size further along it.
  const Eigen::Vector3d surface = dir * (z_surface / dir.z());
  p.size_m = b.size_px() * z_surface / k.fx;
  const Eigen::Vector3d centre = surface + dir * (0.5 * p.size_m);
  const Eigen::Vector3d root = left_camera_in_root(model_, f.head_pan, f.head_tilt) * centre;
  for (int i = 0; i < 3; ++i) {
    p.position[i] = centre[i];
    p.position_root[i] = root[i];
  }
  return true;
}

void Eye::process(const StereoFrame& frame, PerceptSet& out) noexcept {
  out.sequence = frame.sequence;
  out.stamp_ns = frame.stamp_ns;
  out.head_pan = frame.head_pan;
  out.head_tilt = frame.head_tilt;
  out.count = 0;
  for (std::size_t c = 0; c < salience_.size(); ++c) {
    Salience& s = salience_[c];
    const int found = s.detect(frame.left, blobs_);
    for (int i = 0; i < found && out.count < PerceptSet::kMax; ++i) {
      const Blob& b = blobs_[static_cast<std::size_t>(i)];
      Percept p;
      p.u = b.u;
      p.v = b.v;
      p.size_px = b.size_px();
      p.area_px = b.area;
      p.colour = static_cast<std::int32_t>(c);
      const Retina::Where where = retina_.classify(b.u, b.v);
      p.area = where.area;
      p.cell = where.cell;
      retina_.saccade(b.u, b.v, p.saccade_pan, p.saccade_tilt);
      // Only the central area gives 3-D positions (paper A III.A.2).
      p.has_position = where.area == RetinaArea::central && locate(frame, s, b, p);
      out.items[static_cast<std::size_t>(out.count++)] = p;
    }
  }
  // Largest first across colours.
  std::sort(out.items.begin(), out.items.begin() + out.count,
            [](const Percept& a, const Percept& b) { return a.area_px > b.area_px; });
}

}  // namespace handeye::vision
