// handeye-bench reachability: what reach's questions about the arm's reach
// (plugins/behaviour/coordination/reachability.hpp) cost the RT thread, on
// trained networks: the nearest reachable point, three predictions a cycle,
// for targets beyond the joint limits and within them; the workspace survey,
// 4 poses a cycle. Each cycle's share is timed on its own; the figures are
// per cycle, against the 1 ms base period.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "bench.hpp"
#include "handeye/stereo_geometry.hpp"
#include "kinematics.hpp"
#include "learner_plugin.hpp"
#include "plugin_loader.hpp"
#include "reachability.hpp"
#include "sim_robot.hpp"

namespace handeye::bench {
namespace {

double us_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
}

struct Timing {
  std::vector<double> cycle_us;
  double max_us = 0;
  void add(double us) {
    cycle_us.push_back(us);
    max_us = std::max(max_us, us);
  }
};

struct Options {
  bool json = false;
  std::string models, plugin_path;
  int targets = 50;
};

void define(CLI::App& sub, Options& o) {
  sub.add_option("--models", o.models,
                 "a state directory with a trained reverse.model (tools/run-experiment's)")
      ->required()
      ->check(CLI::ExistingDirectory);
  sub.add_flag("--json", o.json, "one JSON line");
  sub.add_option("--targets", o.targets, "reach targets searched")->check(CLI::Range(1, 100000));
  sub.add_option("--plugin-path", o.plugin_path,
                 "where the learner plugins are looked for, DIR[:DIR...]");
}

int reachability(const Options& o) {
  const bool json = o.json;
  const std::string &models = o.models, &plugin_path = o.plugin_path;
  const int targets = o.targets;
  const std::vector<std::string> path = plugin_path.empty()
                                            ? std::vector<std::string>{default_plugin_dir()}
                                            : split_search_path(plugin_path);
  auto loaded = load_model(models + "/reverse.model", "", path);
  if (!loaded) {
    std::fprintf(stderr, "handeye-bench reachability: %s\n", loaded.error().c_str());
    return 1;
  }
  const auto reverse = loaded.value().learner->snapshot();
  const sim::SimConfig sim = sim::default_config();
  std::vector<JointInfo> j;
  const JointRole roles[5] = {JointRole::arm, JointRole::arm, JointRole::arm, JointRole::head_pan,
                              JointRole::head_tilt};
  const char* names[5] = {"J1", "J2", "J3", "pan", "tilt"};
  for (int i = 0; i < 5; ++i) {
    const auto& c = sim.calibration[static_cast<std::size_t>(i)];
    j.push_back({names[i], c.min_rad(), c.max_rad(), 3.0, roles[i]});
  }
  coordination::ArmHead joints;
  if (Result r = joints.bind(JointLayout(std::move(j))); !r) {
    std::fprintf(stderr, "handeye-bench reachability: %s\n", r.message().c_str());
    return 1;
  }
  // Targets: the two beyond the limits, then reachable ones (random poses
  // within the limits, the sim's kinematics).
  std::vector<Eigen::Vector3d> goals = {{0.30, -0.06, 0.04}, {0.32, -0.10, 0.05}};
  coordination::Rng rng(7);
  while (static_cast<int>(goals.size()) < targets + 2) {
    double q[3];
    for (int i = 0; i < 3; ++i)
      q[i] = rng.uniform(joints.arm_min[static_cast<std::size_t>(i)],
                         joints.arm_max[static_cast<std::size_t>(i)]);
    const Eigen::Vector3d h = sim::arm_forward_kinematics(sim.arm, q[0], q[1], q[2]).hand;
    if (h.z() > 0.02) goals.push_back(h);
  }
  Timing nearest;
  std::vector<double> cycles_per_target;
  int beyond_said = 0;
  double sink = 0;
  for (std::size_t g = 0; g < goals.size(); ++g) {
    double pan = 0, tilt = 0.75;
    (void)fixation(sim.stereo, goals[g], pan, tilt, pan, tilt);
    pan = std::clamp(pan, joints.pan_min, joints.pan_max);
    tilt = std::clamp(tilt, joints.tilt_min, joints.tilt_max);
    const Eigen::Vector3d gaze = coordination::to_gaze(sim.stereo, pan, tilt, goals[g]);
    double home[3];
    for (int i = 0; i < 3; ++i)
      home[i] = 0.5 * (joints.arm_min[static_cast<std::size_t>(i)] +
                       joints.arm_max[static_cast<std::size_t>(i)]);
    coordination::NearestReachable n;
    n.start(joints, home, gaze, pan, tilt);
    int cycles = 0;
    for (bool done = false; !done;) {
      const auto t0 = std::chrono::steady_clock::now();
      done = n.step(reverse.get(), sim.stereo, joints, 3);
      nearest.add(us_since(t0));
      ++cycles;
    }
    cycles_per_target.push_back(cycles);
    if (g < 2 && n.ok() && n.limited(joints) && n.gap() > 0.01) ++beyond_said;
    sink += n.gap();
  }
  Timing survey;
  coordination::WorkspaceSurvey s;
  s.start(16, 0.02);
  for (bool done = false; !done;) {
    const auto t0 = std::chrono::steady_clock::now();
    done = s.step(reverse.get(), joints, sim.stereo, sim.arm.shoulder, 4);  // as reach does
    survey.add(us_since(t0));
  }
  // One prediction, for scale.
  std::vector<double> one_us;
  for (int k = 0; k < 2000; ++k) {
    const double x[5] = {rng.uniform(joints.arm_min[0], joints.arm_max[0]),
                         rng.uniform(joints.arm_min[1], joints.arm_max[1]),
                         rng.uniform(joints.arm_min[2], joints.arm_max[2]), 0.0, 0.75};
    double y[3], jac[15];
    const auto t0 = std::chrono::steady_clock::now();
    (void)reverse->predict(x, y, nullptr, jac);
    one_us.push_back(us_since(t0));
    sink += y[0];
  }
  const Percentiles np = percentiles(nearest.cycle_us), sp = percentiles(survey.cycle_us),
                    cp = percentiles(cycles_per_target), op = percentiles(one_us);
  std::size_t rfs = 0;
  for (std::size_t m : reverse->stats().local_models) rfs += m;
  if (json) {
    tools::print_json({{"reverse_receptive_fields", rfs},
                       {"predict_with_jacobian_p50_us", tools::rounded(op.p50, 2)},
                       {"nearest_targets", goals.size()},
                       {"nearest_cycle_p50_us", tools::rounded(np.p50, 2)},
                       {"nearest_cycle_p99_us", tools::rounded(np.p99, 2)},
                       {"nearest_cycle_max_us", tools::rounded(nearest.max_us, 2)},
                       {"nearest_cycles_p50", cp.p50},
                       {"nearest_cycles_p99", cp.p99},
                       {"beyond_said", beyond_said},
                       {"survey_cycles", survey.cycle_us.size()},
                       {"survey_cycle_p50_us", tools::rounded(sp.p50, 2)},
                       {"survey_cycle_p99_us", tools::rounded(sp.p99, 2)},
                       {"survey_cycle_max_us", tools::rounded(survey.max_us, 2)},
                       {"survey_known", s.covered()},
                       {"sink", sink}});
  } else {
    std::printf(
        "reachability on %s/reverse.model (%zu receptive fields; one prediction with its "
        "Jacobian p50 %.2f us)\n",
        models.c_str(), rfs, op.p50);
    std::printf(
        "nearest reachable point, %zu targets (2 beyond the limits, %d said so): per cycle p50 "
        "%.1f us, p99 %.1f us, max %.1f us (p99 %.1f%% of 1 ms); %.0f cycles a target p50, %.0f "
        "p99\n",
        goals.size(), beyond_said, np.p50, np.p99, nearest.max_us, np.p99 / 10, cp.p50, cp.p99);
    std::printf(
        "workspace survey, 4096 poses in %zu cycles (%d known): per cycle p50 %.1f us, p99 %.1f "
        "us, "
        "max %.1f us (p99 %.1f%% of 1 ms)\n",
        survey.cycle_us.size(), s.covered(), sp.p50, sp.p99, survey.max_us, sp.p99 / 10);
  }
  return 0;
}

}  // namespace

void add_reachability(CLI::App& app, Run& chosen) {
  add<Options>(app, chosen, "reachability",
               "reach's nearest reachable point and workspace survey on a trained reverse network, "
               "per RT cycle",
               define, reachability);
}

}  // namespace handeye::bench
