// The daemon's configuration (etc/handeyed.yaml), validated before anything
// starts. Every problem is reported as "file:line: key: what is wrong".
//
// Thread contract: setup thread only.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "expected.hpp"
#include "handeye/params.hpp"
#include "lifecycle.hpp"

namespace handeye {

struct DaemonConfig {
  std::string path;                      ///< the file it was read from
  std::vector<std::string> plugin_path;  ///< empty: the default next to the binary
  std::string state_dir = "/var/lib/handeye";
  double transition_timeout_s = 5.0;
  double stats_period_s = 10.0;  ///< 0: no periodic statistics in the log

  std::int64_t period_ns = 1'000'000;
  int priority = 0;  ///< SCHED_FIFO priority; 0: SCHED_OTHER
  int cpu = -1;
  bool lock_memory = false;
  /// Executive time against wall time: 1 real time, 10 ten times faster,
  /// 0 free-running (as fast as the cycles run; simulation only).
  double time_scale = 1.0;

  std::vector<ComponentSpec> components;

  /// DDS (section `dds`): the bridge to remote clients.
  bool dds_enabled = true;
  std::uint32_t dds_domain = 0;
  std::string dds_partition = "handeye";
  std::string dds_config;  ///< Cyclone configuration file; default cyclonedds.xml beside this file
  bool dds_config_given = false;  ///< false: a missing default file means no DDS (with a warning)
  double dds_joint_rate_hz = 100;
  double dds_image_rate_hz = 5;  ///< the camera topic's images (0: none)
  int dds_image_quality = 80;    ///< their JPEG quality
  /// How long a goal runs on after its client's DDS participant has left
  /// the domain (deleted, or its lease ran out) before it is ended.
  double dds_orphan_grace_s = 2;
  double dds_workspace_radius_m = 1.0;  ///< reach targets farther from the root are refused
  /// DDS Security (`dds.security`): the directory of the CA and governance,
  /// and the daemon's identity in it (DIR/NAME); empty: no security.
  std::string dds_security_dir, dds_security_identity;
};

/// Reads and validates `path`. The error lists every problem found, one per
/// line.
Expected<DaemonConfig> load_config(const std::string& path);

/// Same, from text (tests); `name` stands for the file in messages.
Expected<DaemonConfig> parse_config(const std::string& text, const std::string& name);

/// A component's parameters from a YAML map in `path` (empty: none), with
/// command-line overrides "key=value" (the value in YAML: 5, [1, 2], range)
/// that replace the file's entry of that key. Errors name file:line or the
/// override; unknown keys are left to the component's Params::finish().
Expected<Params> load_params(const std::string& path, const std::vector<std::string>& overrides,
                             const std::string& prefix);

}  // namespace handeye
