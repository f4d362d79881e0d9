// The experiment's detour trials (`handeye experiment --only detour`): in
// each, an obstacle the camera cannot see (one of the world file's
// invisible solids, its size scaled by 0.7-1.3) is put on the hand's
// straight joint-space path to a reachable target, and a daemon of the
// trial's own, on that world with the trained models, reaches for the
// target: once with detours (reach plans around the obstacle map, and
// Stop-to-Fixate resumes after a contact), once without (the baseline:
// reach goes straight and a contact ends the goal). The hand within 10 mm
// of the target by ground truth is a success.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "world.hpp"

namespace handeye::experiment {

struct DetourSetup {
  std::string out;         ///< the experiment's directory: DIR/detour/, detour.csv
  std::string world;       ///< the world file (its invisible solids are the obstacles)
  std::string models;      ///< a directory with forward.model and reverse.model
  std::string forward_plugin, reverse_plugin;
  std::string xml_path;    ///< Cyclone DDS configuration for the trials' daemons
  std::string bin;         ///< where handeyed and the plugins are
  std::uint32_t domain = 0;  ///< the trials' daemons'
  int trials = 20;
  std::uint64_t seed = 1;
  double time_scale = 3.0;
};

/// A trial daemon's handeyed.yaml (the sim on DIR/world.yaml, the eye, the
/// two networks, reach and stop_to_fixate with the given params, "k: v, ...",
/// and the sim's), its state directory DIR/state.
std::string trial_daemon_config(const std::string& dir, const std::string& bin, const std::string& xml_path,
                                const std::string& forward_plugin, const std::string& reverse_plugin,
                                double time_scale, const std::string& reach_params,
                                const std::string& stop_to_fixate_params, const std::string& sim_params = "");

/// The indices of the world's invisible solids (spheres, boxes, cylinders):
/// the obstacles the experiment puts on the hand's path.
std::vector<int> hidden_solids(const sim::World& w);

/// The world file's text with `obstacle` (one of its objects, by name)
/// moved and sized as given, and its other invisible solids left out.
bool world_with_obstacle(const std::string& world_file, const sim::Object& obstacle, std::string& text,
                         std::string& error);

/// Runs the trials; `json` gets the report's "detour" object. False with
/// `error` when the trials could not be run (not when they fail).
bool detour_trials(const DetourSetup& s, std::string& json, std::string& error);

}  // namespace handeye::experiment
