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

#include "common/cli.hpp"
#include "trial_daemon.hpp"
#include "world.hpp"

namespace handeye::experiment {

struct DetourSetup : TrialSetup {
  std::string world;  ///< the world file (its invisible solids are the obstacles)
  int trials = 20;
};

/// The indices of the world's invisible solids (spheres, boxes, cylinders):
/// the obstacles the experiment puts on the hand's path.
std::vector<int> hidden_solids(const sim::World& w);

/// The world file's text with `obstacle` (one of its objects, by name)
/// moved and sized as given, and its other invisible solids left out.
bool world_with_obstacle(const std::string& world_file, const sim::Object& obstacle, std::string& text,
                         std::string& error);

/// Runs the trials; `json` gets the report's "detour" object. False with
/// `error` when the trials could not be run (not when they fail).
bool detour_trials(const DetourSetup& s, tools::Json& json, std::string& error);

}  // namespace handeye::experiment
