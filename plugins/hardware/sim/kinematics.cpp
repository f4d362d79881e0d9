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

Eigen::Isometry3d to_isometry(const Pose& p) noexcept {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) t.linear()(r, c) = p.rotation[r * 3 + c];
    t.translation()(r) = p.translation[r];
  }
  return t;
}

Pose to_pose(const Eigen::Isometry3d& t) noexcept {
  Pose p;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) p.rotation[r * 3 + c] = t.linear()(r, c);
    p.translation[r] = t.translation()(r);
  }
  return p;
}

Eigen::Isometry3d head_frame(const StereoModel& m, double pan, double tilt) noexcept {
  Eigen::Isometry3d t = to_isometry(m.head_base_in_root);
  t.rotate(Eigen::AngleAxisd(pan, Eigen::Vector3d::UnitZ()));
  t.rotate(Eigen::AngleAxisd(tilt, Eigen::Vector3d::UnitY()));  // +tilt pitches x down
  return t;
}

Eigen::Isometry3d left_camera_in_root(const StereoModel& m, double pan, double tilt) noexcept {
  return head_frame(m, pan, tilt) * to_isometry(m.left_in_head);
}

}  // namespace handeye::sim
