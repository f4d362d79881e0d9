// Kinematics of the paper's platform (paper A Figs. 1-2): a 3-joint arm
// (J1 turns the whole arm about the vertical axis; J2 and J3 move it in its
// plane) and the pan/tilt stereo head. Root frame: x forward from the
// board, y left, z up, origin on the table under J1.
#pragma once

#include <Eigen/Geometry>

#include "handeye/devices.hpp"
#include "handeye/stereo_geometry.hpp"

namespace handeye::sim {

struct ArmGeometry {
  Eigen::Vector3d shoulder{0.0, 0.0, 0.25};  ///< J2's axis point (on J1's axis)
  double upper_arm = 0.20;                   ///< J2 to J3, m
  double forearm = 0.18;                     ///< J3 to the hand (touch sensor / ball centre), m
  double link_radius = 0.012;
  double touch_radius = 0.012;  ///< the touch sensor's sphere at the hand
  double touch_margin = 0.003;  ///< it senses an object this close (paper: "moves close to")
  double ball_radius = 0.02;    ///< the orange ping-pong ball held during training
};

struct ArmPose {
  Eigen::Vector3d shoulder, elbow, hand;
};

/// q1: J1 yaw; q2: J2 pitch of the upper arm above horizontal; q3: J3 pitch
/// of the forearm relative to the upper arm (rad).
ArmPose arm_forward_kinematics(const ArmGeometry& g, double q1, double q2, double q3) noexcept;

// The head's geometry is the SDK's (stereo_geometry.hpp), shared with vision.
using handeye::head_frame;
using handeye::left_camera_in_root;
using handeye::to_isometry;
using handeye::to_pose;

}  // namespace handeye::sim
