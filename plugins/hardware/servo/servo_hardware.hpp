// A hobby-servo arm and head on a USB servo controller (paper A Fig. 6: the
// control computer sends targets and reads the joint values back), shared by
// the `ssc32` and `maestro` plugins, which differ only in the protocol.
//
// Threads: the RT thread never touches the port. A device thread, at the
// controller's own rate (rate_hz), takes the newest targets (a Latest
// channel from the RT side), sends them as one group move when they
// changed, reads every position and the touch input back, and publishes
// them, stamped, on another Latest channel. The RT side fails the
// component when the device thread has failed or the newest reading is
// older than stale_s. Errors name the port and what happened.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "handeye/channel.hpp"
#include "handeye/devices.hpp"
#include "protocol.hpp"
#include "serial_port.hpp"
#include "servo_config.hpp"

namespace handeye::servo {

inline constexpr std::size_t kMaxJoints = 24;

/// What the device thread read back in one of its cycles.
struct Reading {
  std::int64_t stamp_ns = 0;  ///< CLOCK_MONOTONIC when the positions came
  std::uint32_t count = 0;
  double position[kMaxJoints] = {};  ///< rad
  double velocity[kMaxJoints] = {};  ///< rad/s, between the last two readings
  bool touch = false;
};

/// What the RT side asks for: a pulse width per joint (device units), and
/// the gripper.
struct Targets {
  std::uint32_t count = 0;
  double pw[kMaxJoints] = {};
  bool gripper_closed = false;
};

class ServoHardware : public Hardware, public TouchSensor, public Gripper {
 public:
  explicit ServoHardware(Family family) : family_(family) {}
  ~ServoHardware() override;

  Result check_params(Params& p) override;
  Result on_configure(Params& p) override;
  Result on_activate() override;
  Result on_deactivate() override;
  Result on_cleanup() override;

  std::span<const JointInfo> joints() const noexcept override { return joints_; }
  ReturnType read(const CycleContext& ctx, std::span<JointState> state) noexcept override;
  ReturnType write(const CycleContext& ctx, std::span<const double> target) noexcept override;
  TouchSensor* touch_sensor() noexcept override { return config_.has_touch ? this : nullptr; }
  Gripper* gripper() noexcept override { return config_.has_gripper ? this : nullptr; }
  std::string fault() const override;
  double reconnect_after_s() const noexcept override { return config_.reconnect_s; }
  Counters counters() const noexcept override;

  TouchState touch() const noexcept override { return touch_; }
  void command_gripper(bool close) noexcept override { gripper_closed_ = close; }
  bool gripper_closed() const noexcept override { return gripper_closed_; }

  /// The configuration and protocol in use (tests, handeye-bench servo).
  const ServoConfig& config() const noexcept { return config_; }
  /// The identity the controller gave at configure (its VER line, or the
  /// Maestro's error flags).
  const std::string& identity() const noexcept { return identity_; }

 private:
  enum class FaultCode : int { none = 0, timeout, bad_reply, gone, io, stale };
  /// One exchange with the device: the move (if `move`), the positions and
  /// the touch input; fills `out`. Device thread, or lifecycle thread while
  /// it is stopped.
  FaultCode exchange(const Targets* move, Reading& out);
  static FaultCode fault_of(IoStatus status) noexcept;
  void device_loop();
  void set_fault(FaultCode code, const std::string& text);
  void pulses_off();

  Family family_;
  ServoConfig config_;
  std::unique_ptr<Protocol> protocol_;
  SerialPort port_;
  std::string identity_;
  std::vector<JointInfo> joints_;
  std::vector<int> channels_;

  // Device thread.
  std::thread thread_;
  std::atomic<bool> running_{false};
  std::string tx_, rx_;  // preallocated buffers
  Targets sent_{};
  bool sent_any_ = false;
  Reading last_{};
  int consecutive_timeouts_ = 0;
  std::string exchange_error_;  // what the last malformed reply was
  std::string fault_text_;  // written before fault_ (release), read after it (acquire)

  // Between the threads.
  Latest<Targets> targets_;
  Latest<Reading> readings_;
  std::atomic<int> fault_{0};
  std::atomic<std::uint64_t> clamps_{0}, exchanges_{0}, timeouts_{0}, bad_replies_{0};

  // RT side.
  Targets rt_targets_{};
  TouchState touch_{};
  bool gripper_closed_ = false;
  std::int64_t stale_ns_ = 0;
};

}  // namespace handeye::servo
