// Detour planning for reach: a joint-space path around the obstacle map's
// estimates (BehaviourHost::obstacles(), capsules), every segment checked
// for the arm's links and hand (ArmModel: two capsules and a sphere) with a
// clearance. Capsules against capsules need no iteration: the distance
// between their core segments, less both radii, is exact (closed form), so
// a check costs the same every time and the RT thread can afford it.
//
// The path is the straight line when that is free; else one via point, the
// cheapest (shortest in joint space) of seeded random samples within the
// joint limits whose two segments are free, searched a few candidates per
// cycle (step()), so that no cycle runs long. A path may start within the
// clearance (where the arm met something) if it leaves it at once: its
// first segment's clearance never shrinks until it is clear.
//
// Thread contract: RT-safe (no allocation, no system call, nothing thrown).
#pragma once

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "coordination.hpp"
#include "handeye/arm_model.hpp"
#include "handeye/obstacles.hpp"

namespace handeye::coordination {

/// The distance between segments p1-q1 and p2-q2 (closed form, after
/// Ericson, Real-Time Collision Detection, 5.1.9).
inline double segment_distance(const Eigen::Vector3d& p1, const Eigen::Vector3d& q1,
                               const Eigen::Vector3d& p2, const Eigen::Vector3d& q2) noexcept {
  const Eigen::Vector3d d1 = q1 - p1, d2 = q2 - p2, r = p1 - p2;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  constexpr double kTiny = 1e-18;
  double s = 0, t = 0;
  if (a <= kTiny && e <= kTiny) return r.norm();
  if (a <= kTiny) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kTiny) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kTiny ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p1 + d1 * s) - (p2 + d2 * t)).norm();
}

/// The arm's least clearance to the estimates at joints q (rad): over its
/// parts (upper arm, forearm, hand) and the estimates, the distance between
/// core segments less both radii; negative: overlapping. Without estimates,
/// a large number.
inline double arm_clearance(const ArmModel& m, const double* q, const ObstacleSet& set) noexcept {
  const ArmPoints p = arm_points(m, q[0], q[1], q[2]);
  double least = 1e9;
  for (int i = 0; i < set.count && i < ObstacleSet::kMax; ++i) {
    const ObstacleSet::Capsule& c = set.items[i];
    const Eigen::Vector3d a(c.a[0], c.a[1], c.a[2]), b(c.b[0], c.b[1], c.b[2]);
    least = std::min({least, segment_distance(p.shoulder, p.elbow, a, b) - m.link_radius - c.radius,
                      segment_distance(p.elbow, p.hand, a, b) - m.link_radius - c.radius,
                      segment_distance(p.hand, p.hand, a, b) - m.hand_radius - c.radius});
  }
  return least;
}

inline double joint_distance(const double* a, const double* b) noexcept {
  double s = 0;
  for (int j = 0; j < kArm; ++j) s += (a[j] - b[j]) * (a[j] - b[j]);
  return std::sqrt(s);
}

/// Half of how far a point of the arm can move between two samples of a
/// line whose joints change by `step` (the sum of their changes) between
/// them: no point is farther than upper_arm + forearm from any axis, so the
/// clearance between samples is at least the samples' less this.
inline double sampling_margin(const ArmModel& m, double step) noexcept {
  return 0.5 * (m.upper_arm + m.forearm) * step;
}

/// The sum of the joints' changes from a to b.
inline double joint_travel(const double* a, const double* b) noexcept {
  double s = 0;
  for (int j = 0; j < kArm; ++j) s += std::abs(a[j] - b[j]);
  return s;
}

namespace detail {

/// The one sampling of a joint-space line, for line_free and
/// line_free_from: samples every `step_rad` (or less) of the largest joint
/// change, both ends included, each asked for `clear` plus the sampling
/// margin. With `may_start_within` and a start inside `clear`, the samples
/// until the first clear one need only never shrink the clearance.
inline bool sampled_line_free(const ArmModel& m, const double* qa, const double* qb, const ObstacleSet& set,
                              double clear, double step_rad, bool may_start_within) noexcept {
  if (set.count == 0) return true;
  double span = 0;
  for (int j = 0; j < kArm; ++j) span = std::max(span, std::abs(qb[j] - qa[j]));
  const int n = std::max(1, static_cast<int>(std::ceil(span / step_rad)));
  const double need = clear + sampling_margin(m, joint_travel(qa, qb) / n);
  double last = arm_clearance(m, qa, set);
  bool escaped = !may_start_within || last >= clear;
  if (escaped && last < need) return false;
  for (int i = 1; i <= n; ++i) {
    const double f = static_cast<double>(i) / n;
    double q[kArm];
    for (int j = 0; j < kArm; ++j) q[j] = qa[j] + f * (qb[j] - qa[j]);
    const double c = arm_clearance(m, q, set);
    if (escaped ? c < need : c < last - 1e-9) return false;
    escaped = escaped || c >= need;
    last = c;
  }
  return escaped;
}

}  // namespace detail

