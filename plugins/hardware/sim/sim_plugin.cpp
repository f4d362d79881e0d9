// sim: the paper's platform as a hardware plugin: arm (J1-J3), pan/tilt
// head, touch sensor, gripper and the Bumblebee2-like stereo camera, in a
// world of convex objects (etc/worlds/).
//
// params (all optional; defaults are the paper's platform, see sim_robot.cpp):
//   world: FILE                  relative to the configuration file
//   seed: N                      same seed and commands, same images and states
//   ball_in_gripper: bool        the orange ball (training) or the touch sensor
//   links_collide: bool          the links meet solids, as the hand does (true);
//                                false: they pass through (the papers' sim)
//   encoder_noise_units: u       encoder noise, pulse-width units (one sigma)
//   disparity_noise_px: px       stereo depth noise (one sigma of disparity)
//   servo_speed: [u/s x 5]       J1 J2 J3 pan tilt, pulse-width units per second
//   initial_pw: [u x 5]
//   calibration.<joint>.{min_pw, max_pw, zero_pw, deg_per_unit}
//   arm.{shoulder_height, upper_arm, forearm, touch_radius, touch_margin, ball_radius}
//   camera.{width, height, fps, hfov_deg, baseline}
//   camera.mount_error_deg: [rx, ry, rz]   a miscalibrated robot: the camera
//                                model the sim reports has its left camera
//                                turned by this rotation vector (deg, left
//                                optical frame) from the mount it renders with
//   fault_after_reads: N         read() reports an error on its N-th call after
//                                activation (fault injection: hardware that
//                                fails mid-motion); -1 never
//
// Joint velocities are the encoder's difference over the last 40 reads
// (40 ms at 1 kHz): differenced over one cycle, one encoder unit (0.35 deg)
// reads as 6 rad/s and the encoder's noise at rest as up to 12; over the
// window a joint at rest reads at most 0.3 rad/s (two units), and a motion
// shows 20 ms late.
#include <chrono>
#include <cmath>
#include <memory>
#include <thread>
#include <vector>

#include "handeye/devices.hpp"
#include "handeye/plugin.hpp"
#include "handeye/stereo_geometry.hpp"
#include "renderer.hpp"
#include "sim_robot.hpp"
#include "world.hpp"

namespace handeye::sim {
namespace {

const char* const kJointNames[kJointCount] = {"J1", "J2", "J3", "pan", "tilt"};
const JointRole kRoles[kJointCount] = {JointRole::arm, JointRole::arm, JointRole::arm,
                                       JointRole::head_pan, JointRole::head_tilt};

class Sim final : public Hardware, public TouchSensor, public Gripper, public StereoCamera {
 public:
  Result on_configure(Params& p) override {
    SimConfig c = default_config();
    const std::string world_file = p.path("world", "worlds/default.yaml");
    c.seed = static_cast<std::uint64_t>(p.integer("seed", 1, 0));
    c.render.seed = c.seed;
    c.ball_in_gripper = p.boolean("ball_in_gripper", true);
    c.links_collide = p.boolean("links_collide", true);
    c.encoder_noise_units = p.number("encoder_noise_units", c.encoder_noise_units, 0, 100);
    c.render.disparity_noise_px = p.number("disparity_noise_px", c.render.disparity_noise_px, 0, 100);
    auto five = [&](const char* key, std::array<double, kJointCount>& out, double min) {
      const auto v = p.numbers(key, {out.begin(), out.end()}, min, 1e6);
      if (v.size() != kJointCount) {
        p.fail(key, "needs 5 values: J1 J2 J3 pan tilt");
        return;
      }
      std::copy(v.begin(), v.end(), out.begin());
    };
    five("servo_speed", c.servo_speed, 1e-3);
    five("initial_pw", c.initial_pw, -1e6);
    for (int j = 0; j < kJointCount; ++j) {
      const std::string k = std::string("calibration.") + kJointNames[j] + ".";
      JointCalibration& cal = c.calibration[j];
      cal.min_pw = p.number(k + "min_pw", cal.min_pw);
      cal.max_pw = p.number(k + "max_pw", cal.max_pw);
      cal.zero_pw = p.number(k + "zero_pw", cal.zero_pw);
      const double deg = p.number(k + "deg_per_unit", cal.rad_per_unit * 180.0 / M_PI, -10, 10);
      cal.rad_per_unit = deg * M_PI / 180.0;
      if (!(cal.max_pw > cal.min_pw)) p.fail(k + "max_pw", "must be above min_pw");
      if (cal.rad_per_unit == 0) p.fail(k + "deg_per_unit", "must not be 0");
    }
    c.arm.shoulder.z() = p.number("arm.shoulder_height", c.arm.shoulder.z(), 0, 10);
    c.arm.upper_arm = p.number("arm.upper_arm", c.arm.upper_arm, 0.01, 10);
    c.arm.forearm = p.number("arm.forearm", c.arm.forearm, 0.01, 10);
    c.arm.touch_radius = p.number("arm.touch_radius", c.arm.touch_radius, 1e-4, 1);
    c.arm.touch_margin = p.number("arm.touch_margin", c.arm.touch_margin, 0, 1);
    c.arm.ball_radius = p.number("arm.ball_radius", c.arm.ball_radius, 1e-4, 1);
    fault_after_reads_ = p.integer("fault_after_reads", -1, -1);
    CameraIntrinsics& k = c.stereo.intrinsics;
    k.width = static_cast<int>(p.integer("camera.width", k.width, 16, 8192));
    k.height = static_cast<int>(p.integer("camera.height", k.height, 16, 8192));
    const double fps = p.number("camera.fps", 1.0 / c.stereo.frame_period_s, 0.1, 1000);
    const double hfov = p.number("camera.hfov_deg", 66.0, 1, 170);
    c.stereo.baseline = p.number("camera.baseline", c.stereo.baseline, 0.001, 10);
    const std::vector<double> mount_error = p.numbers("camera.mount_error_deg", {0, 0, 0}, -45, 45);
    if (mount_error.size() != 3) p.fail("camera.mount_error_deg", "needs 3 values: a rotation vector in degrees");
    if (Result r = p.finish(); !r) return r;
    c.stereo.frame_period_s = 1.0 / fps;
    k.fx = k.fy = 0.5 * k.width / std::tan(0.5 * hfov * M_PI / 180.0);
    k.cx = 0.5 * k.width;
    k.cy = 0.5 * k.height;
    // The left camera sits half a baseline left of the head's centre.
    c.stereo.left_in_head.translation[1] = 0.5 * c.stereo.baseline;

    auto world = std::make_unique<World>();
    std::string error;
    if (!load_world(world_file, *world, error)) return Result::failure("world: " + error);
    world_ = std::move(world);
    config_ = c;
    reported_ = turned(c.stereo, Eigen::Vector3d(mount_error[0], mount_error[1], mount_error[2]) * (M_PI / 180.0));
    robot_ = std::make_unique<SimRobot>(config_, *world_);
    renderer_ = std::make_unique<Renderer>(config_.stereo, config_.arm, *world_, config_.render);
    joints_.clear();
    for (int j = 0; j < kJointCount; ++j) {
      const JointCalibration& cal = config_.calibration[j];
      joints_.push_back({kJointNames[j], cal.min_rad(), cal.max_rad(),
                         config_.servo_speed[j] * std::fabs(cal.rad_per_unit), kRoles[j]});
    }
    return Result::success();
  }

