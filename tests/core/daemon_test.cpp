#include "daemon.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <functional>
#include <thread>

#include "support/test_paths.hpp"

namespace handeye {
namespace {

const char* const kArm = R"(
  - name: arm
    plugin: mock_hardware
    kind: hardware
    params:
      joints: [J1, J2]
      min_position: [-1, -1]
      max_position: [1, 1]
      max_velocity: [1, 1]
      initial_position: [0.25, -0.5]
)";

const char* const kHold = R"(
  - name: hold
    plugin: hold
    kind: behaviour
)";

std::string config_text(const std::string& components, double timeout_s = 2.0) {
  return "daemon:\n  plugin_path: [" + test::plugin_dir() + ", " + test::test_plugin_dir() +
         "]\n  transition_timeout_s: " + std::to_string(timeout_s) +
         "\n  stats_period_s: 0\nexecutive:\n  period_s: 0.001\ncomponents:" + components;
}

DaemonConfig config(const std::string& components, double timeout_s = 2.0) {
  auto c = parse_config(config_text(components, timeout_s), "test.yaml");
  EXPECT_TRUE(c.ok()) << c.error();
  return c.ok() ? c.value() : DaemonConfig{};
}

bool eventually(Daemon& d, const std::function<bool()>& pred,
                std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    d.poll();
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

LifecycleState state(Daemon& d, const std::string& name) {
  ManagedComponent* c = d.component(name);
  return c != nullptr ? c->state() : LifecycleState::finalized;
}

TEST(Daemon, StartsRunsAndStops) {
  DaemonConfig cfg = config(std::string(kArm) + kHold);
  Daemon d(cfg, cfg.plugin_path);
  ASSERT_TRUE(d.start().ok());
  EXPECT_EQ(state(d, "arm"), LifecycleState::active);
  EXPECT_EQ(state(d, "hold"), LifecycleState::active);
  EXPECT_TRUE(eventually(d, [&] { return d.executive().cycles() > 20; }));
  d.stop();
  EXPECT_EQ(state(d, "arm"), LifecycleState::finalized);
  EXPECT_EQ(state(d, "hold"), LifecycleState::finalized);
  EXPECT_FALSE(d.executive().running());
}

TEST(Daemon, HardwareFaultStopsDependentsAndRecoversWithoutRestart) {
  std::string arm = kArm;
  arm += "      fault_after_reads: 30\n";
  DaemonConfig cfg = config(arm + kHold);
  Daemon d(cfg, cfg.plugin_path);
  ASSERT_TRUE(d.start().ok());
  ASSERT_TRUE(eventually(d, [&] { return state(d, "arm") == LifecycleState::error; }));
  EXPECT_EQ(state(d, "hold"), LifecycleState::inactive) << "the dependent is deactivated";
  EXPECT_NE(d.component("arm")->last_error().find("RT call returned error"), std::string::npos);
  const auto cycles = d.executive().cycles();
  EXPECT_TRUE(eventually(d, [&] { return d.executive().cycles() > cycles + 10; }))
      << "the RT loop keeps running";

  ASSERT_TRUE(d.recover("arm").ok());
  EXPECT_EQ(state(d, "arm"), LifecycleState::active);
  EXPECT_EQ(state(d, "hold"), LifecycleState::active) << "the dependent comes back with it";
  // The mock faults again after 30 reads: recovery is repeatable.
  ASSERT_TRUE(eventually(d, [&] { return state(d, "arm") == LifecycleState::error; }));
  d.recover_all();
  EXPECT_EQ(state(d, "arm"), LifecycleState::active);
}

TEST(Daemon, BehaviourFaultIsIsolated) {
  DaemonConfig cfg = config(std::string(kArm) + R"(
  - name: flaky
    plugin: test_behaviour
    kind: behaviour
    params:
      fail_after_updates: 10
  - name: hold
    plugin: hold
    kind: behaviour
)");
  Daemon d(cfg, cfg.plugin_path);
  ASSERT_TRUE(d.start().ok());
  ASSERT_TRUE(eventually(d, [&] { return state(d, "flaky") == LifecycleState::error; }));
  EXPECT_EQ(state(d, "arm"), LifecycleState::active);
  EXPECT_EQ(state(d, "hold"), LifecycleState::active);
  ASSERT_TRUE(d.recover("flaky").ok());
  EXPECT_EQ(state(d, "flaky"), LifecycleState::active);
}

TEST(Daemon, ReloadReplacesThePluginInstanceInPlace) {
  DaemonConfig cfg = config(std::string(kArm) + kHold);
  Daemon d(cfg, cfg.plugin_path);
  ASSERT_TRUE(d.start().ok());
  Result r = d.reload("arm");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(state(d, "arm"), LifecycleState::active);
  EXPECT_EQ(state(d, "hold"), LifecycleState::active) << "its dependent comes back too";
  const auto cycles = d.executive().cycles();
  EXPECT_TRUE(eventually(d, [&] { return d.executive().cycles() > cycles + 10; }));
  ASSERT_TRUE(d.reload("hold").ok());
  EXPECT_EQ(state(d, "hold"), LifecycleState::active);
  EXPECT_FALSE(d.reload("nothing").ok());
}

TEST(Daemon, ReloadPicksUpTheNewFileFromDisk) {
  namespace fs = std::filesystem;
  const std::string dir = test::temp_dir("reload");
  const fs::path probe = fs::path(dir) / "reload_probe.so";
  fs::copy_file(test::test_plugin_dir() + "/abi_reload_v1.so", probe);
  auto parsed = parse_config("daemon:\n  plugin_path: [" + dir +
                                 "]\ncomponents:\n  - name: probe\n    plugin: reload_probe\n"
                                 "    kind: hardware\n",
                             "reload.yaml");
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  Daemon d(parsed.value(), parsed.value().plugin_path);
  ASSERT_TRUE(d.start().ok());
  EXPECT_EQ(d.component("probe")->plugin().version, "1.0");
  // Install the new build the way a package manager does: write beside, rename over.
  fs::copy_file(test::test_plugin_dir() + "/abi_reload_v2.so", fs::path(dir) / "new.so");
  fs::rename(fs::path(dir) / "new.so", probe);
  Result r = d.reload("probe");
  ASSERT_TRUE(r.ok()) << r.message();
  EXPECT_EQ(d.component("probe")->plugin().version, "2.0");
  EXPECT_EQ(state(d, "probe"), LifecycleState::active);
}

TEST(Daemon, OptionalComponentFailuresAreReportedAndTheDaemonCarriesOn) {
  DaemonConfig cfg = config(std::string(kArm) + R"(
  - name: missing
    plugin: no_such_plugin
    kind: hardware
    required: false
  - name: wrong_kind
    plugin: hold
    kind: hardware
    required: false
  - name: exploding
    plugin: abi_throwing_factory
    kind: hardware
    required: false
  - name: refused
    plugin: abi_major_mismatch
    kind: hardware
    required: false
  - name: slow
    plugin: test_behaviour
    kind: behaviour
    required: false
    params:
      configure_sleep_s: 1.0
  - name: failing
    plugin: test_behaviour
    kind: behaviour
    required: false
    params:
      fail_configure: true
  - name: bad_param
    plugin: test_behaviour
    kind: behaviour
    required: false
    params:
      no_such_param: 3
  - name: hold
    plugin: hold
    kind: behaviour
)",
                            0.2);
  Daemon d(cfg, cfg.plugin_path);
  ASSERT_TRUE(d.start().ok());
  EXPECT_EQ(d.component("missing"), nullptr);
  EXPECT_EQ(d.component("wrong_kind"), nullptr);
  EXPECT_EQ(d.component("exploding"), nullptr);
  EXPECT_EQ(d.component("refused"), nullptr);
  EXPECT_EQ(state(d, "slow"), LifecycleState::error);
  EXPECT_EQ(state(d, "failing"), LifecycleState::unconfigured);
  EXPECT_EQ(state(d, "bad_param"), LifecycleState::unconfigured);
  EXPECT_NE(d.component("bad_param")->last_error().find(
                "test.yaml:51: components.bad_param.params.no_such_param: unknown key"),
            std::string::npos)
      << d.component("bad_param")->last_error();
  EXPECT_EQ(state(d, "arm"), LifecycleState::active);
  EXPECT_EQ(state(d, "hold"), LifecycleState::active);
  EXPECT_TRUE(eventually(d, [&] { return d.executive().cycles() > 10; }));
}

