// The RT path allocates nothing and makes no system call but its sleep,
// after activation, through faults and recoveries: with the real plugins on
// the real RT thread.
#include <dirent.h>
#include <signal.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <functional>
#include <memory>
#include <fstream>
#include <sstream>
#include <thread>

#include "daemon.hpp"
#include "handeye/devices.hpp"
#include "common/goal_driver.hpp"
#include "support/alloc_counter.hpp"
#include "support/child_process.hpp"
#include "support/test_paths.hpp"

namespace handeye {
namespace {

using namespace std::chrono_literals;

std::string config_text(const std::string& arm_extra, const std::string& extra) {
  return "daemon:\n  plugin_path: [" + test::plugin_dir() + ", " + test::test_plugin_dir() +
         "]\n  stats_period_s: 0\nexecutive:\n  period_s: 0.001\ncomponents:\n"
         "  - name: arm\n    plugin: mock_hardware\n    kind: hardware\n    params:\n"
         "      joints: [J1, J2, J3]\n      min_position: [-1, -1, -1]\n"
         "      max_position: [1, 1, 1]\n      max_velocity: [1, 1, 1]\n" +
         arm_extra +
         "  - name: head\n    plugin: mock_hardware\n    kind: hardware\n    params:\n"
         "      joints: [pan, tilt]\n      min_position: [-1, -1]\n"
         "      max_position: [1, 1]\n      max_velocity: [1, 1]\n"
         "  - name: hold\n    plugin: hold\n    kind: behaviour\n" +
         extra;
}

long allocations_while_running(const std::string& arm_extra, const std::string& extra,
                               bool exercise_recovery) {
  auto cfg = parse_config(config_text(arm_extra, extra), "rt.yaml");
  EXPECT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  d.set_rt_thread_hooks([] { test::track_this_thread(true); },
                        [] { test::track_this_thread(false); });
  EXPECT_TRUE(d.start().ok());
  // Armed only now: activation is done.
  test::reset_alloc_count();
  test::arm_alloc_counter(true);
  const auto start_cycles = d.executive().cycles();
  const auto deadline = std::chrono::steady_clock::now() + 1500ms;
  int recoveries = 0;
  while (std::chrono::steady_clock::now() < deadline) {
    d.poll();
    if (exercise_recovery && d.component("arm")->state() == LifecycleState::error) {
      EXPECT_TRUE(d.recover("arm").ok());
      ++recoveries;
    }
    std::this_thread::sleep_for(2ms);
  }
  test::arm_alloc_counter(false);
  EXPECT_GT(d.executive().cycles(), start_cycles + 300) << "the RT loop must have run";
  if (exercise_recovery) {
    EXPECT_GE(recoveries, 2) << "the fault path must have been exercised";
  }
  d.stop();
  return test::alloc_count();
}

TEST(RtPath, NoAllocationAfterActivation) {
  EXPECT_EQ(allocations_while_running("", "", false), 0);
}

TEST(RtPath, NoAllocationThroughFaultAndRecovery) {
  EXPECT_EQ(allocations_while_running("      fault_after_reads: 200\n", "", true), 0);
}

std::string sim_config_text() {
  return "daemon:\n  plugin_path: [" + test::plugin_dir() +
         "]\n  stats_period_s: 0\nexecutive:\n  period_s: 0.001\ncomponents:\n"
         "  - name: robot\n    plugin: sim\n    kind: hardware\n    params:\n"
         "      world: " + test::source_dir() + "/etc/worlds/bottle.yaml\n"
         "  - name: hold\n    plugin: hold\n    kind: behaviour\n";
}

TEST(RtPath, SimulatedRobotStepsWithoutAllocating) {
  auto cfg = parse_config(sim_config_text(), "rt.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  d.set_rt_thread_hooks([] { test::track_this_thread(true); },
                        [] { test::track_this_thread(false); });
  ASSERT_TRUE(d.start().ok());
  test::reset_alloc_count();
  test::arm_alloc_counter(true);
  const auto start = d.executive().cycles();
  // Frames are triggered on the RT thread (20 per second) and rendered here.
  Hardware* hw = d.component("robot")->component()->as_hardware();
  StereoFrame frame;
  hw->stereo_camera()->prepare(frame);
  int frames = 0;
  const auto deadline = std::chrono::steady_clock::now() + 1200ms;
  while (std::chrono::steady_clock::now() < deadline) {
    if (hw->stereo_camera()->grab(frame, 100'000'000)) ++frames;
  }
  test::arm_alloc_counter(false);
  EXPECT_GT(d.executive().cycles(), start + 300);
  EXPECT_GE(frames, 10) << "the camera delivered frames meanwhile";
  d.stop();
  EXPECT_EQ(test::alloc_count(), 0);
}

// The shipped configuration's behaviours, running goals on the simulated
// robot with its eye and networks: babbling (samples to the trainers),
// tracking, exploring until it asks, a confirm handed on as a reach (which
// refuses: nothing is learned), grasp and release, a reach beyond the joint
// limits and the workspace survey. Goals are pushed and
// events read here, as the DDS bridge would.
std::string shipped_config_text(const std::string& state_dir) {
  std::string error;
  const std::string s =
      tools::in_process_config(test::source_dir(), test::plugin_dir(), state_dir, error);
  EXPECT_FALSE(s.empty()) << error;
  return s;
}

TEST(RtPath, HandEyeBehavioursRunTheirGoalsWithoutAllocating) {
  const std::string dir = test::temp_dir("rt-behaviours");
  auto cfg = parse_config(shipped_config_text(dir), test::source_dir() + "/etc/experiment.yaml");
  ASSERT_TRUE(cfg.ok()) << cfg.error();
  Daemon d(cfg.value(), cfg.value().plugin_path);
  d.set_rt_thread_hooks([] { test::track_this_thread(true); },
                        [] { test::track_this_thread(false); });
  ASSERT_TRUE(d.start().ok());
  tools::GoalDriver driver(d);
  driver.pump(1.0, [] { return false; });  // the first frames
  test::reset_alloc_count();
  test::arm_alloc_counter(true);
  const std::string stuck = driver.run_script(2);
  test::arm_alloc_counter(false);
  d.stop();
  const std::string said = driver.transcript();
  EXPECT_EQ(stuck, "") << "this step did not end in time\n" << said;
  EXPECT_EQ(test::alloc_count(), 0) << said;
  EXPECT_TRUE(driver.said(1, "babble: babbling done")) << said;
  EXPECT_TRUE(driver.said(2, "track: tracked for the time asked")) << said;
  EXPECT_TRUE(driver.said(3, "confirm or reject")) << "explore finds the table's ball\n" << said;
  EXPECT_TRUE(driver.said(4, "reach: accepted by reach") ||
              driver.said(4, "reach: the forward network has no model yet"))
      << "the confirm was handed on as a reach\n" << said;
  EXPECT_TRUE(driver.said(5, "grasp: grasped and lifted")) << said;
  EXPECT_TRUE(driver.said(6, "release: released")) << said;
  // The reach beyond the limits and the workspace survey ran their RT
  // parts (the networks of six samples know little: what they say varies).
  EXPECT_TRUE(driver.said(7, "reach: accepted by reach")) << said;
  EXPECT_TRUE(driver.said(8, "workspace: accepted by reach")) << said;
  EXPECT_TRUE(driver.said(8, "poses (16 a joint") || driver.said(8, "knows none of the joints' range"))
      << said;
  std::filesystem::remove_all(dir);
}

TEST(RtPath, GuardCatchesAnAllocatingBehaviour) {
  const long n = allocations_while_running(
      "", "  - name: greedy\n    plugin: test_behaviour\n    kind: behaviour\n"
          "    params:\n      allocate: true\n",
      false);
  EXPECT_GT(n, 300) << "the guard must see allocations on the RT thread";
}

// Finds the thread of `pid` named `name`.
int find_thread(pid_t pid, const std::string& name) {
  const std::string dir = "/proc/" + std::to_string(pid) + "/task";
  DIR* d = opendir(dir.c_str());
  if (d == nullptr) return -1;
  int found = -1;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] == '.') continue;
    std::ifstream comm(dir + "/" + e->d_name + "/comm");
    std::string c;
    std::getline(comm, c);
    if (c == name) found = std::atoi(e->d_name);
  }
  closedir(d);
  return found;
}

