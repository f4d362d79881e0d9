// A robot's description of its own arm, for behaviours that must know where
// its links are (detour planning): paper A's arm, J1 yawing the whole arm
// about the vertical axis through the shoulder, J2 pitching the upper arm
// above horizontal, J3 pitching the forearm relative to it (rad), the hand
// at the forearm's end. The simulator's kinematics are these.
//
// Thread contract: pure functions; RT-safe.
#pragma once

#include <Eigen/Core>

#include <cmath>

namespace handeye {

struct ArmModel {
  Eigen::Vector3d shoulder{0.0, 0.0, 0.25};  ///< J2's axis point, on J1's axis, root frame
  double upper_arm = 0.20;                   ///< J2 to J3, m
  double forearm = 0.18;                     ///< J3 to the hand, m
  double link_radius = 0.012;                ///< the links' capsules, m
  double hand_radius = 0.02;                 ///< the hand's sphere (with what it holds), m
};

struct ArmPoints {
  Eigen::Vector3d shoulder, elbow, hand;
};

inline ArmPoints arm_points(const ArmModel& m, double q1, double q2, double q3) noexcept {
  // In the arm's plane: r forward from J1's axis, z up.
  const double r_elbow = m.upper_arm * std::cos(q2);
  const double z_elbow = m.upper_arm * std::sin(q2);
  const double r_hand = r_elbow + m.forearm * std::cos(q2 + q3);
  const double z_hand = z_elbow + m.forearm * std::sin(q2 + q3);
  const double c = std::cos(q1), s = std::sin(q1);
  ArmPoints p;
  p.shoulder = m.shoulder;
  p.elbow = m.shoulder + Eigen::Vector3d(r_elbow * c, r_elbow * s, z_elbow);
  p.hand = m.shoulder + Eigen::Vector3d(r_hand * c, r_hand * s, z_hand);
  return p;
}

/// The joints (rad) that put the hand at p (root frame), with the elbow on
/// the side `like` has it (the sign of its J3), into q; false where no pose
/// does (p beyond the arm's reach or within its fold). The limits are the
/// caller's to check.
inline bool arm_inverse(const ArmModel& m, const Eigen::Vector3d& p, const double* like, double* q) noexcept {
  const Eigen::Vector3d d = p - m.shoulder;
  const double r = std::hypot(d.x(), d.y()), z = d.z();
  const double c3 = (r * r + z * z - m.upper_arm * m.upper_arm - m.forearm * m.forearm) /
                    (2.0 * m.upper_arm * m.forearm);
  if (!(c3 >= -1.0 && c3 <= 1.0)) return false;
  q[0] = std::atan2(d.y(), d.x());
  q[2] = (like[2] < 0 ? -1.0 : 1.0) * std::acos(c3);
  q[1] = std::atan2(z, r) - std::atan2(m.forearm * std::sin(q[2]), m.upper_arm + m.forearm * std::cos(q[2]));
  return true;
}

}  // namespace handeye
