// What the arm can reach, as the reverse network knows it: the joint limits
// bound the arm joints, the reverse network maps each pose to where the hand
// would be. Two questions, both answered a few predictions per cycle so that
// no RT cycle carries them whole (RT-safe: fixed size, no allocation):
//   - NearestReachable: within the joint limits, the pose whose hand comes
//     nearest a target (projected Gauss-Newton on the reverse network's
//     Jacobian, from a start pose); how far that is from the target, and
//     which joints hold it at their limits. A target the hand cannot come
//     within the tolerance of, with joints at their limits, is outside the
//     arm's reach.
//   - WorkspaceSurvey: a grid over the joint limits, each pose through the
//     reverse network: the extent of the hand's positions (root frame), how
//     far from the shoulder, and how many poses the network knows (within a
//     confidence bound).
#pragma once

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "coordination.hpp"

namespace handeye::coordination {

class NearestReachable {
 public:
  /// Predictions it takes at most.
  static constexpr int kPredictions = 120;

  /// Starts from the arm pose `q0` (clamped to the limits) towards
  /// `target_gaze` (gaze space at the head (pan, tilt)).
  void start(const ArmHead& joints, const double* q0, const Eigen::Vector3d& target_gaze, double pan,
             double tilt) noexcept {
    for (int i = 0; i < kArm; ++i) q_[i] = q0[i];
    joints.clamp_arm(q_);
    target_ = target_gaze;
    pan_ = pan;
    tilt_ = tilt;
    predictions_ = 0;
    gap_ = -1;
    bound_ = 0;
    alpha_ = 0;
    done_ = false;
  }

  /// Takes up to `n` more predictions; true when it has finished (ok()
  /// says whether the network covered the start).
  bool step(const LearnedMap* reverse, const StereoModel& model, const ArmHead& joints,
            int n) noexcept {
    for (int k = 0; k < n && !done_; ++k) {
      if (++predictions_ > kPredictions) {
        done_ = true;
        break;
      }
      if (gap_ < 0)
        start_at(reverse, model, joints);
      else
        try_step(reverse, model, joints);
    }
    return done_;
  }
  bool ok() const noexcept { return gap_ >= 0; }
  /// The distance from the target to the nearest predicted hand, m.
  double gap() const noexcept { return gap_; }
  /// The reverse network's confidence bound at the nearest pose (the
  /// largest of its three, m): a gap within it is no evidence.
  double bound() const noexcept { return bound_; }
  /// The nearest predicted hand, in the root frame.
  Eigen::Vector3d hand_root(const StereoModel& model) const noexcept { return to_root(model, pan_, tilt_, hand_); }
  /// -1: joint i is at its lower limit; 1: at its upper; 0: within.
  int at_limit(const ArmHead& joints, int i) const noexcept { return limit_of(joints, q_, i); }
  bool limited(const ArmHead& joints) const noexcept {
    for (int i = 0; i < kArm; ++i)
      if (at_limit(joints, i) != 0) return true;
    return false;
  }

 private:
  static int limit_of(const ArmHead& joints, const double* q, int i) noexcept {
    // Within 0.01 rad: where the nearest point is a limit the arm is
    // straight at (J3 at 0), the steps towards it shrink with the Jacobian.
    const auto k = static_cast<std::size_t>(i);
    const double margin = std::min(0.01, 0.01 * (joints.arm_max[k] - joints.arm_min[k]));
    if (q[i] <= joints.arm_min[k] + margin) return -1;
    if (q[i] >= joints.arm_max[k] - margin) return 1;
    return 0;
  }
  /// The start pose's prediction, and the first step from it.
  void start_at(const LearnedMap* reverse, const StereoModel& model, const ArmHead& joints) noexcept {
    double conf[3] = {0, 0, 0};
    if (!predict_hand(reverse, model, q_, pan_, tilt_, hand_, jac_, conf)) {
      done_ = true;  // ok() stays false: the network does not cover it
      return;
    }
    gap_ = (target_ - hand_).norm();
    bound_ = std::max({conf[0], conf[1], conf[2]});
    direction(joints);
  }
  /// The Gauss-Newton step from q_ on the joints that are free (a joint at
  /// its limit whose step would go beyond it is held there), to be tried
  /// whole, then halved.
  void direction(const ArmHead& joints) noexcept {
    if (gap_ < 1e-5) {
      done_ = true;
      return;
    }
    Eigen::Matrix3d J;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < kArm; ++c) J(r, c) = jac_[r + c * 3];
    const Eigen::Vector3d e = target_ - hand_;
    bool held[kArm] = {false, false, false};
    Eigen::Vector3d dq = Eigen::Vector3d::Zero();
    for (int pass = 0; pass < kArm; ++pass) {
      Eigen::Matrix3d Jf = J;
      for (int c = 0; c < kArm; ++c)
        if (held[c]) Jf.col(c).setZero();
      const Eigen::Matrix3d normal = Jf.transpose() * Jf + 1e-6 * Eigen::Matrix3d::Identity();
      dq = normal.ldlt().solve(Jf.transpose() * e);
      bool changed = false;
      for (int c = 0; c < kArm; ++c) {
        const int lim = limit_of(joints, q_, c);
        if (!held[c] && ((lim < 0 && dq(c) < 0) || (lim > 0 && dq(c) > 0))) {
          held[c] = true;
          changed = true;
        }
      }
      if (!changed) break;
    }
    const double biggest = dq.cwiseAbs().maxCoeff();
    if (!dq.allFinite() || biggest < 1e-9) {
      done_ = true;
      return;
    }
    if (biggest > 0.3) dq *= 0.3 / biggest;  // within the Jacobian's reach
    for (int i = 0; i < kArm; ++i) dq_[i] = dq(i);
    alpha_ = 1;
  }
  /// One prediction: the step at alpha_; taken when it comes nearer, else
  /// halved (converged after 8 halvings).
  void try_step(const LearnedMap* reverse, const StereoModel& model,
                const ArmHead& joints) noexcept {
    double q[kArm];
    for (int i = 0; i < kArm; ++i) q[i] = q_[i] + alpha_ * dq_[i];
    joints.clamp_arm(q);
    Eigen::Vector3d y;
    double jac[9] = {};
    double conf[3] = {0, 0, 0};
    if (predict_hand(reverse, model, q, pan_, tilt_, y, jac, conf) && (target_ - y).norm() < gap_) {
      for (int i = 0; i < kArm; ++i) q_[i] = q[i];
      hand_ = y;
      gap_ = (target_ - y).norm();
      bound_ = std::max({conf[0], conf[1], conf[2]});
      for (int i = 0; i < 9; ++i) jac_[i] = jac[i];
      direction(joints);
      return;
    }
    alpha_ *= 0.5;
    if (alpha_ < 1.0 / 256) done_ = true;
  }

