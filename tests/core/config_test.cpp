#include "config.hpp"

#include <gtest/gtest.h>

#include "support/test_paths.hpp"

namespace handeye {
namespace {

std::string errors_of(const std::string& text) {
  auto c = parse_config(text, "h.yaml");
  EXPECT_FALSE(c.ok()) << "expected a configuration error";
  return c.ok() ? std::string() : c.error();
}

TEST(Config, ShippedConfigurationIsValid) {
  auto c = load_config(test::source_dir() + "/etc/handeyed.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c.value().period_ns, 1'000'000);
  ASSERT_EQ(c.value().components.size(), 11u);
  EXPECT_EQ(c.value().components[0].name, "robot");
  EXPECT_EQ(c.value().components[0].plugin, "sim");
  EXPECT_EQ(c.value().components[0].kind, PluginKind::hardware);
  EXPECT_EQ(c.value().components[0].params.base_dir(), test::source_dir() + "/etc");
  EXPECT_EQ(c.value().components[1].kind, PluginKind::vision);
  EXPECT_EQ(c.value().components[1].plugin, "eye");
  // Paper A's networks: the forward and the reverse map, LWPR with Table II.
  const ComponentSpec& fwd = c.value().components[2];
  const ComponentSpec& rev = c.value().components[3];
  EXPECT_EQ(fwd.kind, PluginKind::learner);
  EXPECT_EQ(fwd.plugin, "lwpr");
  EXPECT_EQ(fwd.inputs, (std::vector<std::string>{"x", "y", "z", "pan", "tilt"}));
  EXPECT_EQ(fwd.outputs, (std::vector<std::string>{"j1", "j2", "j3"}));
  EXPECT_EQ(fwd.model, "forward.model");
  EXPECT_EQ(rev.inputs, (std::vector<std::string>{"j1", "j2", "j3"}));
  EXPECT_EQ(rev.outputs, (std::vector<std::string>{"x", "y", "z"}));
  EXPECT_TRUE(rev.params.has("init_D") && rev.params.has("w_gen") && rev.params.has("norm_in"));
  // The behaviours: hold (move), babble, reach, gaze, explore, grasp and
  // the stop_to_fixate reflex.
  const char* behaviours[] = {"hold", "babble", "reach", "gaze", "explore", "grasp", "stop_to_fixate"};
  for (std::size_t i = 4; i < 11; ++i) {
    EXPECT_EQ(c.value().components[i].kind, PluginKind::behaviour);
    EXPECT_EQ(c.value().components[i].plugin, behaviours[i - 4]);
  }
  EXPECT_DOUBLE_EQ(c.value().time_scale, 1.0);
}

TEST(Config, ReadsEveryField) {
  auto c = parse_config(R"(daemon:
  plugin_path: [/opt/a, rel]
  transition_timeout_s: 2.5
executive:
  period_s: 0.002
  priority: 70
  cpu: 1
  lock_memory: true
components:
  - name: arm
    plugin: mock_hardware
    kind: hardware
    required: false
    params:
      joints: [a, b]
      gains: {p: 2.0, d: 0.1}
  - name: reach
    plugin: hold
    kind: behaviour
    every: 4
    depends_on: [arm]
)",
                        "/etc/handeye/h.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  const DaemonConfig& d = c.value();
  EXPECT_EQ(d.plugin_path, (std::vector<std::string>{"/opt/a", "/etc/handeye/rel"}));
  EXPECT_DOUBLE_EQ(d.transition_timeout_s, 2.5);
  EXPECT_EQ(d.period_ns, 2'000'000);
  EXPECT_EQ(d.priority, 70);
  EXPECT_EQ(d.cpu, 1);
  EXPECT_TRUE(d.lock_memory);
  EXPECT_FALSE(d.components[0].required);
  EXPECT_EQ(d.components[1].every, 4u);
  EXPECT_TRUE(d.components[1].depends_on_given);
  EXPECT_EQ(d.components[1].depends_on, (std::vector<std::string>{"arm"}));
  Params p = d.components[0].params;
  EXPECT_DOUBLE_EQ(p.number("gains.p", 0), 2.0);
  EXPECT_DOUBLE_EQ(p.number("gains.d", 0), 0.1);
  EXPECT_EQ(p.strings("joints", {}).size(), 2u);
  EXPECT_EQ(p.entries()[0].where, "/etc/handeye/h.yaml:15");
}

TEST(Config, UnknownKeyWithLine) {
  EXPECT_EQ(errors_of("executive:\n  period_s: 0.001\n  prioritee: 80\n"),
            "h.yaml:3: executive.prioritee: unknown key");
}

TEST(Config, AKeyThatIsNotAPlainNameIsAnErrorNotACrash) {
  // YAML allows a map or a sequence as a key ('? ...'); a configuration's
  // keys are names. (Found by fuzzing: it threw out of parse_config.)
  EXPECT_EQ(errors_of("executive:\n  ? [a, b]\n  : 1\n"),
            "h.yaml:2: executive: a key must be a plain name, got a sequence");
  EXPECT_EQ(errors_of("components:\n  - name: r\n    plugin: sim\n    kind: hardware\n"
                      "    params:\n      world: w.yaml\n      ? seed: 2\n        x: 1\n"),
            "h.yaml:7: components.r.params: a key must be a plain name, got a map");
  // A learner whose name is no file name, with no model given: the error is
  // on the component (Mark() of the absent 'model' key threw).
  const std::string e = errors_of(
      "components:\n  - name: a/b\n    plugin: lwpr\n    kind: learner\n"
      "    inputs: [x]\n    outputs: [y]\n");
  EXPECT_NE(e.find("h.yaml:2: components.a/b.model: 'a/b.model' is not a file name in state_dir"),
            std::string::npos)
      << e;
}

TEST(Config, AListOfMapsInParamsIsFlattenedByIndex) {
  auto c = parse_config("components:\n  - name: arm\n    plugin: ssc32\n    kind: hardware\n"
                        "    params:\n      joints:\n        - name: J1\n          channel: 0\n"
                        "        - name: J2\n          channel: 1\n", "h.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  Params& p = c.value().components[0].params;
  EXPECT_EQ(p.items("joints"), 2u);
  EXPECT_EQ(p.items("nothing"), 0u);
  EXPECT_EQ(p.string("joints[1].name", ""), "J2");
  EXPECT_EQ(p.integer("joints[0].channel", -1), 0);
  p.fail("joints[1].channel", "is taken");
  ASSERT_EQ(p.errors().size(), 1u);
  EXPECT_EQ(p.errors()[0], "h.yaml:10: components.arm.params.joints[1].channel: is taken");
  EXPECT_EQ(errors_of("components:\n  - name: arm\n    plugin: ssc32\n    kind: hardware\n"
                      "    params:\n      joints:\n        - name: J1\n        - 3\n"),
            "h.yaml:7: components.arm.params.joints: a parameter sequence holds scalars only, or "
            "maps only");
}

TEST(Config, WrongTypeWithLine) {
  EXPECT_EQ(errors_of("executive:\n  priority: high\n"),
            "h.yaml:2: executive.priority: expected a whole number, got 'high'");
  EXPECT_EQ(errors_of("executive:\n  lock_memory: 1\n"),
            "h.yaml:2: executive.lock_memory: expected true or false");
}

TEST(Config, OutOfRangeWithLine) {
  EXPECT_EQ(errors_of("\n\nexecutive:\n  period_s: 5\n"),
            "h.yaml:4: executive.period_s: must be in [1e-05, 1], got 5");
  EXPECT_EQ(errors_of("executive:\n  priority: 120\n"),
            "h.yaml:2: executive.priority: must be in [0, 99], got 120");
}

TEST(Config, DdsOrphanGraceAndWorkspaceRadius) {
  auto c = parse_config("dds:\n  orphan_grace_s: 7.5\n  workspace_radius_m: 0.6\n", "h.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_DOUBLE_EQ(c.value().dds_orphan_grace_s, 7.5);
  EXPECT_DOUBLE_EQ(c.value().dds_workspace_radius_m, 0.6);
  auto d = parse_config("dds:\n  domain: 1\n", "h.yaml");
  ASSERT_TRUE(d.ok());
  EXPECT_DOUBLE_EQ(d.value().dds_orphan_grace_s, 2.0);
  EXPECT_DOUBLE_EQ(d.value().dds_workspace_radius_m, 1.0);
  auto bad = parse_config("dds:\n  orphan_grace_s: -1\n", "h.yaml");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().find("h.yaml:2: dds.orphan_grace_s"), std::string::npos) << bad.error();
}

TEST(Config, DdsSecurityNamesTheIdentityRelativeToTheFile) {
  auto c = parse_config("dds:\n  security: {dir: dds, identity: handeyed}\n", "/etc/handeye/h.yaml");
  ASSERT_TRUE(c.ok()) << c.error();
  EXPECT_EQ(c.value().dds_security_dir, "/etc/handeye/dds");
  EXPECT_EQ(c.value().dds_security_identity, "handeyed");
  auto plain = parse_config("dds:\n  domain: 3\n", "h.yaml");
  ASSERT_TRUE(plain.ok());
  EXPECT_TRUE(plain.value().dds_security_identity.empty());
}

TEST(Config, DdsSecurityAndPartitionErrorsSayWhat) {
  EXPECT_EQ(errors_of("dds:\n  security: {dir: dds}\n"),
            "h.yaml:2: dds.security.identity: is required: the daemon's identity's NAME in DIR "
            "(handeye-security identity DIR NAME --role daemon)");
  EXPECT_EQ(errors_of("dds:\n  security: {identity: handeyed}\n"),
            "h.yaml:2: dds.security.dir: is required (the directory handeye-security init made)");
  EXPECT_NE(errors_of("dds:\n  security: {dir: d, identity: a/b}\n").find("dds.security.identity"),
            std::string::npos);
  EXPECT_NE(errors_of("dds:\n  security: {dir: d, identity: x, key: k}\n").find("key"),
            std::string::npos);
  // A wildcard would widen the clients' command partitions (P.client.*).
  EXPECT_EQ(errors_of("dds:\n  partition: 'hand*'\n"),
            "h.yaml:2: dds.partition: 'hand*': use 1-64 letters, digits, _ . or -");
}

TEST(Config, ComponentErrors) {
  const std::string e = errors_of(R"(components:
  - name: arm
    plugin: mock_hardware
    kind: actuator
  - name: arm
    plugin: ../../evil
    kind: hardware
  - plugin: hold
    kind: behaviour
    every: 0
    depends_on: [nothing]
)");
  EXPECT_NE(e.find("h.yaml:4: components.arm.kind: 'actuator' is not one of"), std::string::npos) << e;
  EXPECT_NE(e.find("h.yaml:5: components[1].name: 'arm' is used twice"), std::string::npos) << e;
  EXPECT_NE(e.find("h.yaml:6: components.arm.plugin: '../../evil' is not a plugin name"), std::string::npos) << e;
  EXPECT_NE(e.find("h.yaml:8: components[2].name: missing"), std::string::npos) << e;
  EXPECT_NE(e.find("h.yaml:10: components[2].every: must be in [1, 1000], got 0"), std::string::npos) << e;
  EXPECT_NE(e.find("h.yaml:8: components[2].depends_on: 'nothing' is not a configured component"), std::string::npos) << e;
}

TEST(Config, FreeRunningTimeMustNotRunAtRtPriority) {
  EXPECT_EQ(errors_of("executive:\n  priority: 80\n  time_scale: 0\n"),
            "h.yaml:3: executive.time_scale: 0 (free-running) never sleeps and must not run at "
            "SCHED_FIFO: set priority: 0");
  auto ok = parse_config("executive:\n  time_scale: 20\n", "h.yaml");
  ASSERT_TRUE(ok.ok());
  EXPECT_DOUBLE_EQ(ok.value().time_scale, 20);
}

TEST(Config, SyntaxErrorWithLine) {
  const std::string e = errors_of("executive:\n  period_s: [0.001\n  priority: 2\n");
  EXPECT_EQ(e.rfind("h.yaml:", 0), 0u) << e;
  EXPECT_NE(e.find(": syntax: "), std::string::npos) << e;
}

TEST(Config, EmptyAndUnreadable) {
  EXPECT_EQ(errors_of(""), "h.yaml:1: the configuration is empty");
  auto c = load_config("/nonexistent/h.yaml");
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.error(), "/nonexistent/h.yaml: cannot be read");
}

}  // namespace
}  // namespace handeye