TEST(Daemon, SimulatedRobotRunsFasterThanRealTime) {
  auto parsed = parse_config(
      "daemon:\n  plugin_path: [" + test::plugin_dir() + "]\n  stats_period_s: 0\n"
      "executive:\n  period_s: 0.001\n  time_scale: 0\n"
      "components:\n  - name: robot\n    plugin: sim\n    kind: hardware\n"
      "    params:\n      camera.width: 64\n      camera.height: 48\n"
      "  - name: hold\n    plugin: hold\n    kind: behaviour\n",
      test::source_dir() + "/etc/handeyed-test.yaml");
  ASSERT_TRUE(parsed.ok()) << parsed.error();
  Daemon d(parsed.value(), parsed.value().plugin_path);
  ASSERT_TRUE(d.start().ok());
  const auto wall = std::chrono::steady_clock::now();
  EXPECT_TRUE(eventually(d, [&] { return d.executive().cycles() > 5000; }, std::chrono::seconds(4)))
      << "five seconds of executive time";
  EXPECT_LT(std::chrono::steady_clock::now() - wall, std::chrono::seconds(4));
  EXPECT_EQ(state(d, "robot"), LifecycleState::active);
  EXPECT_EQ(state(d, "hold"), LifecycleState::active);
  EXPECT_EQ(d.executive().overruns(), 0u) << "virtual time never runs late";
}

TEST(Daemon, RequiredComponentFailureRefusesToStart) {
  for (const char* broken : {"no_such_plugin", "abi_bad_hash", "abi_throwing_factory"}) {
    DaemonConfig cfg = config(std::string(kArm) + "\n  - name: broken\n    plugin: " + broken +
                              "\n    kind: hardware\n");
    Daemon d(cfg, cfg.plugin_path);
    Result r = d.start();
    EXPECT_FALSE(r.ok()) << broken;
    EXPECT_FALSE(d.executive().running());
    EXPECT_EQ(state(d, "arm"), LifecycleState::finalized) << "what was started is undone";
  }
}

}  // namespace
}  // namespace handeye
