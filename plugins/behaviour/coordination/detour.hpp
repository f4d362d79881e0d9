// Detour planning for reach: a joint-space path around the obstacle map's
// estimates (BehaviourHost::obstacles(), capsules), every segment checked
// for the arm's links and hand (ArmModel: two capsules and a sphere) with a
// clearance. Capsules against capsules need no iteration: the distance
// between their core segments, less both radii, is exact (closed form), so
// a check costs the same every time and the RT thread can afford it.
//
// From within the clearance (where the arm met something) the path first
// backs the hand straight away from what it met (backoff_pose), when that
// pose is free and the line to it leaves at once. Then it is the straight
// line when that is free; else one via point, the
// cheapest (shortest in joint space) of seeded random samples within the
// joint limits whose two segments are free, searched a few candidates per
// cycle (step()), so that no cycle runs long. A path may start within the
// clearance (where the arm met something) if it leaves it at once: until
// it is clear, its first segment's clearance grows by half the hand's
// travel or more (kEscapeRate: the hand backs away, not along the surface).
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

/// How much clearance a line that starts within it must gain for each
/// metre the hand moves, until it is clear: the hand leaves within 60° of
/// straight away from what it touched. (A hand that slides along the
/// surface it met, which a clearance that merely never shrinks allows,
/// touches it again at once.)
inline constexpr double kEscapeRate = 0.5;

/// The one sampling of a joint-space line, for line_free and
/// line_free_from: samples every `step_rad` (or less) of the largest joint
/// change, both ends included, each asked for `clear` plus the sampling
/// margin. With `may_start_within` and a start inside `clear`, the samples
/// until the first clear one must each gain kEscapeRate of the hand's
/// travel since the one before.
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
  Eigen::Vector3d hand = arm_points(m, qa[0], qa[1], qa[2]).hand;
  for (int i = 1; i <= n; ++i) {
    const double f = static_cast<double>(i) / n;
    double q[kArm];
    for (int j = 0; j < kArm; ++j) q[j] = qa[j] + f * (qb[j] - qa[j]);
    const double c = arm_clearance(m, q, set);
    if (!escaped) {
      const Eigen::Vector3d h = arm_points(m, q[0], q[1], q[2]).hand;
      if (c < last + kEscapeRate * (h - hand).norm() - 1e-9) return false;
      hand = h;
    } else if (c < need) {
      return false;
    }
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
/// where it met something): until it is clear, the clearance must grow by
/// kEscapeRate of the hand's travel; from then on it must hold.
inline bool line_free_from(const ArmModel& m, const double* qa, const double* qb, const ObstacleSet& set,
                           double clear, double step_rad) noexcept {
  return detail::sampled_line_free(m, qa, qb, set, clear, step_rad, true);
}

/// Where the arm backs away to from within the clearance (where it met
/// something): the hand moved away from the nearest estimate's core until
/// it has `clear` from it, by the arm's inverse, into `out`. Straight away
/// first (for the hand's sphere on a surface, the surface's normal); where
/// that pose is beyond the joints' limits or the arm's reach, or a part of
/// the arm there has less than `clear` from an estimate, directions 30° and
/// then 55° off it (eight about it each: within kEscapeRate's 60°). False
/// when none of them gives a pose.
inline bool backoff_pose(const ArmModel& m, const double* q, const ObstacleSet& set, double clear,
                         const double* lo, const double* hi, double* out) noexcept {
  const Eigen::Vector3d hand = arm_points(m, q[0], q[1], q[2]).hand;
  double gap = 0, radius = 0;
  Eigen::Vector3d core = hand;
  bool any = false;
  for (int i = 0; i < set.count && i < ObstacleSet::kMax; ++i) {
    const ObstacleSet::Capsule& c = set.items[i];
    const Eigen::Vector3d a(c.a[0], c.a[1], c.a[2]), b(c.b[0], c.b[1], c.b[2]);
    const Eigen::Vector3d ab = b - a;
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((hand - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const Eigen::Vector3d pt = a + t * ab;
    const double g = (hand - pt).norm() - c.radius;
    if (!any || g < gap) {
      any = true;
      gap = g;
      core = pt;
      radius = c.radius;
    }
  }
  if (!any) return false;
  const Eigen::Vector3d rel = hand - core;
  const double dist = rel.norm();
  const Eigen::Vector3d n = dist > 1e-9 ? Eigen::Vector3d(rel / dist) : Eigen::Vector3d(0, 0, 1);
  // Two directions across n.
  const Eigen::Vector3d e1 =
      (std::abs(n.z()) < 0.9 ? Eigen::Vector3d(0, 0, 1) : Eigen::Vector3d(1, 0, 0)).cross(n).normalized();
  const Eigen::Vector3d e2 = n.cross(e1);
  const double reach = radius + m.hand_radius + clear;  // from the core
  constexpr double kPi = 3.14159265358979323846;
  constexpr double kOff[2] = {30.0 * kPi / 180.0, 55.0 * kPi / 180.0};
  for (int k = 0; k < 17; ++k) {
    Eigen::Vector3d u = n;
    if (k > 0) {
      const double off = kOff[(k - 1) / 8], around = 2.0 * kPi * ((k - 1) % 8) / 8.0;
      u = std::cos(off) * n + std::sin(off) * (std::cos(around) * e1 + std::sin(around) * e2);
    }
    // The hand at hand + t u, reach from the core: |rel + t u| = reach.
    const double b = u.dot(rel), c = rel.squaredNorm() - reach * reach;
    const double t = c < 0 ? -b + std::sqrt(b * b - c) : 0.0;
    if (!arm_inverse(m, hand + t * u, q, out)) continue;
    bool within = true;
    for (int j = 0; j < kArm; ++j) within = within && out[j] >= lo[j] && out[j] <= hi[j];
    // (The hand has clear, to rounding.)
    if (within && arm_clearance(m, out, set) >= clear - 1e-9) return true;
  }
  return false;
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
    tried_ = blocked_first_ = blocked_second_ = 0;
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
      if (!line_free_from(m, q0_, v, set, o.clearance_m, o.step_rad)) {
        ++blocked_first_;
        continue;
      }
      if (!line_free(m, v, q1_, set, last_clearance(m, o.clearance_m, o.step_rad, goal_clear_), o.step_rad)) {
        ++blocked_second_;
        continue;
      }
      best_cost_ = cost;
      for (int j = 0; j < kArm; ++j) via_[j] = v[j];
    }
    done_ = tried_ >= o.candidates;
    return done_;
  }
  bool found() const noexcept { return best_cost_ >= 0; }
  const double* via() const noexcept { return via_; }
  int tried() const noexcept { return tried_; }
  /// The clearance start() was given for the goal pose.
  double goal_clearance() const noexcept { return goal_clear_; }
  /// Of the candidates tried: those whose first segment (from the start)
  /// or second (to the goal) was not free.
  int blocked_first() const noexcept { return blocked_first_; }
  int blocked_second() const noexcept { return blocked_second_; }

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
  int tried_ = 0, blocked_first_ = 0, blocked_second_ = 0;
  bool done_ = false;
};

}  // namespace handeye::coordination
