// A daemon of a trial's own, for the experiment's steps that run on the
// trained models in a world of their own (Stop-to-Fixate, detours, the
// reaching trials): its directory holds world.yaml, handeyed.yaml,
// handeyed.log and state/ with copies of the models.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>

#include "client.hpp"

namespace handeye::experiment {

/// What every trial daemon is started with.
struct TrialSetup {
  std::string out;     ///< the experiment's directory
  std::string models;  ///< a directory with forward.model and reverse.model
  std::string forward_plugin, reverse_plugin;
  std::string xml_path;  ///< Cyclone DDS configuration for the trials' daemons
  std::string bin;       ///< where handeyed and the plugins are
  std::uint32_t domain = 0;  ///< the trials' daemons'
  std::uint64_t seed = 1;
  double time_scale = 3.0;
};

/// A trial daemon's handeyed.yaml: the sim on DIR/world.yaml (with
/// `sim_params`), the eye (with `eye_params` after its own), the two
/// networks (online learners, with `learner_keys` in their specs), reach
/// and stop_to_fixate with the given params ("k: v, ..."); its state
/// directory DIR/state.
std::string trial_daemon_config(const std::string& dir, const TrialSetup& s, const std::string& reach_params,
                                const std::string& stop_to_fixate_params, const std::string& sim_params = "",
                                const std::string& eye_params = "", const std::string& learner_keys = "");

/// Starts handeyed in `dir` on `world_text` with `config` (a
/// trial_daemon_config), the models copied into its state directory, and
/// waits until it answers on DDS (30 s). The destructor stops it.
class TrialDaemon {
 public:
  TrialDaemon() = default;
  ~TrialDaemon();
  TrialDaemon(const TrialDaemon&) = delete;
  TrialDaemon& operator=(const TrialDaemon&) = delete;

  /// False with `error` naming what failed (the copy, the start, or no
  /// answer, with the daemon's log).
  bool start(const TrialSetup& s, const std::string& xml, const std::string& dir, const std::string& world_text,
             const std::string& config, std::string& error);
  Client& client() noexcept { return client_; }

 private:
  pid_t pid_ = -1;
  Client client_;
};

}  // namespace handeye::experiment
