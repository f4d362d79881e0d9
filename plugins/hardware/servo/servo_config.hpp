// A servo controller's configuration: the port, its rate, and each joint's
// calibration between radians (inside) and the device's pulse-width units
// (paper A Table I) and microseconds (on the wire).
//
//   joint angle (rad) = (pw - zero_pw) * rad_per_unit
//   pulse (us)        = pw * us_per_unit
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "handeye/component.hpp"
#include "handeye/params.hpp"
#include "handeye/result.hpp"
#include "protocol.hpp"

namespace handeye::servo {

enum class Family { ssc32, maestro };

struct JointCalibration {
  std::string name;
  int channel = 0;
  JointRole role = JointRole::arm;
  double min_pw = 0, max_pw = 0, zero_pw = 0;
  double us_per_unit = 1, rad_per_unit = 0;
  double speed_limit = 1.0;  ///< rad/s: the limiter's, and the controller's own

  double to_rad(double pw) const noexcept { return (pw - zero_pw) * rad_per_unit; }
  double to_pw(double rad) const noexcept { return zero_pw + rad / rad_per_unit; }
  double min_rad() const noexcept { return rad_per_unit > 0 ? to_rad(min_pw) : to_rad(max_pw); }
  double max_rad() const noexcept { return rad_per_unit > 0 ? to_rad(max_pw) : to_rad(min_pw); }
  /// The speed limit on the wire, microseconds per second.
  double speed_us_s() const noexcept {
    return speed_limit / (rad_per_unit < 0 ? -rad_per_unit : rad_per_unit) * us_per_unit;
  }
};

struct ServoConfig {
  Family family = Family::ssc32;
  std::string device;
  int baud = 9600;
  double rate_hz = 0;        ///< device thread; 0: the most the baud allows, at most 50
  int timeout_ms = 0;        ///< per reply; 0: from the baud
  int max_timeouts = 3;      ///< consecutive, before the component fails
  double stale_s = 0.25;     ///< the RT side fails when the newest reading is older
  bool pulses_off_on_fault = false;  ///< on_fault: off (else hold)
  double reconnect_s = 0;    ///< 0: only SIGHUP recovers it
  MaestroOptions maestro;
  std::vector<JointCalibration> joints;
  // Touch sensor: an input, and the value at or above which it is touched.
  bool has_touch = false;
  int touch_input = 0;
  double touch_threshold = 0.5;
  bool touch_invert = false;
  // Gripper: a channel and its open and closed pulse widths (device units).
  bool has_gripper = false;
  int gripper_channel = 0;
  double gripper_open_pw = 0, gripper_closed_pw = 0, gripper_us_per_unit = 1;

  /// Bytes each way in one device cycle (a group move of every joint, the
  /// position query and its reply, the touch input), and the most cycles a
  /// second the baud rate carries (10 bits a byte).
  std::size_t bytes_per_cycle(const Protocol& p) const;
  double max_rate_hz(const Protocol& p) const;
};

/// Reads the parameters of an `ssc32` or `maestro` component (the names in
/// docs/servo-controllers.md); every mistake goes to `p` as file:line: key.
ServoConfig read_servo_config(Family family, Params& p);

std::unique_ptr<Protocol> make_protocol(const ServoConfig& c);

}  // namespace handeye::servo
