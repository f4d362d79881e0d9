// The real daemon binary: configuration errors, plugin listing, systemd
// notification, signal-driven shutdown, recovery on SIGHUP and the watchdog.
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>

#include <chrono>
#include <thread>

#include "handeye/version.hpp"
#include "support/child_process.hpp"
#include "support/test_paths.hpp"

namespace handeye {
namespace {

using namespace std::chrono_literals;

std::string daemon_path() { return test::bin_dir() + "/handeyed"; }

std::string write_config(const std::string& dir, const std::string& arm_extra,
                         const std::string& extra_components = "") {
  return test::write_file(dir, "handeyed.yaml",
                          "daemon:\n  plugin_path: [" + test::plugin_dir() + ", " +
                              test::test_plugin_dir() +
                              "]\n  stats_period_s: 0.5\n"
                              "executive:\n  period_s: 0.001\n  priority: 0\n"
                              "components:\n"
                              "  - name: arm\n    plugin: mock_hardware\n    kind: hardware\n"
                              "    params:\n      joints: [J1]\n      min_position: [-1]\n"
                              "      max_position: [1]\n      max_velocity: [1]\n" +
                              arm_extra +
                              "  - name: hold\n    plugin: hold\n    kind: behaviour\n" +
                              extra_components);
}

bool wait_for_text(const std::string& path, const std::string& needle,
                   std::chrono::milliseconds timeout) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    if (test::read_file(path).find(needle) != std::string::npos) return true;
    std::this_thread::sleep_for(10ms);
  }
  return false;
}

TEST(Handeyed, CheckConfigReportsFileLineKeyAndExits2) {
  const std::string dir = test::temp_dir("check");
  const std::string bad =
      test::write_file(dir, "bad.yaml", "executive:\n  period_s: 0.001\n  priorty: 80\n");
  std::string out;
  EXPECT_EQ(test::run_command({daemon_path(), "--check-config", bad}, out), 2);
  EXPECT_NE(out.find(bad + ":3: executive.priorty: unknown key"), std::string::npos) << out;

  EXPECT_EQ(test::run_command({daemon_path(), "--check-config",
                               test::source_dir() + "/etc/handeyed.yaml"},
                              out),
            0)
      << out;
  EXPECT_EQ(test::run_command({daemon_path(), "--config", bad}, out), 2) << out;
  EXPECT_EQ(test::run_command({daemon_path(), "--no-such-flag"}, out), 2);
}

