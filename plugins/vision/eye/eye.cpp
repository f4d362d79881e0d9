#include "eye.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "handeye/stereo_geometry.hpp"

namespace handeye::vision {

struct Eye::Matchers {
  cv::Ptr<cv::StereoMatcher> matcher;
  cv::Mat left, right, disparity;  // grey bands and the result (CV_16S, 1/16 px)
};

Eye::Eye(const StereoModel& model, const EyeParams& p)
    : model_(model), p_(p), retina_(model.intrinsics) {
  const CameraIntrinsics& k = model_.intrinsics;
  const int max_disparity = static_cast<int>(std::ceil(k.fx * model_.baseline / p_.min_depth));
  sad_.resize(static_cast<std::size_t>(max_disparity) + 2);
  if (p_.stereo != StereoMethod::sad) {
    matchers_ = std::make_shared<Matchers>();
    const int n = (max_disparity + 15) / 16 * 16;
    if (p_.stereo == StereoMethod::bm) {
      matchers_->matcher = cv::StereoBM::create(n, p_.block_size | 1);
    } else {
      const int b = p_.block_size | 1;
      matchers_->matcher = cv::StereoSGBM::create(0, n, b, 8 * b * b, 32 * b * b);
    }
  }
  retina_.build_saccade_map(model_, p_.map_pan, p_.map_tilt, p_.map_depth);
  for (const SalienceParams& c : p_.colours) {
    salience_.emplace_back(c, model_.intrinsics.width, model_.intrinsics.height);
  }
  const auto side = 2 * static_cast<std::size_t>(p_.window) + 1;
  zs_.resize(std::max<std::size_t>(side * side, 4096));
}

bool Eye::place(const StereoFrame& f, const Blob& b, double z_surface, bool surface_depth,
                Percept& p) noexcept {
  if (!(z_surface > 0) || !std::isfinite(z_surface)) return false;
  const CameraIntrinsics& k = model_.intrinsics;
  const Eigen::Vector3d dir = ray(k, b.u, b.v);
  // The surface point on the centroid's ray at that depth, then half the
  // object's size further along it.
  const Eigen::Vector3d surface = dir * (z_surface / dir.z());
  p.size_m = b.size_px() * z_surface / k.fx;
  const Eigen::Vector3d centre =
      surface_depth ? Eigen::Vector3d(surface + dir * (0.5 * p.size_m)) : surface;
  const Eigen::Vector3d root = left_camera_in_root(model_, f.head_pan, f.head_tilt) * centre;
  for (int i = 0; i < 3; ++i) {
    p.position[i] = centre[i];
    p.position_root[i] = root[i];
  }
  return true;
}

bool Eye::locate(const StereoFrame& f, const Salience& s, const Blob& b, Percept& p) noexcept {
  const int w = s.width(), h = s.height();
  if (!f.has_points || f.points.width != w || f.points.height != h) {
    const double d = disparity(f, s, b);
    // Matching locks onto the blob's outline, which for a round object lies
    // at about its centre's depth: no half-size step.
    return d > 0 && place(f, b, model_.intrinsics.fx * model_.baseline / d, false, p);
  }
  Eigen::Vector3d centre;
  double radius = 0;
  if (p_.fit_spheres && fit_sphere(f, s, b, centre, radius)) {
    const Eigen::Vector3d root = left_camera_in_root(model_, f.head_pan, f.head_tilt) * centre;
    for (int i = 0; i < 3; ++i) {
      p.position[i] = centre[i];
      p.position_root[i] = root[i];
    }
    p.size_m = 2 * radius;
    return true;
  }
  const auto* pts = reinterpret_cast<const float*>(f.points.data.data());
  const int cu = static_cast<int>(std::floor(b.u)), cv = static_cast<int>(std::floor(b.v));
  std::size_t n = 0;
  for (int v = std::max(0, cv - p_.window); v <= std::min(h - 1, cv + p_.window); ++v) {
    for (int u = std::max(0, cu - p_.window); u <= std::min(w - 1, cu + p_.window); ++u) {
      const std::size_t i =
          static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
      if (s.labels()[i] != b.label) continue;
      const float z = pts[3 * i + 2];
      if (std::isfinite(z) && z > 0) zs_[n++] = z;
    }
  }
  if (n == 0) return false;
  std::nth_element(zs_.begin(), zs_.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   zs_.begin() + static_cast<std::ptrdiff_t>(n));
  return place(f, b, zs_[n / 2], true, p);
}

bool Eye::fit_sphere(const StereoFrame& f, const Salience& s, const Blob& b,
                     Eigen::Vector3d& centre, double& radius) const noexcept {
  const int w = s.width();
  const auto* pts = reinterpret_cast<const float*>(f.points.data.data());
  auto each = [&](auto&& fn) {
    for (int v = b.top; v <= b.bottom; ++v) {
      for (int u = b.left; u <= b.right; ++u) {
        const std::size_t i =
            static_cast<std::size_t>(v) * static_cast<std::size_t>(w) + static_cast<std::size_t>(u);
        if (s.labels()[i] != b.label) continue;
        const Eigen::Vector3d q(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
        if (q.allFinite() && q.z() > 0) fn(q);
      }
    }
  };
  // Relative to the points' mean, for conditioning: 2 q.c + k = |q|^2 with
  // k = r^2 - |c|^2, by least squares (4 x 4 normal equations).
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int n = 0;
  each([&](const Eigen::Vector3d& q) {
    mean += q;
    ++n;
  });
  if (n < 30) return false;
  mean /= n;
  Eigen::Matrix4d a = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  each([&](const Eigen::Vector3d& q) {
    const Eigen::Vector3d d = q - mean;
    const Eigen::Vector4d row(2 * d.x(), 2 * d.y(), 2 * d.z(), 1.0);
    a += row * row.transpose();
    rhs += row * d.squaredNorm();
  });
  const Eigen::Vector4d x = a.ldlt().solve(rhs);
  if (!x.allFinite()) return false;
  const Eigen::Vector3d c = x.head<3>();
  const double r2 = x(3) + c.squaredNorm();
  if (!(r2 > 0)) return false;
  const double r = std::sqrt(r2);
  double sq = 0;
  each([&](const Eigen::Vector3d& q) {
    const double e = (q - mean - c).norm() - r;
    sq += e * e;
  });
  if (!(std::sqrt(sq / n) < 0.1 * r) || r > 1.0) return false;
  centre = mean + c;
  radius = r;
  return true;
}

double Eye::disparity(const StereoFrame& f, const Salience& s, const Blob& b) noexcept {
  if (f.right.width != s.width() || f.right.height != s.height()) return 0;
  const int w = s.width();
  const int dmax = static_cast<int>(sad_.size()) - 2;
  const std::uint8_t* lpx = f.left.data.data();
  const std::uint8_t* rpx = f.right.data.data();
  const std::size_t stride = f.left.stride();
  if (p_.stereo == StereoMethod::sad) {
    // The blob's box in the left image against the right image shifted by d
    // (a point at column u in the left is at u - d in the right).
    const int d_hi = std::min(dmax, b.left);
    if (d_hi < 1) return 0;
    for (int d = 0; d <= d_hi; ++d) {
      double cost = 0;
      for (int v = b.top; v <= b.bottom; ++v) {
        const std::uint8_t* l = lpx + static_cast<std::size_t>(v) * stride;
        const std::uint8_t* r = rpx + static_cast<std::size_t>(v) * stride;
        for (int u = b.left; u <= b.right; ++u) {
          for (int c = 0; c < 3; ++c) cost += std::abs(int{l[3 * u + c]} - int{r[3 * (u - d) + c]});
        }
      }
      sad_[static_cast<std::size_t>(d)] = cost;
    }
    int best = 0;
    for (int d = 1; d <= d_hi; ++d) {
      if (sad_[static_cast<std::size_t>(d)] < sad_[static_cast<std::size_t>(best)]) best = d;
    }
    if (best == 0 || best == d_hi) return 0;  // no minimum inside the range
    const double c0 = sad_[static_cast<std::size_t>(best - 1)],
                 c1 = sad_[static_cast<std::size_t>(best)],
                 c2 = sad_[static_cast<std::size_t>(best) + 1];
    const double den = c0 - 2 * c1 + c2;
    return best + (den > 0 ? 0.5 * (c0 - c2) / den : 0.0);
  }
  // StereoBM / SGBM on the rows that hold the blob (and the matcher's
  // block), grey; the blob's median disparity.
  Matchers& m = *matchers_;
  const int pad = p_.block_size;
  const int v0 = std::max(0, b.top - pad), v1 = std::min(s.height(), b.bottom + pad + 1);
  const cv::Mat left(f.left.height, w, CV_8UC3, const_cast<std::uint8_t*>(lpx), stride);
  const cv::Mat right(f.right.height, w, CV_8UC3, const_cast<std::uint8_t*>(rpx), stride);
  cv::cvtColor(left.rowRange(v0, v1), m.left, cv::COLOR_BGR2GRAY);
  cv::cvtColor(right.rowRange(v0, v1), m.right, cv::COLOR_BGR2GRAY);
  m.matcher->compute(m.left, m.right, m.disparity);
  // The disparities on the blob's outline (blob pixels with a neighbour
  // outside it), like the SAD match: the outline's depth, about the centre's.
  const auto& lab = s.labels();
  auto in_blob = [&](int u, int v) {
    return u >= 0 && v >= 0 && u < w && v < s.height() &&
           lab[static_cast<std::size_t>(v) * static_cast<std::size_t>(w) +
               static_cast<std::size_t>(u)] == b.label;
  };
  std::size_t n = 0;
  for (int v = b.top; v <= b.bottom; ++v) {
    const auto* row = m.disparity.ptr<std::int16_t>(v - v0);
    for (int u = b.left; u <= b.right && n < zs_.size(); ++u) {
      if (!in_blob(u, v)) continue;
      if (in_blob(u - 1, v) && in_blob(u + 1, v) && in_blob(u, v - 1) && in_blob(u, v + 1))
        continue;
      if (row[u] > 0) zs_[n++] = static_cast<float>(row[u]) / 16.0f;
    }
  }
  if (n == 0) return 0;
  std::nth_element(zs_.begin(), zs_.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   zs_.begin() + static_cast<std::ptrdiff_t>(n));
  return zs_[n / 2];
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
      Blob& b = blobs_[static_cast<std::size_t>(i)];
      // A round blob's centre is its outline's circle's, where a nearer
      // object or the image's edge hides part of it.
      if (double cu = 0, cv = 0, r = 0; p_.fit_circles && s.fit_circle(b, cu, cv, r)) {
        b.u = cu;
        b.v = cv;
      }
      Percept p;
      p.u = b.u;
      p.v = b.v;
      p.size_px = b.size_px();
      p.clipped = b.left == 0 || b.top == 0 || b.right == s.width() - 1 || b.bottom == s.height() - 1;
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
