// The hand where it carries nothing salient (reach's `hand: flow`): from the
// hand tracker's outline of the moving arm (HandView: its boundary's
// vertices with their 3-D points) and where the reverse network puts the
// hand. The hand's end is round, of radius `tip_m` (the simulated robot's
// touch sensor, 12 mm): a boundary point x with outward normal n (in the
// image, taken to 3-D across the viewing ray) lies on a round part whose
// centre is x - tip_m n. On the hand's end those centres gather at the
// hand; on the forearm's sides they fall along the forearm's axis. Of the
// centres within radius_m of the prediction, the hand is the end of that
// line where they gather (the forearm's axis runs away from the hand
// towards the elbow).
//
// RT-safe: no allocation (HandView::kMaxOutline vertices at most, on the stack).
#pragma once

#include <Eigen/Dense>
#include <array>
#include <cmath>

#include "handeye/percepts.hpp"
#include "handeye/stereo_geometry.hpp"

namespace handeye::coordination {

/// The hand's centre (gaze space) from the tracker's outline; false when
/// the outline has no vertex within radius_m of `predicted` (the hand is
/// not where the reverse network puts it, or nothing moved).
inline bool flow_hand(const HandView& view, const CameraIntrinsics& k, const Eigen::Vector3d& predicted,
                      double tip_m, double radius_m, Eigen::Vector3d& hand) noexcept {
  const int n = std::min(view.outline, HandView::kMaxOutline);
  if (!view.found || n < 3) return false;
  std::array<Eigen::Vector3d, HandView::kMaxOutline> centre;
  int m = 0;
  // Each piece of the outline: its vertices are together, in order.
  for (int first = 0; first < n;) {
    const float piece = view.vertex[static_cast<std::size_t>(first)][5];
    int end = first + 1;
    while (end < n && view.vertex[static_cast<std::size_t>(end)][5] == piece) ++end;
    const int count = end - first;
    const auto at = [&](int i) -> const std::array<float, 6>& {
      return view.vertex[static_cast<std::size_t>(first + (i % count + count) % count)];
    };
    // The piece's orientation (its signed area), for outward normals.
    double area = 0;
    for (int i = 0; i < count; ++i)
      area += static_cast<double>(at(i)[0]) * at(i + 1)[1] - static_cast<double>(at(i + 1)[0]) * at(i)[1];
    const double outward = area > 0 ? 1.0 : -1.0;
    for (int i = 0; count >= 3 && i < count; ++i) {
      const auto& v = at(i);
      const double tx = at(i + 1)[0] - at(i - 1)[0], ty = at(i + 1)[1] - at(i - 1)[1];
      const double len = std::hypot(tx, ty);
      if (!(len > 0)) continue;
      // The outward normal in the image, and its 3-D direction at the point
      // (across the viewing ray, at the point's depth).
      const double nu = outward * ty / len, nv = -outward * tx / len;
      const Eigen::Vector3d x(v[2], v[3], v[4]);
      if (!(x.z() > 0) || !x.allFinite()) continue;
      const Eigen::Vector3d r = ray(k, v[0] + nu, v[1] + nv), r0 = ray(k, v[0], v[1]);
      const Eigen::Vector3d side = r * (x.z() / r.z()) - r0 * (x.z() / r0.z());
      if (!(side.norm() > 0)) continue;
      const Eigen::Vector3d c = x - tip_m * side.normalized();
      if ((c - predicted).norm() > radius_m) continue;
      centre[static_cast<std::size_t>(m++)] = c;
    }
    first = end;
  }
  if (m == 0) return false;
  // The line the centres lie along (their principal axis), and its ends.
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = 0; i < m; ++i) mean += centre[static_cast<std::size_t>(i)];
  mean /= m;
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (int i = 0; i < m; ++i) {
    const Eigen::Vector3d d = centre[static_cast<std::size_t>(i)] - mean;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  const Eigen::Vector3d axis = eig.eigenvectors().col(2);
  double lo = 1e300, hi = -1e300;
  int ilo = 0, ihi = 0;
  for (int i = 0; i < m; ++i) {
    const double s = (centre[static_cast<std::size_t>(i)] - mean).dot(axis);
    if (s < lo) {
      lo = s;
      ilo = i;
    }
    if (s > hi) {
      hi = s;
      ihi = i;
    }
  }
  // The hand's end: the one where the centres gather (the round end's
  // boundary points all give the hand's centre; the forearm's sides spread
  // theirs along its axis), the one nearer the prediction when as many
  // gather at both.
  const auto gathered = [&](double end, Eigen::Vector3d& sum) {
    int count = 0;
    sum.setZero();
    for (int i = 0; i < m; ++i) {
      if (std::abs((centre[static_cast<std::size_t>(i)] - mean).dot(axis) - end) <= tip_m / 3) {
        sum += centre[static_cast<std::size_t>(i)];
        ++count;
      }
    }
    return count;
  };
  Eigen::Vector3d sum_lo, sum_hi;
  const int n_lo = gathered(lo, sum_lo), n_hi = gathered(hi, sum_hi);
  const bool low = n_lo != n_hi ? n_lo > n_hi
                                : (centre[static_cast<std::size_t>(ilo)] - predicted).norm() <=
                                      (centre[static_cast<std::size_t>(ihi)] - predicted).norm();
  const Eigen::Vector3d sum = low ? sum_lo : sum_hi;
  const int count = low ? n_lo : n_hi;
  hand = sum / count;
  return hand.allFinite();
}

}  // namespace handeye::coordination