TEST(Handeyed, CheckConfigChecksEachPluginsParametersWithoutItsDevice) {
  // The shipped robot configurations name devices that are not here; their
  // parameters are checked all the same, by the plugins' own check.
  std::string out;
  for (const char* f : {"/etc/robot-ssc32.yaml", "/etc/robot-maestro.yaml"}) {
    EXPECT_EQ(test::run_command({daemon_path(), "--check-config", test::source_dir() + f,
                                 "--plugin-path", test::plugin_dir()},
                                out),
              0)
        << f << ": " << out;
    EXPECT_NE(out.find("ok (2 components)"), std::string::npos) << out;
  }
  const std::string dir = test::temp_dir("check_servo");
  const std::string bad = test::write_file(
      dir, "arm.yaml",
      "components:\n  - name: arm\n    plugin: ssc32\n    kind: hardware\n    params:\n"
      "      device: /dev/nonexistent-controller\n      joints:\n"
      "        - {name: J1, channel: 40, min_pw: 430, max_pw: 535, zero_pw: 482,\n"
      "           us_per_unit: 2.5, rad_per_unit: 0.006, colour: red}\n");
  EXPECT_EQ(test::run_command({daemon_path(), "--check-config", bad, "--plugin-path", test::plugin_dir()}, out), 2)
      << out;
  EXPECT_NE(out.find(bad + ":8: components.arm.params.joints[0].channel: must be in [0, 31], got 40"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("joints[0].colour: unknown key"), std::string::npos) << out;
  EXPECT_EQ(out.find("nonexistent-controller:"), std::string::npos) << "the device is not opened: " << out;
}

TEST(Handeyed, CheckConfigReadsTheCamerasCalibrationFile) {
  // The shipped configuration with cameras: without its calibration file,
  // that is the one error; with one (handeye-calibrate's synthetic pair),
  // it is good, and no camera is opened.
  std::string out;
  const std::string shipped = test::source_dir() + "/etc/robot-uvc.yaml";
  EXPECT_EQ(test::run_command({daemon_path(), "--check-config", shipped, "--plugin-path", test::plugin_dir()}, out), 2)
      << out;
  EXPECT_EQ(out.rfind(shipped + ":", 0), 0u) << "file:line first: " << out;
  EXPECT_NE(out.find(": components.eyes.params.calibration: /etc/handeye/stereo.yaml: cannot be read"), std::string::npos)
      << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << "the only error: " << out;
  const std::string dir = test::temp_dir("check_uvc");
  ASSERT_EQ(test::run_command({test::bin_dir() + "/handeye-calibrate", "synthesize", "--out", dir, "--pairs", "1"}, out),
            0)
      << out;
  std::string text = test::read_file(shipped);
  const std::string from = "calibration: /etc/handeye/stereo.yaml";
  text.replace(text.find(from), from.size(), "calibration: " + dir + "/truth.yaml");
  // The synthetic pair is 640 x 480 and its file has no mount: given here.
  for (const char* size : {"width: 1024", "height: 768"}) {
    const std::string k = size;
    text.replace(text.find(k), k.size(), k[0] == 'w' ? "width: 640" : "height: 480");
  }
  const std::string depth = "      depth: none";
  text.insert(text.find(depth),
              "      head_base_in_root: {xyz: [-0.12, 0, 0.62], rpy: [0, 0, 0]}\n"
              "      left_in_head: {xyz: [0.03, 0.05, 0.04], rpy: [-1.5707963, 0, -1.5707963]}\n");
  const std::string good = test::write_file(dir, "robot-uvc.yaml", text);
  EXPECT_EQ(test::run_command({daemon_path(), "--check-config", good, "--plugin-path", test::plugin_dir()}, out), 0)
      << out;
  EXPECT_NE(out.find("ok (4 components)"), std::string::npos) << out;
}

TEST(Handeyed, ListPluginsShowsAcceptedAndRefused) {
  std::string out;
#if defined(HANDEYE_ADDRESS_SANITIZER)
  // --list-plugins loads and unloads every plugin; what OpenCV's libraries
  // (through uvc_stereo.so) allocate when loaded stays behind once they are
  // unloaded, and LeakSanitizer cannot name an unloaded module to suppress.
  setenv("ASAN_OPTIONS", "detect_leaks=0", 1);
#endif
  ASSERT_EQ(test::run_command({daemon_path(), "--list-plugins", "--plugin-path",
                               test::plugin_dir() + ":" + test::test_plugin_dir()},
                              out),
            0);
  EXPECT_NE(out.find("accepted  hardware   mock_hardware"), std::string::npos) << out;
  EXPECT_NE(out.find("accepted  behaviour  hold"), std::string::npos) << out;
  EXPECT_NE(out.find("refused   plugin " + test::test_plugin_dir() +
                     "/abi_major_mismatch.so refused: ABI major: expected " + std::to_string(kAbiMajor) + ", found 99"),
            std::string::npos)
      << out;
  // The default search path is next to the binary.
  ASSERT_EQ(test::run_command({daemon_path(), "--list-plugins"}, out), 0);
  EXPECT_NE(out.find(test::plugin_dir()), std::string::npos) << out;
  EXPECT_EQ(out.find("abi_"), std::string::npos) << "test plugins are not shipped: " << out;
}

TEST(Handeyed, NotifiesReadyAndStopsGracefullyOnSigterm) {
  for (int sig : {SIGTERM, SIGINT}) {
    const std::string dir = test::temp_dir("signal" + std::to_string(sig));
    const std::string cfg = write_config(dir, "");
    test::NotifySocket notify(dir + "/notify");
    test::ChildProcess child({daemon_path(), "--config", cfg}, {"NOTIFY_SOCKET=" + notify.path()},
                             dir + "/log");
    std::vector<std::string> seen;
    ASSERT_TRUE(notify.wait_for("READY=1", 10s, &seen)) << test::read_file(dir + "/log");
    ASSERT_TRUE(wait_for_text(dir + "/log", "cycles", 5s));
    child.signal(sig);
    ASSERT_TRUE(notify.wait_for("STOPPING=1", 10s, &seen));
    auto rc = child.wait(10s);
    ASSERT_TRUE(rc.has_value()) << "the daemon did not stop";
    EXPECT_EQ(*rc, 0) << test::read_file(dir + "/log");
    const std::string log = test::read_file(dir + "/log");
    EXPECT_NE(log.find("hold: finalized"), std::string::npos) << log;
    EXPECT_NE(log.find("arm: finalized"), std::string::npos) << log;
    EXPECT_LT(log.find("hold: finalized"), log.find("arm: finalized"))
        << "behaviours stop before the hardware they command";
  }
}

TEST(Handeyed, RunsWithoutRtPrivilegesWithAClearWarning) {
  const std::string dir = test::temp_dir("unprivileged");
  std::string cfg_text = test::read_file(write_config(dir, ""));
  const std::string from = "  priority: 0\n";
  cfg_text.replace(cfg_text.find(from), from.size(),
                   "  priority: 80\n  cpu: 0\n  lock_memory: true\n");
  const std::string cfg = test::write_file(dir, "handeyed.yaml", cfg_text);
  test::NotifySocket notify(dir + "/notify");
  ASSERT_EQ(chmod(notify.path().c_str(), 0777), 0);
  // An ordinary user: no RT priority and 64 KiB of lockable memory; as root,
  // the test drops to nobody (which also drops every capability).
  std::vector<std::string> argv = {"/usr/bin/prlimit", "--rtprio=0", "--memlock=65536"};
  if (getuid() == 0) {
    for (const char* a : {"/usr/bin/setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"}) {
      argv.push_back(a);
    }
  }
  for (const std::string& a : {daemon_path(), std::string("--config"), cfg}) argv.push_back(a);
  test::ChildProcess child(argv, {"NOTIFY_SOCKET=" + notify.path()}, dir + "/log");
  ASSERT_TRUE(notify.wait_for("READY=1", 10s)) << test::read_file(dir + "/log");
  ASSERT_TRUE(wait_for_text(dir + "/log", "cycles", 5s)) << test::read_file(dir + "/log");
  child.signal(SIGTERM);
  auto rc = child.wait(10s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0);
  const std::string log = test::read_file(dir + "/log");
  EXPECT_NE(log.find("warning: SCHED_FIFO priority 80 not granted"), std::string::npos) << log;
#if !defined(HANDEYE_ADDRESS_SANITIZER)
  // (AddressSanitizer intercepts mlockall and makes it succeed as a no-op.)
  EXPECT_NE(log.find("warning: mlockall not granted"), std::string::npos) << log;
#endif
}

TEST(Handeyed, RequiredPluginFailureExits1WithTheReason) {
  const std::string dir = test::temp_dir("required");
  const std::string cfg = write_config(
      dir, "", "  - name: x\n    plugin: abi_bad_magic\n    kind: hardware\n");
  std::string out;
  EXPECT_EQ(test::run_command({daemon_path(), "--config", cfg}, out), 1);
  EXPECT_NE(out.find("abi_bad_magic.so refused: magic: expected 0x45594548, found 0xdeadbeef"),
            std::string::npos)
      << out;
}

TEST(Handeyed, SighupRecoversAFailedComponent) {
  const std::string dir = test::temp_dir("sighup");
  const std::string cfg = write_config(dir, "      fault_after_reads: 200\n");
  test::NotifySocket notify(dir + "/notify");
  test::ChildProcess child({daemon_path(), "--config", cfg}, {"NOTIFY_SOCKET=" + notify.path()},
                           dir + "/log");
  ASSERT_TRUE(notify.wait_for("READY=1", 10s));
  ASSERT_TRUE(wait_for_text(dir + "/log", "arm: RT call failed", 10s))
      << test::read_file(dir + "/log");
  ASSERT_TRUE(wait_for_text(dir + "/log", "hold: deactivated because 'arm' stopped", 5s));
  child.signal(SIGHUP);
  ASSERT_TRUE(wait_for_text(dir + "/log", "arm: recovered", 10s)) << test::read_file(dir + "/log");
  child.signal(SIGTERM);
  auto rc = child.wait(10s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0);
}

TEST(Handeyed, WatchdogIsFedOnlyWhileTheRtLoopAdvances) {
  const std::string dir = test::temp_dir("watchdog");
  // The behaviour stalls the RT thread for 2 s after 500 updates.
  const std::string cfg = write_config(
      dir, "",
      "  - name: stall\n    plugin: test_behaviour\n    kind: behaviour\n"
      "    params:\n      stall_after_updates: 500\n      stall_s: 2.0\n");
  test::NotifySocket notify(dir + "/notify");
  test::ChildProcess child({daemon_path(), "--config", cfg},
                           {"NOTIFY_SOCKET=" + notify.path(), "WATCHDOG_USEC=200000"},
                           dir + "/log");
  ASSERT_TRUE(notify.wait_for("READY=1", 10s));
  ASSERT_TRUE(notify.wait_for("WATCHDOG=1", 5s)) << "fed while the loop runs";
  ASSERT_TRUE(wait_for_text(dir + "/log", "RT cycle counter stalled", 5s))
      << test::read_file(dir + "/log");
  // During the stall: no WATCHDOG=1 at all (drop what was queued before it).
  while (notify.receive(0ms)) {
  }
  int during = 0;
  const auto stall_seen = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - stall_seen < 700ms) {
    auto m = notify.receive(50ms);
    if (m && m->find("WATCHDOG=1") != std::string::npos) ++during;
  }
  EXPECT_EQ(during, 0) << "the watchdog must not be fed while the RT loop is stalled";
  // After the stall the loop advances again and the watchdog is fed again.
  EXPECT_TRUE(notify.wait_for("WATCHDOG=1", 10s));
  child.signal(SIGTERM);
  auto rc = child.wait(10s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0);
}

}  // namespace
}  // namespace handeye
