// The simulated platform's geometry, for the experiment's trials (ground
// truth, which the daemon's behaviours never see): the arm's kinematics and
// limits, its inverse, the head's reach, and whether the arm meets an object.
#pragma once

#include <Eigen/Dense>
#include <algorithm>

#include "contact.hpp"
#include "handeye/stereo_geometry.hpp"
#include "kinematics.hpp"
#include "sim_robot.hpp"
#include "world.hpp"

namespace handeye::experiment {

struct Platform {
  sim::SimConfig c = sim::default_config();
  sim::ArmPose pose(const double* q) const { return sim::arm_forward_kinematics(c.arm, q[0], q[1], q[2]); }
  Eigen::Vector3d hand(const double* q) const { return pose(q).hand; }
  /// Whether the arm at q, each part grown by `grow`, overlaps `o`.
  bool overlaps(const double* q, const sim::Object& o, double grow) const {
    const sim::ArmPose p = pose(q);
    return sim::sphere_against(p.hand, c.arm.ball_radius + grow, o).penetrating ||
           sim::capsule_against(p.elbow, p.hand, c.arm.link_radius + grow, o).penetrating ||
           sim::capsule_against(p.shoulder, p.elbow, c.arm.link_radius + grow, o).penetrating;
  }
  double lo(int j) const { return c.calibration[static_cast<std::size_t>(j)].min_rad(); }
  double hi(int j) const { return c.calibration[static_cast<std::size_t>(j)].max_rad(); }
  /// Arm joints that put the hand at p (damped least squares on the
  /// forward kinematics, within the limits); false when out of reach.
  bool inverse(const Eigen::Vector3d& p, double* q) const {
    for (int j = 0; j < 3; ++j) q[j] = 0.5 * (lo(j) + hi(j));
    for (int it = 0; it < 200; ++it) {
      const Eigen::Vector3d e = p - hand(q);
      if (e.norm() < 1e-6) return true;
      Eigen::Matrix3d J;
      for (int j = 0; j < 3; ++j) {
        double d[3] = {q[0], q[1], q[2]};
        d[j] += 1e-6;
        J.col(j) = (hand(d) - hand(q)) / 1e-6;
      }
      const Eigen::Vector3d dq =
          (J.transpose() * J + 1e-4 * Eigen::Matrix3d::Identity()).ldlt().solve(J.transpose() * e);
      for (int j = 0; j < 3; ++j) q[j] = std::clamp(q[j] + dq(j), lo(j), hi(j));
    }
    return (p - hand(q)).norm() < 1e-4;
  }
  /// Whether the head can fixate p within its limits.
  bool fixatable(const Eigen::Vector3d& p, double& pan, double& tilt) const {
    const double p0 = 0.5 * (lo(sim::kPan) + hi(sim::kPan)),
                 t0 = 0.5 * (lo(sim::kTilt) + hi(sim::kTilt));
    if (!fixation(c.stereo, p, p0, t0, pan, tilt)) return false;
    return pan >= lo(sim::kPan) && pan <= hi(sim::kPan) && tilt >= lo(sim::kTilt) &&
           tilt <= hi(sim::kTilt);
  }
};

}  // namespace handeye::experiment
