// The servo-controller driver: wire bytes against the reference's examples,
// the joint calibration, configuration errors, and the real driver against
// the emulated SSC-32 and Maestro on a pseudo-terminal (limits on the wire,
// unplug and replug, silence, garbage, the touch input).
#include <gtest/gtest.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <random>
#include <string>
#include <thread>

#include "config.hpp"
#include "protocol.hpp"
#include "servo_emulator.hpp"
#include "servo_hardware.hpp"

namespace handeye::servo {
namespace {

std::string bytes(std::initializer_list<int> b) {
  std::string s;
  for (int v : b) s += static_cast<char>(v);
  return s;
}

TEST(ServoProtocol, Ssc32BytesAreTheReferencesExamples) {
  auto p = make_ssc32();
  std::string out;
  p->group_move(std::vector<ChannelTarget>{{0, 1500, 0}, {5, 2000, 300}}, out);
  EXPECT_EQ(out, "#0P1500#5P2000S300\r") << "one line: one group move";
  out.clear();
  p->group_move(std::vector<ChannelTarget>{{3, 0, 0}}, out);
  EXPECT_EQ(out, "#3P0\r") << "pulses off";
  out.clear();
  p->group_move(std::vector<ChannelTarget>{{1, 9000, 0}, {2, 10, 0}}, out);
  EXPECT_EQ(out, "#1P2500#2P500\r") << "never outside 500-2500 us";
  out.clear();
  const int ch[] = {0, 1, 31};
  p->position_query(ch, out);
  EXPECT_EQ(out, "QP0QP1QP31\r");
  EXPECT_EQ(p->position_reply_size(3), 3u);
  double us[3];
  ASSERT_TRUE(p->decode_positions(bytes({150, 50, 250}), us));
  EXPECT_EQ(us[0], 1500.0) << "1500 us -> 150";
  EXPECT_EQ(us[1], 500.0);
  EXPECT_FALSE(p->decode_positions(bytes({150, 255, 100}), us)) << "255 is no pulse width";
  EXPECT_FALSE(p->decode_positions(bytes({150, 100}), us)) << "short";
  out.clear();
  p->input_query(2, out);
  EXPECT_EQ(out, "C\r");
  double v = -1;
  EXPECT_TRUE(p->decode_input("1", v));
  EXPECT_EQ(v, 1.0);
  EXPECT_FALSE(p->decode_input("x", v));
  out.clear();
  p->identity_query(out);
  EXPECT_EQ(out, "VER\r");
  EXPECT_EQ(p->describe_identity("SSC32-V2.50USB\r"), "SSC32-V2.50USB");
}

TEST(ServoProtocol, MaestroBytesAreTheReferencesExamples) {
  auto p = make_maestro({});
  std::string out;
  p->group_move(std::vector<ChannelTarget>{{0, 1500, 0}}, out);
  EXPECT_EQ(out, bytes({0x84, 0x00, 0x70, 0x2E})) << "1500 us = 6000 quarter-us";
  out.clear();
  p->group_move(std::vector<ChannelTarget>{{2, 0, 0}}, out);
  EXPECT_EQ(out, bytes({0x84, 0x02, 0x00, 0x00})) << "0: pulses off";
  out.clear();
  p->set_speed(1, 250.0, out);  // 250 us/s = 10 units of 0.25 us per 10 ms
  EXPECT_EQ(out, bytes({0x87, 0x01, 0x0A, 0x00}));
  out.clear();
  const int ch[] = {4};
  p->position_query(ch, out);
  EXPECT_EQ(out, bytes({0x90, 0x04}));
  double us[1];
  ASSERT_TRUE(p->decode_positions(bytes({0x70, 0x17}), us));  // 6000 = 0x1770
  EXPECT_EQ(us[0], 1500.0);
  out.clear();
  p->identity_query(out);
  EXPECT_EQ(out, bytes({0xA1}));

  EXPECT_EQ(maestro_crc7(bytes({0x83, 0x01})), 0x17) << "the reference's CRC-7 example";
  MaestroOptions pololu;
  pololu.pololu = true;
  pololu.crc = true;
  auto q = make_maestro(pololu);
  out.clear();
  q->group_move(std::vector<ChannelTarget>{{0, 1500, 0}}, out);
  const std::string frame = bytes({0xAA, 0x0C, 0x04, 0x00, 0x70, 0x2E});
  EXPECT_EQ(out, frame + static_cast<char>(maestro_crc7(frame)));
  MaestroOptions multi;
  multi.multi_target = true;
  auto m = make_maestro(multi);
  out.clear();
  m->group_move(std::vector<ChannelTarget>{{3, 1500, 0}, {4, 1000, 0}}, out);
  EXPECT_EQ(out, bytes({0x9F, 0x02, 0x03, 0x70, 0x2E, 0x20, 0x1F})) << "contiguous: one 0x9F";
  EXPECT_EQ(maestro_speed_units(24.0), 1) << "at least one unit";
  EXPECT_EQ(maestro_speed_units(0), 0);
}

TEST(ServoCalibration, RadiansAndPulseWidthsRoundTripAndSignedUnitsKeepLimitsOrdered) {
  JointCalibration j;
  j.min_pw = 430;
  j.max_pw = 674;
  j.zero_pw = 458.6;
  j.rad_per_unit = -0.35 * M_PI / 180;
  j.us_per_unit = 2.5;
  EXPECT_LT(j.min_rad(), j.max_rad());
  EXPECT_NEAR(j.max_rad(), (430 - 458.6) * j.rad_per_unit, 1e-12);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> pw(430, 674);
  for (int i = 0; i < 1000; ++i) {
    const double u = pw(rng);
    EXPECT_NEAR(j.to_pw(j.to_rad(u)), u, 1e-9);
  }
  j.speed_limit = 1.0;
  EXPECT_NEAR(j.speed_us_s(), 1.0 / (0.35 * M_PI / 180) * 2.5, 1e-9);
}

// A configuration around one component's params, through the daemon's
// parser, so that errors carry file:line.
Params params_of(const std::string& plugin, const std::string& params_yaml) {
  const std::string text = "components:\n  - name: arm\n    plugin: " + plugin +
                           "\n    kind: hardware\n    params:\n" + params_yaml;
  auto c = parse_config(text, "robot.yaml");
  EXPECT_TRUE(c.ok()) << (c.ok() ? "" : c.error());
  return c.ok() ? c.value().components[0].params : Params();
}

std::string joints_yaml(int n = 3) {
  std::string s = "      joints:\n";
  const char* names[] = {"J1", "J2", "J3", "pan", "tilt"};
  for (int i = 0; i < n; ++i) {
    s += std::string("        - {name: ") + names[i] + ", channel: " + std::to_string(i) +
         ", min_pw: 430, max_pw: 674, zero_pw: 552, us_per_unit: 2.5, rad_per_unit: 0.0061}\n";
  }
  return s;
}

TEST(ServoConfig, EveryMistakeNamesFileLineAndKey) {
  Params p = params_of("ssc32",
                       "      device: /dev/null\n      baud: 12345\n      on_fault: explode\n"
                       "      joints:\n"
                       "        - name: J1\n          channel: 0\n          min_pw: 600\n          max_pw: 500\n"
                       "          zero_pw: 552\n          us_per_unit: 2.5\n          rad_per_unit: 0.0061\n"
                       "        - name: J1\n          channel: 0\n          role: gripper\n"
                       "      touch:\n        input: E\n");
  ServoHardware hw(Family::ssc32);
  const Result r = hw.on_configure(p);
  ASSERT_FALSE(r.ok());
  const std::string& e = r.message();
  const std::string k = "components.arm.params.";
  for (const std::string& want :
       {"robot.yaml:7: " + k + "baud: must be one of 9600",
        "robot.yaml:8: " + k + "on_fault: 'explode' is not one of hold, off",
        "robot.yaml:13: " + k + "joints[0].max_pw: must be above min_pw",
        "robot.yaml:17: " + k + "joints[1].name: 'J1' is used twice",
        "robot.yaml:18: " + k + "joints[1].channel: channel 0 is used twice",
        "robot.yaml:19: " + k + "joints[1].role: the gripper is not a joint",
        k + "joints[1].min_pw: missing",
        "robot.yaml:21: " + k + "touch.input: 'E' is not one of the SSC-32's inputs A, B, C, D"}) {
    EXPECT_NE(e.find(want), std::string::npos) << "missing: " << want << "\nin:\n" << e;
  }
}

TEST(ServoConfig, ARateTheBaudCannotCarryIsRefusedWithWhatItAllows) {
  Params p = params_of("ssc32", "      device: /dev/null\n      baud: 9600\n      rate_hz: 100\n" + joints_yaml(5));
  ServoHardware hw(Family::ssc32);
  const Result r = hw.on_configure(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("rate_hz: 100"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("at 9600 baud at most"), std::string::npos) << r.message();
}

TEST(ServoConfig, AMissingPortIsAnErrorNamingIt) {
  Params p = params_of("ssc32", "      device: /dev/serial/by-id/no-such-controller\n" + joints_yaml());
  ServoHardware hw(Family::ssc32);
  const Result r = hw.on_configure(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("/dev/serial/by-id/no-such-controller: No such file or directory"),
            std::string::npos)
      << r.message();
}

// ---- Against the emulator ----------------------------------------------------

struct Bench {
  std::string link;
  std::unique_ptr<emulator::ServoEmulator> emu;
  ServoHardware hw;
  std::int64_t now_ns = 0;
  std::uint64_t cycle = 0;
  explicit Bench(Family f, const std::string& extra = "", bool pololu_crc = false)
      : hw(f) {
    link = ::testing::TempDir() + "/servo-" + std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    emulator::Options o;
    o.kind = f == Family::ssc32 ? emulator::Kind::ssc32 : emulator::Kind::maestro;
    o.link = link;
    o.crc = pololu_crc;
    o.initial_us = 1380;  // pw 552 at 2.5 us a unit: every joint at its zero
    o.input_channels = {5};
    emu = std::make_unique<emulator::ServoEmulator>(o);
    std::string error;
    EXPECT_TRUE(emu->start(error)) << error;
    // A loaded test machine can starve the device thread for a while: the
    // stale check is held to its own test.
    std::string yaml = "      device: " + link + "\n" + joints_yaml() + extra;
    if (extra.find("stale_s") == std::string::npos) yaml += "      stale_s: 5.0\n";
    if (pololu_crc) yaml += "      protocol: pololu\n      crc: true\n";
    Params p = params_of(f == Family::ssc32 ? "ssc32" : "maestro", yaml);
    const Result r = hw.on_configure(p);
    EXPECT_TRUE(r.ok()) << r.message();
  }
  ~Bench() { (void)hw.on_cleanup(); }
  bool activate() {
    const Result r = hw.on_activate();
    EXPECT_TRUE(r.ok()) << r.message();
    return r.ok();
  }
  // One RT cycle at about real time (the device thread runs on its own).
  ReturnType cycle_once(std::span<const double> target, std::span<JointState> state) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    timespec t{};
    clock_gettime(CLOCK_MONOTONIC, &t);
    CycleContext ctx{static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec, 2'000'000, cycle++};
    const ReturnType r = hw.read(ctx, state);
    if (r != ReturnType::ok) return r;
    return hw.write(ctx, target);
  }
  // Cycles until `done` or `seconds` pass; the last return.
  template <typename F>
  ReturnType run(double seconds, std::span<const double> target, std::span<JointState> state, F done) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    ReturnType r = ReturnType::ok;
    while (std::chrono::steady_clock::now() < end) {
      r = cycle_once(target, state);
      if (r != ReturnType::ok || done()) break;
    }
    return r;
  }
};

void drives_joints_to_their_targets(Family f, bool pololu_crc = false) {
  Bench b(f, "", pololu_crc);
  ASSERT_TRUE(b.activate());
  EXPECT_FALSE(b.hw.identity().empty());
  std::vector<JointState> state(3);
  const std::vector<double> target{0.3, -0.1, 0.5};
  const ReturnType r = b.run(5.0, target, state, [&] {
    return std::abs(state[0].position - 0.3) < 0.02 && std::abs(state[1].position + 0.1) < 0.02 &&
           std::abs(state[2].position - 0.5) < 0.02;
  });
  ASSERT_EQ(r, ReturnType::ok) << b.hw.fault();
  EXPECT_NEAR(state[0].position, 0.3, 0.02);
  EXPECT_NEAR(state[1].position, -0.1, 0.02);
  EXPECT_NEAR(state[2].position, 0.5, 0.02);
  // On the wire: pw = zero + rad / rad_per_unit, times 2.5 us.
  EXPECT_NEAR(b.emu->channel(0).target_us, (552 + 0.3 / 0.0061) * 2.5, f == Family::ssc32 ? 1.0 : 0.25);
  EXPECT_GT(b.hw.counters().exchanges, 5u);
}

TEST(ServoDriver, DrivesTheEmulatedSsc32) { drives_joints_to_their_targets(Family::ssc32); }
TEST(ServoDriver, DrivesTheEmulatedMaestro) { drives_joints_to_their_targets(Family::maestro); }
TEST(ServoDriver, DrivesTheEmulatedMaestroInPololuFramingWithCrc) {
  drives_joints_to_their_targets(Family::maestro, true);
}

TEST(ServoDriver, RandomTargetsNeverLeaveTheLimitsOnTheWire) {
  for (Family f : {Family::ssc32, Family::maestro}) {
    Bench b(f);
    ASSERT_TRUE(b.activate());
    std::vector<JointState> state(3);
    std::mt19937 rng(11);
    std::uniform_real_distribution<double> wild(-20, 20);
    std::vector<double> target(3);
    for (int i = 0; i < 300; ++i) {
      for (double& t : target) t = wild(rng);
      if (i % 50 == 7) target[1] = std::numeric_limits<double>::quiet_NaN();
      ASSERT_EQ(b.cycle_once(target, state), ReturnType::ok) << b.hw.fault();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    for (int c = 0; c < 3; ++c) {
      const auto ch = b.emu->channel(c);
      EXPECT_GT(ch.moves, 0u);
      EXPECT_GE(ch.min_sent_us, 430 * 2.5 - 1e-9) << "channel " << c;
      EXPECT_LE(ch.max_sent_us, 674 * 2.5 + 1e-9) << "channel " << c;
    }
    EXPECT_GT(b.hw.counters().clamps, 500u) << "the clamps are counted";
  }
}

TEST(ServoDriver, AnUnpluggedControllerFailsTheComponentNamingThePortAndReplugRecoversIt) {
  Bench b(Family::ssc32);
  ASSERT_TRUE(b.activate());
  std::vector<JointState> state(3);
  const std::vector<double> hold{0, 0, 0};
  ASSERT_EQ(b.run(0.2, hold, state, [] { return false; }), ReturnType::ok);
  b.emu->unplug();
  const ReturnType r = b.run(3.0, hold, state, [] { return false; });
  EXPECT_EQ(r, ReturnType::error);
  EXPECT_NE(b.hw.fault().find(b.link), std::string::npos) << b.hw.fault();
  EXPECT_NE(b.hw.fault().find("went away"), std::string::npos) << b.hw.fault();
  // What SIGHUP does: cleanup, configure, activate; the port is back.
  ASSERT_TRUE(b.hw.on_deactivate().ok());
  ASSERT_TRUE(b.hw.on_cleanup().ok());
  std::string error;
  ASSERT_TRUE(b.emu->replug(error)) << error;
  Params p = params_of("ssc32", "      device: " + b.link + "\n" + joints_yaml());
  const Result c = b.hw.on_configure(p);
  ASSERT_TRUE(c.ok()) << c.message();
  ASSERT_TRUE(b.activate());
  EXPECT_EQ(b.hw.fault(), "");
  const std::vector<double> target{0.2, 0.2, 0.2};
  EXPECT_EQ(b.run(5.0, target, state, [&] { return std::abs(state[0].position - 0.2) < 0.02; }),
            ReturnType::ok);
  EXPECT_NEAR(state[0].position, 0.2, 0.02);
}

TEST(ServoDriver, ASilentControllerFailsAfterMaxTimeoutsAndGarbageAsMalformed) {
  {
    Bench b(Family::maestro, "      max_timeouts: 3\n      timeout_ms: 30\n");
    ASSERT_TRUE(b.activate());
    std::vector<JointState> state(3);
    const std::vector<double> hold{0, 0, 0};
    b.emu->set_silent(true);
    EXPECT_EQ(b.run(3.0, hold, state, [] { return false; }), ReturnType::error);
    EXPECT_NE(b.hw.fault().find("3 replies in a row did not come in time"), std::string::npos) << b.hw.fault();
    EXPECT_GE(b.hw.counters().timeouts, 3u);
  }
  {
    Bench b(Family::ssc32, "      max_timeouts: 2\n");
    ASSERT_TRUE(b.activate());
    std::vector<JointState> state(3);
    const std::vector<double> hold{0, 0, 0};
    b.emu->set_garbage(true);
    EXPECT_EQ(b.run(3.0, hold, state, [] { return false; }), ReturnType::error);
    EXPECT_NE(b.hw.fault().find("replies in a row were malformed"), std::string::npos) << b.hw.fault();
    EXPECT_GE(b.hw.counters().bad_replies, 2u);
  }
}

TEST(ServoDriver, OnFaultOffTurnsThePulsesOff) {
  Bench b(Family::ssc32, "      on_fault: 'off'\n      max_timeouts: 1\n");
  ASSERT_TRUE(b.activate());
  std::vector<JointState> state(3);
  const std::vector<double> hold{0.1, 0.1, 0.1};
  ASSERT_EQ(b.run(0.3, hold, state, [] { return false; }), ReturnType::ok);
  b.emu->set_short_replies(true);
  EXPECT_EQ(b.run(3.0, hold, state, [] { return false; }), ReturnType::error);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  for (int c = 0; c < 3; ++c) EXPECT_EQ(b.emu->channel(c).offs, 1u) << "channel " << c;
}

TEST(ServoDriver, TheTouchInputIsTheTouchSensor) {
  for (Family f : {Family::ssc32, Family::maestro}) {
    Bench b(f, f == Family::ssc32 ? "      touch:\n        input: B\n"
                                  : "      touch:\n        input: 5\n        threshold: 600\n");
    ASSERT_TRUE(b.activate());
    ASSERT_NE(b.hw.touch_sensor(), nullptr);
    std::vector<JointState> state(3);
    const std::vector<double> hold{0, 0, 0};
    ASSERT_EQ(b.run(0.2, hold, state, [] { return false; }), ReturnType::ok);
    EXPECT_FALSE(b.hw.touch().contact);
    b.emu->set_input(f == Family::ssc32 ? 1 : 5, f == Family::ssc32 ? 1.0 : 700.0);
    EXPECT_EQ(b.run(2.0, hold, state, [&] { return b.hw.touch().contact; }), ReturnType::ok);
    EXPECT_TRUE(b.hw.touch().contact);
  }
}

TEST(ServoDriver, AStuckDeviceThreadIsSeenAsAStaleReading) {
  Bench b(Family::ssc32, "      baud: 115200\n      stale_s: 0.5\n      max_timeouts: 1000\n      timeout_ms: 5000\n");
  ASSERT_TRUE(b.activate());
  std::vector<JointState> state(3);
  const std::vector<double> hold{0, 0, 0};
  ASSERT_EQ(b.run(0.2, hold, state, [] { return false; }), ReturnType::ok);
  b.emu->set_silent(true);  // each query now waits 5 s
  EXPECT_EQ(b.run(3.0, hold, state, [] { return false; }), ReturnType::error);
  EXPECT_NE(b.hw.fault().find("no reading for over"), std::string::npos) << b.hw.fault();
}

}  // namespace
}  // namespace handeye::servo
