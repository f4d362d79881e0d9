#include "kinematics.hpp"

#include "handeye/arm_model.hpp"

namespace handeye::sim {

ArmPose arm_forward_kinematics(const ArmGeometry& g, double q1, double q2, double q3) noexcept {
  // The SDK's arm model is the robot's own description of this arm.
  ArmModel m;
  m.shoulder = g.shoulder;
  m.upper_arm = g.upper_arm;
  m.forearm = g.forearm;
  const ArmPoints p = arm_points(m, q1, q2, q3);
  return {p.shoulder, p.elbow, p.hand};
}

}  // namespace handeye::sim
