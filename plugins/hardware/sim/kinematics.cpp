#include "kinematics.hpp"

#include <cmath>

namespace handeye::sim {

ArmPose arm_forward_kinematics(const ArmGeometry& g, double q1, double q2, double q3) noexcept {
  // In the arm's plane: r forward from J1's axis, z up.
  const double r_elbow = g.upper_arm * std::cos(q2);
  const double z_elbow = g.upper_arm * std::sin(q2);
  const double r_hand = r_elbow + g.forearm * std::cos(q2 + q3);
  const double z_hand = z_elbow + g.forearm * std::sin(q2 + q3);
  const double c = std::cos(q1), s = std::sin(q1);
  ArmPose p;
  p.shoulder = g.shoulder;
  p.elbow = g.shoulder + Eigen::Vector3d(r_elbow * c, r_elbow * s, z_elbow);
  p.hand = g.shoulder + Eigen::Vector3d(r_hand * c, r_hand * s, z_hand);
  return p;
}

}  // namespace handeye::sim
