// The simulated robot: servo controller, arm, head, touch sensor and the
// trigger of camera frames, stepped by the executive's clock.
//
// The servo controller works in the device's pulse-width units (paper A
// Table I, about 0.35 deg per unit), as the real one does; SI conversion is
// the hardware boundary's job (JointCalibration).
//
// Thread contract: step(), set_target_pw(), encoder_pw(), touch() on the RT
// thread (RT-safe); next_scene() on the camera thread; truth() from tests
// and the experiment's report only (it is ground truth, not a sensor).
#pragma once

#include <Eigen/Core>

#include <array>
#include <atomic>
#include <cstdint>
#include <random>

#include "contact.hpp"
#include "handeye/channel.hpp"
#include "handeye/devices.hpp"
#include "kinematics.hpp"
#include "renderer.hpp"
#include "world.hpp"

namespace handeye::sim {

/// Device units <-> radians for one servo: rad = (pw - zero_pw) * rad_per_unit.
struct JointCalibration {
  double min_pw = 0, max_pw = 0, zero_pw = 0;
  double rad_per_unit = 0.35 * 3.14159265358979323846 / 180.0;
  double to_rad(double pw) const noexcept { return (pw - zero_pw) * rad_per_unit; }
  double to_pw(double rad) const noexcept { return zero_pw + rad / rad_per_unit; }
  double min_rad() const noexcept { return std::min(to_rad(min_pw), to_rad(max_pw)); }
  double max_rad() const noexcept { return std::max(to_rad(min_pw), to_rad(max_pw)); }
};

enum JointIndex : int { kJ1 = 0, kJ2 = 1, kJ3 = 2, kPan = 3, kTilt = 4, kJointCount = 5 };

struct SimConfig {
  ArmGeometry arm;
  StereoModel stereo;
  std::array<JointCalibration, kJointCount> calibration;
  std::array<double, kJointCount> initial_pw;
  std::array<double, kJointCount> servo_speed;  ///< pulse-width units per second
  double encoder_noise_units = 0.3;             ///< one sigma, before quantising to whole units
  std::uint64_t seed = 1;
  bool ball_in_gripper = true;
  /// The links (capsules of the arm's link_radius) meet solids as the hand
  /// does; they have no touch sensor.
  bool links_collide = true;
  double gripper_time_s = 0.5;
  RenderOptions render;
};

/// The paper's platform with Table I's limits and plausible geometry.
SimConfig default_config();

/// The part of the arm that meets a solid.
enum class ArmPart : int { none = 0, upper_arm = 1, forearm = 2, hand = 3 };

/// What really is, for tests and reports.
struct GroundTruth {
  std::int64_t stamp_ns = 0;
  std::array<double, kJointCount> position_pw{};
  std::array<double, 3> hand{};  ///< touch sensor / ball centre, root frame
  bool contact = false;
  std::array<double, 3> contact_point{};
  int contact_object = -1;  ///< index in the world, -1 none
  bool stopped_by_contact = false;
  ArmPart stopped_part = ArmPart::none;  ///< what stopped the arm in the last step
};

class SimRobot {
 public:
  SimRobot(const SimConfig& config, const World& world);

  /// RT: advances `dt` seconds to `now_ns`: servos move towards their
  /// targets at their speed; the arm stops where its hand or a link meets
  /// a solid (J3 goes on when only the upper arm is held, which it does not
  /// move);
  /// the touch sensor is updated; a camera frame is triggered when due.
  void step(std::int64_t now_ns, double dt) noexcept;
  /// RT: a target in device units, clamped to the joint's limits (counted).
  void set_target_pw(int joint, double pw) noexcept;
  /// RT: the encoder: true position with noise, in whole units.
  double encoder_pw(int joint) noexcept;
  double target_pw(int joint) const noexcept { return target_[joint]; }
  TouchState touch() const noexcept { return touch_; }
  void set_ball_in_gripper(bool on) noexcept { ball_in_gripper_ = on; }
  bool ball_in_gripper() const noexcept { return ball_in_gripper_; }
  void command_gripper(bool close) noexcept;
  bool gripper_closed() const noexcept { return gripper_closed_; }

  /// Camera thread: the next triggered scene, if any.
  bool next_scene(SceneState& out) noexcept { return scenes_.try_pop(out); }
  std::uint64_t dropped_frames() const noexcept { return dropped_frames_.load(); }
  std::uint64_t clamped_commands() const noexcept { return clamped_.load(); }

  /// Ground truth as of the last step (any thread).
  GroundTruth truth() noexcept { return truth_.read(); }
  const SimConfig& config() const noexcept { return config_; }
  const World& world() const noexcept { return world_; }

 private:
  Eigen::Vector3d hand_at(const std::array<double, kJointCount>& pw) const noexcept;
  ArmPose pose_at(const std::array<double, kJointCount>& pw) const noexcept;
  /// The parts that overlap a solid at `pw` (bit 1 << ArmPart).
  unsigned overlapping(const std::array<double, kJointCount>& pw) const noexcept;
  /// The largest fraction of the move from `from` to `to` over joints
  /// [first, last] that makes no part overlap that did not already.
  double free_fraction(const std::array<double, kJointCount>& from,
                       const std::array<double, kJointCount>& to, int first, int last,
                       unsigned already) const noexcept;
  double hand_radius() const noexcept;

  SimConfig config_;
  const World& world_;
  std::array<double, kJointCount> position_{}, target_{};
  TouchState touch_;
  bool ball_in_gripper_;
  bool gripper_closed_ = false, gripper_closing_ = false;
  double gripper_timer_ = 0;
  bool stopped_ = false;
  ArmPart stopped_part_ = ArmPart::none;
  int contact_object_ = -1;
  Eigen::Vector3d contact_point_ = Eigen::Vector3d::Zero();
  std::mt19937_64 rng_;
  std::normal_distribution<double> noise_{0.0, 1.0};
  std::int64_t next_frame_ns_ = 0;
  bool frames_started_ = false;
  std::uint64_t sequence_ = 0;
  SpscQueue<SceneState, 8> scenes_;
  Latest<GroundTruth> truth_;
  std::atomic<std::uint64_t> dropped_frames_{0}, clamped_{0};
};

}  // namespace handeye::sim