  double q_[kArm] = {};
  double dq_[kArm] = {};
  double jac_[9] = {};
  Eigen::Vector3d target_ = Eigen::Vector3d::Zero(), hand_ = Eigen::Vector3d::Zero();
  double pan_ = 0, tilt_ = 0, gap_ = -1, alpha_ = 0, bound_ = 0;
  int predictions_ = 0;
  bool done_ = false;
};

class WorkspaceSurvey {
 public:
  /// A grid of `steps` per joint over the limits; a pose counts where the
  /// reverse network's confidence bound is within `confidence_m` on every
  /// axis.
  void start(int steps, double confidence_m) noexcept {
    steps_ = std::max(2, steps);
    confidence_m_ = confidence_m;
    next_ = 0;
    covered_ = 0;
    lo_ = Eigen::Vector3d::Constant(1e300);
    hi_ = Eigen::Vector3d::Constant(-1e300);
    near_ = 1e300;
    far_ = -1;
  }
  int poses() const noexcept { return steps_ * steps_ * steps_; }
  /// Surveys up to `n` more poses (one prediction each); true when every
  /// one is done.
  bool step(const LearnedMap* reverse, const ArmHead& joints, const StereoModel& model,
            const Eigen::Vector3d& shoulder, int n) noexcept {
    for (int k = 0; k < n && next_ < poses(); ++k, ++next_) {
      const int idx[kArm] = {next_ % steps_, (next_ / steps_) % steps_, next_ / (steps_ * steps_)};
      double q[kArm];
      for (int i = 0; i < kArm; ++i) {
        const auto j = static_cast<std::size_t>(i);
        q[i] = joints.arm_min[j] + (joints.arm_max[j] - joints.arm_min[j]) * idx[i] / (steps_ - 1);
      }
      Eigen::Vector3d root;
      if (!hand_at(reverse, model, q, root)) continue;
      ++covered_;
      lo_ = lo_.cwiseMin(root);
      hi_ = hi_.cwiseMax(root);
      const double d = (root - shoulder).norm();
      near_ = std::min(near_, d);
      far_ = std::max(far_, d);
    }
    return next_ >= poses();
  }
  int covered() const noexcept { return covered_; }
  double progress() const noexcept { return static_cast<double>(next_) / poses(); }
  const Eigen::Vector3d& low() const noexcept { return lo_; }
  const Eigen::Vector3d& high() const noexcept { return hi_; }
  double nearest() const noexcept { return near_; }
  double farthest() const noexcept { return far_; }
  int steps() const noexcept { return steps_; }

 private:
  /// The hand at pose q (root frame), when the network knows the pose
  /// within the confidence bound.
  bool hand_at(const LearnedMap* reverse, const StereoModel& model, const double* q,
               Eigen::Vector3d& root) const noexcept {
    Eigen::Vector3d visual;  // gaze space with the head at home
    double conf[3] = {0, 0, 0};
    if (!predict_hand(reverse, model, q, 0, 0, visual, nullptr, conf)) return false;
    root = to_root(model, 0, 0, visual);
    return std::max({conf[0], conf[1], conf[2]}) <= confidence_m_;
  }

  int steps_ = 2, next_ = 0, covered_ = 0;
  double confidence_m_ = 0.02, near_ = 0, far_ = 0;
  Eigen::Vector3d lo_ = Eigen::Vector3d::Zero(), hi_ = Eigen::Vector3d::Zero();
};

}  // namespace handeye::coordination