  Result on_cleanup() override {
    renderer_.reset();
    robot_.reset();
    world_.reset();
    return Result::success();
  }

  std::span<const JointInfo> joints() const noexcept override { return joints_; }

  Result on_activate() override {
    reads_ = 0;
    return Result::success();
  }

  ReturnType read(const CycleContext& ctx, std::span<JointState> state) noexcept override {
    ++reads_;
    if (fault_after_reads_ >= 0 && reads_ == fault_after_reads_) return ReturnType::error;
    const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
    robot_->step(ctx.now_ns, dt);
    const std::size_t slot = static_cast<std::size_t>(reads_ % kVelocityWindow);
    for (std::size_t j = 0; j < state.size() && j < kJointCount; ++j) {
      const JointCalibration& cal = config_.calibration[j];
      const double q = cal.to_rad(robot_->encoder_pw(static_cast<int>(j)));
      if (reads_ == 1) {
        for (double& h : history_[j]) h = q;  // at rest until it has a window
      }
      // history_[j][slot] is the reading kVelocityWindow reads ago.
      state[j].velocity = dt > 0 ? (q - history_[j][slot]) / (dt * kVelocityWindow) : 0.0;
      state[j].position = q;
      history_[j][slot] = q;
    }
    return ReturnType::ok;
  }

  ReturnType write(const CycleContext&, std::span<const double> target) noexcept override {
    for (std::size_t j = 0; j < target.size() && j < kJointCount; ++j) {
      robot_->set_target_pw(static_cast<int>(j), config_.calibration[j].to_pw(target[j]));
    }
    return ReturnType::ok;
  }

  TouchSensor* touch_sensor() noexcept override { return this; }
  Gripper* gripper() noexcept override { return this; }
  StereoCamera* stereo_camera() noexcept override { return this; }

  TouchState touch() const noexcept override { return robot_->touch(); }
  void command_gripper(bool close) noexcept override { robot_->command_gripper(close); }
  bool gripper_closed() const noexcept override { return robot_->gripper_closed(); }

  const StereoModel& stereo_model() const noexcept override { return reported_; }
  void prepare(StereoFrame& frame) const override { renderer_->allocate(frame); }
  bool grab(StereoFrame& frame, std::int64_t timeout_ns) noexcept override {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::nanoseconds(timeout_ns);
    SceneState s;
    while (!robot_->next_scene(s)) {
      if (std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(std::chrono::microseconds(500));
    }
    // Only the newest triggered scene matters to a camera that fell behind.
    while (robot_->next_scene(s)) {
    }
    renderer_->render(s, frame);
    return true;
  }

 private:
  SimConfig config_;
  std::unique_ptr<World> world_;
  StereoModel reported_;  // what the sim says its camera is (config_.stereo: what it is)
  std::unique_ptr<SimRobot> robot_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<JointInfo> joints_;
  static constexpr std::int64_t kVelocityWindow = 40;
  double history_[kJointCount][kVelocityWindow] = {};
  std::int64_t reads_ = 0, fault_after_reads_ = -1;
};

}  // namespace
}  // namespace handeye::sim

HANDEYE_PLUGIN(hardware, handeye::sim::Sim, "sim", "0.1.0")
