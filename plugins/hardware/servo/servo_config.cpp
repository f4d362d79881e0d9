#include "servo_config.hpp"

#include <algorithm>
#include <set>

#include "serial_port.hpp"

namespace handeye::servo {

std::unique_ptr<Protocol> make_protocol(const ServoConfig& c) {
  if (c.family == Family::ssc32) return make_ssc32();
  return make_maestro(c.maestro);
}

std::size_t ServoConfig::bytes_per_cycle(const Protocol& p) const {
  std::vector<ChannelTarget> targets;
  std::vector<int> channels;
  for (const JointCalibration& j : joints) {
    targets.push_back({j.channel, 2500, family == Family::ssc32 ? j.speed_us_s() : 0});
    channels.push_back(j.channel);
  }
  if (has_gripper) targets.push_back({gripper_channel, 2500, 0});
  std::string bytes;
  p.group_move(targets, bytes);
  p.position_query(channels, bytes);
  std::size_t n = bytes.size() + p.position_reply_size(channels.size());
  if (has_touch) {
    std::string q;
    p.input_query(touch_input, q);
    n += q.size() + p.input_reply_size();
  }
  return n;
}

double ServoConfig::max_rate_hz(const Protocol& p) const {
  const std::size_t n = bytes_per_cycle(p);
  return n == 0 ? 0.0 : baud / 10.0 / static_cast<double>(n);
}

namespace {

JointRole role_of(Params& p, const std::string& key) {
  const std::string r = p.string(key, "arm");
  if (r == "arm") return JointRole::arm;
  if (r == "head_pan") return JointRole::head_pan;
  if (r == "head_tilt") return JointRole::head_tilt;
  if (r == "other") return JointRole::other;
  if (r == "gripper") {
    p.fail(key, "the gripper is not a joint: give it under 'gripper:' (channel, open_pw, closed_pw)");
  } else {
    p.fail(key, "'" + r + "' is not one of arm, head_pan, head_tilt, other");
  }
  return JointRole::other;
}

}  // namespace

ServoConfig read_servo_config(Family family, Params& p) {
  ServoConfig c;
  c.family = family;
  const bool ssc32 = family == Family::ssc32;
  c.device = p.string("device", "");
  if (c.device.empty()) p.fail("device", "missing: the controller's serial port (/dev/serial/by-id/...)");
  c.baud = static_cast<int>(p.integer("baud", ssc32 ? 9600 : 115200, 1, 4'000'000));
  if (p.has("baud") && !SerialPort::baud_supported(c.baud)) {
    p.fail("baud", "must be one of 9600, 19200, 38400, 57600, 115200, 230400");
  }
  c.rate_hz = p.number("rate_hz", 0.0, 0.0, 1000.0);
  c.timeout_ms = static_cast<int>(p.integer("timeout_ms", 0, 0, 10'000));
  c.max_timeouts = static_cast<int>(p.integer("max_timeouts", 3, 1, 1000));
  c.stale_s = p.number("stale_s", 0.25, 0.001, 60.0);
  const std::string on_fault = p.string("on_fault", "hold");
  if (on_fault == "off") {
    c.pulses_off_on_fault = true;
  } else if (on_fault != "hold") {
    p.fail("on_fault", "'" + on_fault + "' is not one of hold, off");
  }
  c.reconnect_s = p.number("reconnect_s", 0.0, 0.0, 3600.0);
  if (!ssc32) {
    const std::string framing = p.string("protocol", "compact");
    if (framing == "pololu") {
      c.maestro.pololu = true;
    } else if (framing != "compact") {
      p.fail("protocol", "'" + framing + "' is not one of compact, pololu");
    }
    c.maestro.device_number = static_cast<int>(p.integer("device_number", 12, 0, 127));
    c.maestro.crc = p.boolean("crc", false);
    c.maestro.multi_target = p.boolean("multi_target", false);
    c.maestro.channels = static_cast<int>(p.integer("channels", 24, 6, 24));
  }
  const int max_channel = ssc32 ? 31 : c.maestro.channels - 1;

  const std::size_t n = p.items("joints");
  if (n == 0) p.fail("joints", "missing: a list of joints (name, channel, min_pw, max_pw, zero_pw, us_per_unit, rad_per_unit)");
  std::set<int> channels;
  std::set<std::string> names;
  for (std::size_t i = 0; i < n; ++i) {
    const std::string k = "joints[" + std::to_string(i) + "].";
    JointCalibration j;
    j.name = p.string(k + "name", "");
    if (j.name.empty()) {
      p.fail(k + "name", "missing");
    } else if (!names.insert(j.name).second) {
      p.fail(k + "name", "'" + j.name + "' is used twice");
    }
    if (!p.has(k + "channel")) p.fail(k + "channel", "missing");
    j.channel = static_cast<int>(p.integer(k + "channel", 0, 0, max_channel));
    if (p.has(k + "channel") && !channels.insert(j.channel).second) {
      p.fail(k + "channel", "channel " + std::to_string(j.channel) + " is used twice");
    }
    j.role = role_of(p, k + "role");
    for (const char* req : {"min_pw", "max_pw", "zero_pw", "us_per_unit", "rad_per_unit"}) {
      if (!p.has(k + req)) p.fail(k + req, "missing");
    }
    j.min_pw = p.number(k + "min_pw", 0, 0, 1e5);
    j.max_pw = p.number(k + "max_pw", 0, 0, 1e5);
    j.zero_pw = p.number(k + "zero_pw", 0, -1e5, 1e5);
    j.us_per_unit = p.number(k + "us_per_unit", 1, 1e-3, 1e3);
    j.rad_per_unit = p.number(k + "rad_per_unit", 0, -1, 1);
    j.speed_limit = p.number(k + "speed_limit", 1.0, 1e-3, 100.0);
    if (p.has(k + "max_pw") && p.has(k + "min_pw") && !(j.max_pw > j.min_pw)) {
      p.fail(k + "max_pw", "must be above min_pw (" + std::to_string(j.min_pw) + ")");
    }
    if (p.has(k + "rad_per_unit") && j.rad_per_unit == 0) p.fail(k + "rad_per_unit", "must not be 0");
    if (j.max_pw > j.min_pw && j.us_per_unit > 0) {
      // What the controller can send: SSC-32 500-2500 us; Maestro 64-4000.
      const double lo = ssc32 ? 500 : 64, hi = ssc32 ? 2500 : 4000;
      if (j.min_pw * j.us_per_unit < lo || j.max_pw * j.us_per_unit > hi) {
        p.fail(k + "max_pw", "[min_pw, max_pw] x us_per_unit is [" +
                                 std::to_string(j.min_pw * j.us_per_unit) + ", " +
                                 std::to_string(j.max_pw * j.us_per_unit) + "] us, outside the controller's " +
                                 std::to_string(static_cast<int>(lo)) + "-" + std::to_string(static_cast<int>(hi)) + " us");
      }
    }
    c.joints.push_back(j);
  }

  if (p.has("touch.input")) {
    c.has_touch = true;
    if (ssc32) {
      const std::string in = p.string("touch.input", "A");
      if (in.size() != 1 || in[0] < 'A' || in[0] > 'D') {
        p.fail("touch.input", "'" + in + "' is not one of the SSC-32's inputs A, B, C, D");
      } else {
        c.touch_input = in[0] - 'A';
      }
      c.touch_threshold = p.number("touch.threshold", 0.5, 0, 1);
    } else {
      c.touch_input = static_cast<int>(p.integer("touch.input", 0, 0, max_channel));
      if (channels.count(c.touch_input) != 0) p.fail("touch.input", "channel is a joint's");
      c.touch_threshold = p.number("touch.threshold", 512, 0, 1023);
    }
    c.touch_invert = p.boolean("touch.invert", false);
  }
  if (p.has("gripper.channel")) {
    c.has_gripper = true;
    c.gripper_channel = static_cast<int>(p.integer("gripper.channel", 0, 0, max_channel));
    if (channels.count(c.gripper_channel) != 0) p.fail("gripper.channel", "channel is a joint's");
    for (const char* req : {"gripper.open_pw", "gripper.closed_pw"}) {
      if (!p.has(req)) p.fail(req, "missing");
    }
    c.gripper_open_pw = p.number("gripper.open_pw", 0, 0, 1e5);
    c.gripper_closed_pw = p.number("gripper.closed_pw", 0, 0, 1e5);
    c.gripper_us_per_unit = p.number("gripper.us_per_unit", 1, 1e-3, 1e3);
  }

  // The rate the baud carries, said when it is asked for more.
  if (!c.joints.empty() && p.errors().empty()) {
    const auto proto = make_protocol(c);
    const double most = c.max_rate_hz(*proto);
    const double bytes = static_cast<double>(c.bytes_per_cycle(*proto));
    if (c.rate_hz == 0) {
      c.rate_hz = std::min(50.0, 0.8 * most);
    } else if (c.rate_hz > 0.8 * most) {
      p.fail("rate_hz", std::to_string(c.rate_hz) + " Hz needs " +
                            std::to_string(static_cast<int>(bytes * c.rate_hz * 10)) +
                            " baud; at " + std::to_string(c.baud) + " baud at most " +
                            std::to_string(static_cast<int>(0.8 * most)) + " Hz (80% of the line)");
    }
    if (c.stale_s < 2.0 / c.rate_hz) {
      p.fail("stale_s", std::to_string(c.stale_s) + " s is under two device cycles at " +
                            std::to_string(c.rate_hz) + " Hz: every reading would look stale");
    }
    if (c.timeout_ms == 0) {
      // Twice a whole cycle's bytes on the line, and 20 ms for the device.
      c.timeout_ms = 20 + static_cast<int>(2000.0 * bytes * 10 / c.baud);
    }
  }
  return c;
}

}  // namespace handeye::servo