/// Whether the joint-space line qa-qb keeps at least `clear` of clearance
/// everywhere, not only where it is sampled (detail::sampled_line_free).
inline bool line_free(const ArmModel& m, const double* qa, const double* qb, const ObstacleSet& set,
                      double clear, double step_rad) noexcept {
  return detail::sampled_line_free(m, qa, qb, set, clear, step_rad, false);
}

/// line_free for a line that may start within the clearance (the arm
/// where it met something): until it is clear, the clearance must never
/// shrink; from then on it must hold.
inline bool line_free_from(const ArmModel& m, const double* qa, const double* qb, const ObstacleSet& set,
                           double clear, double step_rad) noexcept {
  return detail::sampled_line_free(m, qa, qb, set, clear, step_rad, true);
}

/// What a path's last segment must keep: the clearance, or less when the
/// goal itself has less (less its sampling margin: the samples next to
/// the goal cannot have more than the goal has).
inline double last_clearance(const ArmModel& m, double clearance, double step_rad, double goal_clear) noexcept {
  return std::min(clearance, goal_clear - sampling_margin(m, kArm * step_rad));
}

/// One search for a via point, a few candidates at a time.
class DetourPlanner {
 public:
  struct Options {
    double clearance_m = 0.02;  ///< kept from every estimate on the way
    double step_rad = 0.01;     ///< the segments' sampling
    int candidates = 400;       ///< random via points tried in all
    int per_cycle = 2;          ///< of them in one step()
  };

  /// From q0 to q1 within [lo, hi]; `goal_clear` is the clearance asked of
  /// the last segment (no more than the goal pose itself has).
  void start(const double* q0, const double* q1, const double* lo, const double* hi,
             double goal_clear, std::uint64_t seed) noexcept {
    for (int j = 0; j < kArm; ++j) {
      q0_[j] = q0[j];
      q1_[j] = q1[j];
      lo_[j] = lo[j];
      hi_[j] = hi[j];
    }
    goal_clear_ = goal_clear;
    rng_ = seed != 0 ? seed : 0x9e3779b97f4a7c15ull;
    tried_ = 0;
    best_cost_ = -1;
    done_ = false;
  }
  /// Tries up to options.per_cycle candidates; true once the search is over.
  bool step(const ArmModel& m, const ObstacleSet& set, const Options& o) noexcept {
    if (done_) return true;
    for (int k = 0; k < o.per_cycle && tried_ < o.candidates; ++k, ++tried_) {
      double v[kArm];
      for (int j = 0; j < kArm; ++j) v[j] = lo_[j] + uniform() * (hi_[j] - lo_[j]);
      const double cost = joint_distance(q0_, v) + joint_distance(v, q1_);
      if (best_cost_ >= 0 && cost >= best_cost_) continue;
      if (!line_free_from(m, q0_, v, set, o.clearance_m, o.step_rad)) continue;
      if (!line_free(m, v, q1_, set, last_clearance(m, o.clearance_m, o.step_rad, goal_clear_), o.step_rad)) continue;
      best_cost_ = cost;
      for (int j = 0; j < kArm; ++j) via_[j] = v[j];
    }
    done_ = tried_ >= o.candidates;
    return done_;
  }
  bool found() const noexcept { return best_cost_ >= 0; }
  const double* via() const noexcept { return via_; }
  int tried() const noexcept { return tried_; }

 private:
  double uniform() noexcept {  // xorshift64*, [0, 1)
    rng_ ^= rng_ >> 12;
    rng_ ^= rng_ << 25;
    rng_ ^= rng_ >> 27;
    return static_cast<double>((rng_ * 0x2545f4914f6cdd1dull) >> 11) * 0x1.0p-53;
  }
  double q0_[kArm] = {}, q1_[kArm] = {}, lo_[kArm] = {}, hi_[kArm] = {}, via_[kArm] = {};
  double goal_clear_ = 0, best_cost_ = -1;
  std::uint64_t rng_ = 1;
  int tried_ = 0;
  bool done_ = false;
};

}  // namespace handeye::coordination