// `client`: a command-line client's arguments, started just before the
// trace (a goal for the behaviours to run through it).
void only_sleeps(const std::string& config, const std::string& name,
                 const std::vector<std::string>& client = {}) {
  const std::string strace = "/usr/bin/strace";
  ASSERT_EQ(access(strace.c_str(), X_OK), 0) << "strace is installed by tools/setup";
  const std::string dir = test::temp_dir("syscalls-" + name);
  const std::string cfg = test::write_file(dir, "rt.yaml", config);
  test::NotifySocket notify(dir + "/notify");
  test::ChildProcess daemon({test::bin_dir() + "/handeyed", "--config", cfg},
                            {"NOTIFY_SOCKET=" + notify.path()}, dir + "/log");
  ASSERT_TRUE(notify.wait_for("READY=1", 10s)) << test::read_file(dir + "/log");
  const int tid = find_thread(daemon.pid(), "handeye-rt");
  ASSERT_GT(tid, 0);
  std::unique_ptr<test::ChildProcess> cli;
  if (!client.empty()) {
    std::vector<std::string> argv = {test::bin_dir() + "/handeye"};
    argv.insert(argv.end(), client.begin(), client.end());
    const std::string xml = test::source_dir() + "/etc/cyclonedds.xml";
    cli = std::make_unique<test::ChildProcess>(
        argv, std::vector<std::string>{"HANDEYE_DDS_CONFIG=" + xml, "CYCLONEDDS_URI=file://" + xml},
        dir + "/client.log");
    std::this_thread::sleep_for(500ms);  // discovery; the goal is under way
  }
  std::string out;
  // Trace the RT thread alone for a second.
  test::run_command({"/usr/bin/timeout", "-s", "INT", "1", strace, "-qq", "-p",
                     std::to_string(tid), "-o", dir + "/trace"},
                    out, 20s);
  std::istringstream trace(test::read_file(dir + "/trace"));
  std::string line;
  int sleeps = 0;
  std::vector<std::string> others;
  while (std::getline(trace, line)) {
    if (line.rfind("clock_nanosleep(", 0) == 0) {
      ++sleeps;
    } else if (line.rfind("restart_syscall(", 0) == 0 || line.rfind("+++", 0) == 0 ||
               line.rfind("---", 0) == 0 || line.empty()) {
      // the attach interrupting a sleep; detach markers
    } else {
      others.push_back(line);
    }
  }
  EXPECT_GT(sleeps, 300) << "the trace must have seen the loop: " << out;
  EXPECT_TRUE(others.empty()) << "RT thread made other system calls, first: " << others.front();
  if (cli) {
    const auto rc = cli->wait(30s);
    EXPECT_TRUE(rc.has_value() && *rc == 0) << test::read_file(dir + "/client.log");
  }
  daemon.signal(SIGTERM);
  auto rc = daemon.wait(10s);
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0);
}

TEST(RtPath, OnlySystemCallIsTheSleep) { only_sleeps(config_text("", ""), "mock"); }

TEST(RtPath, OnlySystemCallIsTheSleepWithTheSimulator) { only_sleeps(sim_config_text(), "sim"); }

TEST(RtPath, OnlySystemCallIsTheSleepWhileTheShippedBehavioursBabble) {
  // DDS on a domain of this test's own (loopback), and a babble goal from
  // the client: moves, saccades, samples to the trainers, events.
  const std::string dir = test::temp_dir("syscalls-babble-state");
  const std::string domain = std::to_string(130 + getpid() % 20);  // 130-149 (tests/CMakeLists.txt)
  std::string error;
  const std::string config = tools::in_process_config(
      test::source_dir(), test::plugin_dir(), dir, error,
      {{"  enabled: false\n", "  enabled: true\n"},
       {"config: cyclonedds.xml", "config: " + test::source_dir() + "/etc/cyclonedds.xml"},
       {"  domain: 0\n", "  domain: " + domain + "\n"}});
  ASSERT_FALSE(config.empty()) << error;
  only_sleeps(config, "babble", {"--domain", domain, "--timeout", "30", "babble", "8"});
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace handeye
