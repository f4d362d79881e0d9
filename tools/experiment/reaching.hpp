// The experiment's reaches: one reach and its measures (ground truth and
// the eye's), a random target, and the two reaching steps beyond paper A,
// each on daemons of their own with the trained models and the same
// targets in both of their runs:
//   - learning while reaching (`--only reach_learning`): consecutive
//     reaches with `learn_while_reaching` (each view of the hand a sample
//     for both online networks), and the control without it; the open
//     loop's error (the eye's, before any correction) over the reaches;
//   - the hand without a ball (`--only hand`): reaches closing their loop
//     on the ball (`hand: ball`), and with no ball in the gripper on the
//     hand tracker's optical flow (`hand: flow`).
#pragma once

#include <Eigen/Core>
#include <random>
#include <string>
#include <vector>

#include "client.hpp"
#include "common/cli.hpp"
#include "platform.hpp"
#include "trial_daemon.hpp"

namespace handeye::experiment {

/// The number after `key` ("error 3.20 mm" with key "error " -> 3.2), or NaN.
double number_after(const std::string& text, const std::string& key);

/// The report's percentiles: p50 the (n/2)-th smallest, p95 the
/// (0.95 n)-th; all 0 for no values.
struct Percentile {
  double p50 = 0, p95 = 0, max = 0;
};
Percentile percentile(std::vector<double> v);

struct ReachOutcome {
  bool done = false;        ///< the goal's reply was done
  double error_m = NAN;     ///< the simulator's hand at the final joints against the target
  double open_loop_m = NAN; ///< the eye's error after the forward network's move (the reply's)
  double visual_m = NAN;    ///< the eye's final error (the reply's)
  double eye_hand_m = NAN;  ///< the eye's last view of the hand against the simulator's hand
  double time_s = NAN;      ///< wall time from sending the goal to its final reply
  std::string reason;
};

/// Reaches for `target` (tolerance 4 mm, the goal's timeout timeout_s) and
/// measures the outcome.
ReachOutcome reach_once(Client& c, const Platform& g, const Eigen::Vector3d& target, double timeout_s = 30);

/// A reachable, visible target: the hand at random joints inside the
/// babbled range (15% in from each limit), above the table, which the head
/// can fixate.
Eigen::Vector3d random_target(const Platform& g, std::mt19937_64& rng);

/// `world`: the world file both steps run on (the babbling world).
bool reach_learning_trials(const TrialSetup& s, const std::string& world, int reaches, tools::Json& json,
                           std::string& error);
bool hand_trials(const TrialSetup& s, const std::string& world, int trials, tools::Json& json,
                 std::string& error);

}  // namespace handeye::experiment
