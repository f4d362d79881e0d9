#include "sim_robot.hpp"

#include <algorithm>
#include <cmath>

namespace handeye::sim {

namespace {
constexpr double kDegPerUnit = 0.35;
constexpr int kBisections = 4096;  // free_fraction's resolution: 12 halvings
constexpr double kRadPerUnit = kDegPerUnit * 3.14159265358979323846 / 180.0;

JointCalibration joint(double min_pw, double max_pw, double zero_pw, double sign = 1.0) {
  JointCalibration c;
  c.min_pw = min_pw;
  c.max_pw = max_pw;
  c.zero_pw = zero_pw;
  c.rad_per_unit = sign * kRadPerUnit;
  return c;
}
}  // namespace

SimConfig default_config() {
  SimConfig c;
  // Table I limits. Zeros put J1 straight ahead at mid-range, the upper arm
  // from 10 deg below to 75 deg above horizontal, the forearm folding down
  // from straight, the head panning about straight ahead and tilting 39-55
  // deg down onto the table.
  c.calibration[kJ1] = joint(430, 535, 482.5);
  c.calibration[kJ2] = joint(430, 674, 458.6);
  c.calibration[kJ3] = joint(372, 808, 808, 1.0);
  c.calibration[kPan] = joint(453, 616, 534.5);
  c.calibration[kTilt] = joint(651, 698, 540);
  c.initial_pw = {482.5, 560, 600, 534.5, 674};
  c.servo_speed = {300, 300, 300, 400, 400};  // ~105 and ~140 deg/s

  StereoModel& m = c.stereo;
  m.intrinsics.width = 1024;
  m.intrinsics.height = 768;
  // Bumblebee2 with its 3.8 mm lens: about 66 deg horizontal field of view.
  m.intrinsics.fx = m.intrinsics.fy = 512.0 / std::tan(33.0 * 3.14159265358979323846 / 180.0);
  m.intrinsics.cx = 512.0;
  m.intrinsics.cy = 384.0;
  m.baseline = 0.12;
  m.frame_period_s = 0.05;
  // The head sits on top of the vertical board, behind and above the arm.
  const Eigen::Isometry3d base = Eigen::Translation3d(-0.12, 0.0, 0.62) * Eigen::Isometry3d::Identity();
  m.head_base_in_root = to_pose(base);
  // Left optical frame in the tilted head frame (x forward, y left, z up):
  // optical z = head x, optical x = -head y, optical y = -head z; the left
  // camera half a baseline to the left of the head's centre.
  Eigen::Isometry3d left = Eigen::Isometry3d::Identity();
  left.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  left.translation() = Eigen::Vector3d(0.03, 0.5 * m.baseline, 0.04);
  m.left_in_head = to_pose(left);
  return c;
}

SimRobot::SimRobot(const SimConfig& config, const World& world)
    : config_(config), world_(world), ball_in_gripper_(config.ball_in_gripper), rng_(config.seed) {
  for (int j = 0; j < kJointCount; ++j) {
    const JointCalibration& cal = config_.calibration[j];
    position_[j] = std::clamp(config_.initial_pw[j], cal.min_pw, cal.max_pw);
    target_[j] = position_[j];
  }
  GroundTruth t;
  t.position_pw = position_;
  const Eigen::Vector3d h = hand_at(position_);
  t.hand = {h.x(), h.y(), h.z()};
  truth_.write(t);
}

double SimRobot::hand_radius() const noexcept {
  return ball_in_gripper_ ? config_.arm.ball_radius : config_.arm.touch_radius;
}

ArmPose SimRobot::pose_at(const std::array<double, kJointCount>& pw) const noexcept {
  const auto& cal = config_.calibration;
  return arm_forward_kinematics(config_.arm, cal[kJ1].to_rad(pw[kJ1]), cal[kJ2].to_rad(pw[kJ2]),
                                cal[kJ3].to_rad(pw[kJ3]));
}

Eigen::Vector3d SimRobot::hand_at(const std::array<double, kJointCount>& pw) const noexcept {
  return pose_at(pw).hand;
}

unsigned SimRobot::overlapping(const std::array<double, kJointCount>& pw) const noexcept {
  const ArmPose p = pose_at(pw);
  unsigned parts = 0;
  if (sphere_against_world(p.hand, hand_radius(), world_).penetrating)
    parts |= 1u << static_cast<int>(ArmPart::hand);
  if (config_.links_collide) {
    const double r = config_.arm.link_radius;
    if (capsule_against_world(p.elbow, p.hand, r, world_).penetrating)
      parts |= 1u << static_cast<int>(ArmPart::forearm);
    if (capsule_against_world(p.shoulder, p.elbow, r, world_).penetrating)
      parts |= 1u << static_cast<int>(ArmPart::upper_arm);
  }
  return parts;
}

double SimRobot::free_fraction(const std::array<double, kJointCount>& from,
                               const std::array<double, kJointCount>& to, int first, int last,
                               unsigned already) const noexcept {
  // Bisection, to 1 / kBisections of the step.
  double lo = 0, hi = 1;
  std::array<double, kJointCount> probe = from;
  for (int i = 0; (1 << i) < kBisections; ++i) {
    const double mid = 0.5 * (lo + hi);
    for (int j = first; j <= last; ++j) probe[j] = from[j] + mid * (to[j] - from[j]);
    if ((overlapping(probe) & ~already) != 0) hi = mid;
    else lo = mid;
  }
  return lo;
}

void SimRobot::set_target_pw(int joint, double pw) noexcept {
  if (joint < 0 || joint >= kJointCount) return;
  const JointCalibration& cal = config_.calibration[joint];
  if (!(pw == pw)) {
    clamped_.fetch_add(1, std::memory_order_relaxed);
    return;  // NaN: keep the previous target
  }
  // A servo controller takes whole units.
  double t = std::round(pw);
  if (t < cal.min_pw || t > cal.max_pw) {
    clamped_.fetch_add(1, std::memory_order_relaxed);
    t = std::clamp(t, cal.min_pw, cal.max_pw);
  }
  target_[joint] = t;
}

double SimRobot::encoder_pw(int joint) noexcept {
  if (joint < 0 || joint >= kJointCount) return 0;
  double v = position_[joint];
  if (config_.encoder_noise_units > 0) v += config_.encoder_noise_units * noise_(rng_);
  return std::round(v);
}

void SimRobot::command_gripper(bool close) noexcept {
  if (close == gripper_closing_) return;
  gripper_closing_ = close;
  gripper_timer_ = 0;
  if (!close) gripper_closed_ = false;
}

void SimRobot::step(std::int64_t now_ns, double dt) noexcept {
  // Servos: towards the target at bounded speed.
  std::array<double, kJointCount> next = position_;
  for (int j = 0; j < kJointCount; ++j) {
    const double max_step = config_.servo_speed[j] * dt;
    next[j] += std::clamp(target_[j] - position_[j], -max_step, max_step);
  }
  // The arm stops where a part meets a solid: the largest fraction of this
  // step's arm motion that stays free, by bisection. A part already inside
  // a solid (placed there) may move out. When only the upper arm is held,
  // J3 (which does not move it) goes on as far as it is free.
  stopped_ = false;
  stopped_part_ = ArmPart::none;
  const bool arm_moves = next[kJ1] != position_[kJ1] || next[kJ2] != position_[kJ2] ||
                         next[kJ3] != position_[kJ3];
  if (arm_moves) {
    const unsigned already = overlapping(position_);
    const unsigned hit = overlapping(next) & ~already;
    if (hit != 0) {
      const double f = free_fraction(position_, next, kJ1, kJ3, already);
      std::array<double, kJointCount> held = next;
      for (int j = kJ1; j <= kJ3; ++j) held[j] = position_[j] + f * (next[j] - position_[j]);
      // What stops it: the parts that overlap just past the free fraction.
      std::array<double, kJointCount> past = position_;
      const double g = std::min(1.0, f + 1.0 / kBisections);
      for (int j = kJ1; j <= kJ3; ++j) past[j] = position_[j] + g * (next[j] - position_[j]);
      const unsigned at = overlapping(past) & ~already;
      auto has = [&](ArmPart p) { return (at & (1u << static_cast<int>(p))) != 0; };
      stopped_part_ = has(ArmPart::hand)      ? ArmPart::hand
                      : has(ArmPart::forearm) ? ArmPart::forearm
                                              : ArmPart::upper_arm;
      if (stopped_part_ == ArmPart::upper_arm && next[kJ3] != position_[kJ3]) {
        std::array<double, kJointCount> j3 = held;
        j3[kJ3] = next[kJ3];
        const double f3 = free_fraction(held, j3, kJ3, kJ3, already);
        held[kJ3] += f3 * (next[kJ3] - held[kJ3]);
      }
      next = held;
      stopped_ = true;
    }
  }
  position_ = next;

  // Touch: the sensor senses what is within its margin.
  const Eigen::Vector3d hand = hand_at(position_);
  int which = -1;
  const Penetration sensed =
      sphere_against_world(hand, hand_radius() + config_.arm.touch_margin, world_, &which);
  touch_.contact = sensed.penetrating;
  touch_.point_known = sensed.penetrating;
  touch_.stamp_ns = now_ns;
  if (sensed.penetrating) {
    for (int i = 0; i < 3; ++i) touch_.point[i] = sensed.point[i];
  }
  contact_object_ = sensed.penetrating ? which : -1;
  contact_point_ = sensed.point;

  if (gripper_closing_ && !gripper_closed_) {
    gripper_timer_ += dt;
    if (gripper_timer_ >= config_.gripper_time_s) gripper_closed_ = true;
  }

  // Camera frames at the configured rate of executive time.
  const auto period = static_cast<std::int64_t>(config_.stereo.frame_period_s * 1e9);
  if (!frames_started_) {
    next_frame_ns_ = now_ns;
    frames_started_ = true;
  }
  if (now_ns >= next_frame_ns_) {
    SceneState s;
    s.sequence = sequence_++;
    s.stamp_ns = now_ns;
    const auto& cal = config_.calibration;
    for (int j = 0; j < 3; ++j) s.arm[j] = cal[j].to_rad(position_[j]);
    s.pan = cal[kPan].to_rad(position_[kPan]);
    s.tilt = cal[kTilt].to_rad(position_[kTilt]);
    s.measured_pan = cal[kPan].to_rad(encoder_pw(kPan));
    s.measured_tilt = cal[kTilt].to_rad(encoder_pw(kTilt));
    s.ball_in_gripper = ball_in_gripper_;
    if (!scenes_.try_push(s)) dropped_frames_.fetch_add(1, std::memory_order_relaxed);
    next_frame_ns_ += period;
    if (next_frame_ns_ <= now_ns) next_frame_ns_ = now_ns + period;
  }

  GroundTruth t;
  t.stamp_ns = now_ns;
  t.position_pw = position_;
  t.hand = {hand.x(), hand.y(), hand.z()};
  t.contact = touch_.contact;
  t.contact_point = {contact_point_.x(), contact_point_.y(), contact_point_.z()};
  t.contact_object = contact_object_;
  t.stopped_by_contact = stopped_;
  t.stopped_part = stopped_part_;
  truth_.write(t);
}

}  // namespace handeye::sim
