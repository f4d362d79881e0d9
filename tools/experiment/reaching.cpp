#include "reaching.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>
#include <vector>

#include "common/tool_support.hpp"
#include "handeye/files.hpp"

namespace handeye::experiment {
namespace {

namespace fs = std::filesystem;

// Each view of the hand learned while reaching is followed by this many
// updates on earlier ones (the learners' replay): the offline training
// presented each babbling sample about 150 times (44,800 iterations over
// 300 samples), one presentation would weigh next to nothing against that.
constexpr int kReplay = 50;

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// p95 as the report gives it, NaN (null in the report) for no values.
double p95(const std::vector<double>& v) {
  return v.empty() ? NAN : percentile(v).p95;
}

/// The finite values of `v` in [from, to).
std::vector<double> finite(const std::vector<double>& v, std::size_t from, std::size_t to) {
  std::vector<double> out;
  for (std::size_t i = from; i < to && i < v.size(); ++i)
    if (std::isfinite(v[i])) out.push_back(v[i]);
  return out;
}

/// One run: a daemon of its own on `world_text`, reaching for each target
/// in turn; one CSV row per reach.
bool run_reaches(const TrialSetup& s, const std::string& xml, const std::string& dir,
                 const std::string& world_text, const std::string& config,
                 const std::vector<Eigen::Vector3d>& targets, const char* step, const char* mode,
                 std::ofstream& csv, std::vector<ReachOutcome>& out, std::string& error) {
  TrialDaemon daemon;
  if (!daemon.start(s, xml, dir, world_text, config, error)) return false;
  const Platform g;
  for (std::size_t k = 0; k < targets.size(); ++k) {
    const ReachOutcome r = reach_once(daemon.client(), g, targets[k]);
    out.push_back(r);
    csv << k << "," << mode << "," << targets[k].x() << "," << targets[k].y() << ","
        << targets[k].z() << "," << (r.done ? "reached" : "failed") << "," << r.error_m << ","
        << r.open_loop_m << "," << r.visual_m << "," << tools::csv_text(r.reason) << "\n";
    std::printf("%s %zu/%zu %s: %s\n", step, k + 1, targets.size(), mode, r.reason.c_str());
    std::fflush(stdout);
  }
  return true;
}

/// What both steps start from: the DDS configuration's and the world's
/// texts, and `n` targets from a generator seeded with `seed`.
bool prepare(const TrialSetup& s, const std::string& world, int n, std::uint64_t seed,
             std::string& xml, std::string& world_text, std::vector<Eigen::Vector3d>& targets,
             std::string& error) {
  if (Result r = read_file(s.xml_path, xml); !r) {
    error = r.message();
    return false;
  }
  if (Result r = read_file(world, world_text); !r) {
    error = r.message();
    return false;
  }
  const Platform g;
  std::mt19937_64 rng(seed);
  for (int k = 0; k < n; ++k) targets.push_back(random_target(g, rng));
  return true;
}

}  // namespace

double number_after(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  if (at == std::string::npos) return NAN;
  return std::atof(text.c_str() + at + key.size());
}

Percentile percentile(std::vector<double> v) {
  Percentile p;
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  p.p50 = v[v.size() / 2];
  p.p95 = v[std::min(v.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(v.size())))];
  p.max = v.back();
  return p;
}

ReachOutcome reach_once(Client& c, const Platform& g, const Eigen::Vector3d& target,
                        double timeout_s) {
  ReachOutcome out;
  c.clear();
  const auto t0 = std::chrono::steady_clock::now();
  const Reply r = c.send(
      [&](handeye_Command& cmd) {
        cmd.kind = handeye_CMD_REACH;
        for (int i = 0; i < 3; ++i) cmd.target[i] = target(i);
        cmd.tolerance = 0.004;
        cmd.timeout_s = timeout_s;
      },
      2 * timeout_s);
  out.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.done = r.kind == handeye_REPLY_DONE;
  out.reason = r.reason;
  std::this_thread::sleep_for(std::chrono::milliseconds(150));  // the joint states catch up
  const auto js = c.joints();
  if (!js.empty() && js.back().position.size() >= 3) {
    const Eigen::Vector3d hand = g.hand(js.back().position.data());
    out.error_m = (hand - target).norm();
    // How far the eye's last view of the hand (the goal's event) was from
    // where the hand is.
    for (const handeye_Event& e : c.events()) {
      if ((e.kind == handeye_EV_GOAL_DONE || e.kind == handeye_EV_GOAL_FAILED) &&
          (e.position[0] != 0 || e.position[1] != 0 || e.position[2] != 0))
        out.eye_hand_m =
            (Eigen::Vector3d(e.position[0], e.position[1], e.position[2]) - hand).norm();
    }
  }
  out.open_loop_m = number_after(r.reason, "open loop ") / 1000.0;
  out.visual_m = number_after(r.reason, "error ") / 1000.0;
  return out;
}

Eigen::Vector3d random_target(const Platform& g, std::mt19937_64& rng) {
  auto uniform = [&](double a, double b) {
    return a + (b - a) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  };
  Eigen::Vector3d target = Eigen::Vector3d::Zero();
  for (int tries = 0; tries < 1000; ++tries) {
    double q[3];
    for (int j = 0; j < 3; ++j) {
      const double m = 0.15 * (g.hi(j) - g.lo(j));
      q[j] = uniform(g.lo(j) + m, g.hi(j) - m);
    }
    target = g.hand(q);
    double pan = 0, tilt = 0;
    if (target.z() > 0.04 && g.fixatable(target, pan, tilt)) break;
  }
  return target;
}

bool reach_learning_trials(const TrialSetup& s, const std::string& world, int reaches,
                           tools::Json& json, std::string& error) {
  std::string xml, world_text;
  std::vector<Eigen::Vector3d> targets;
  if (!prepare(s, world, reaches, s.seed * 7919 + 11, xml, world_text, targets, error))
    return false;
  std::ofstream csv(s.out + "/reach_learning.csv");
  csv << "reach,mode,x,y,z,outcome,error_m,open_loop_m,visual_error_m,reason\n";
  std::vector<ReachOutcome> learning, control;
  for (const bool learn : {true, false}) {
    const std::string dir = s.out + "/reach_learning/" + (learn ? "learning" : "control");
    const std::string config = trial_daemon_config(
        dir, s, learn ? "learn_while_reaching: true" : "learn_while_reaching: false", "", "", "",
        learn ? "replay: " + std::to_string(kReplay) : "");
    if (!run_reaches(s, xml, dir, world_text, config, targets, "reach_learning",
                     learn ? "learning" : "control", csv, learn ? learning : control, error))
      return false;
  }
  // The first and last 50 reaches (half of them when fewer than 100).
  const std::size_t n = targets.size(),
                    w = std::max<std::size_t>(1, std::min<std::size_t>(50, n / 2));
  auto run_json = [&](const std::vector<ReachOutcome>& v) {
    std::vector<double> ol, err;
    int within = 0, learned = 0;
    for (const ReachOutcome& r : v) {
      ol.push_back(r.open_loop_m);
      err.push_back(r.error_m);
      if (std::isfinite(r.error_m) && r.error_m <= 0.010) ++within;
      const auto at = r.reason.find(" samples learned");
      if (at != std::string::npos) {
        const auto from = r.reason.rfind(", ", at);
        if (from != std::string::npos) learned += std::atoi(r.reason.c_str() + from + 2);
      } else if (r.reason.find(" sample learned") != std::string::npos) {
        learned += 1;
      }
    }
    // (NaN, where no reach gave a figure, is written as null.)
    return tools::Json{
        {"open_loop_error_m",
         {{"first_median", median(finite(ol, 0, w))},
          {"last_median", median(finite(ol, n - w, n))},
          {"p50", median(finite(ol, 0, n))}}},
        {"error_m", {{"p50", median(finite(err, 0, n))}, {"p95", p95(finite(err, 0, n))}}},
        {"fraction_within_10mm", n ? static_cast<double>(within) / static_cast<double>(n) : 0.0},
        {"samples_learned", learned}};
  };
  json = {{"reaches", n},
          {"window", w},
          {"learning", run_json(learning)},
          {"control", run_json(control)},
          {"measured",
           "the same targets in both runs, in order; open loop: the eye's error after the forward "
           "network's move, before any correction; first and last median over the first and last "
           "`window` reaches; learning: learn_while_reaching with online networks, each new sample "
           "followed by " +
               std::to_string(kReplay) + " updates on earlier ones (replay), control: without"}};
  return true;
}

bool hand_trials(const TrialSetup& s, const std::string& world, int trials, tools::Json& json,
                 std::string& error) {
  std::string xml, world_text;
  std::vector<Eigen::Vector3d> targets;
  if (!prepare(s, world, trials, s.seed * 6151 + 5, xml, world_text, targets, error)) return false;
  // Optical flow needs the camera's frame rate: at the experiment's time
  // scale (3) the vision thread sees about 4 frames a simulated second, a
  // motion jumps tens of pixels between them, and the tracker loses the
  // arm. Both runs are in real time.
  TrialSetup rt = s;
  rt.time_scale = std::min(s.time_scale, 1.0);
  std::ofstream csv(s.out + "/hand.csv");
  csv << "trial,mode,x,y,z,outcome,error_m,open_loop_m,visual_error_m,reason\n";
  json = {{"trials", trials}};
  for (const bool flow : {false, true}) {
    const char* mode = flow ? "flow" : "ball";
    const std::string dir = s.out + "/hand/" + mode;
    const std::string config = trial_daemon_config(
        dir, rt, flow ? "hand: flow" : "hand: ball", "",
        flow ? "ball_in_gripper: false" : "ball_in_gripper: true", flow ? "track_hand: true" : "");
    std::vector<ReachOutcome> out;
    if (!run_reaches(rt, xml, dir, world_text, config, targets, "hand", mode, csv, out, error))
      return false;
    std::vector<double> err;
    int within = 0, done = 0;
    for (const ReachOutcome& r : out) {
      if (std::isfinite(r.error_m)) err.push_back(r.error_m);
      if (std::isfinite(r.error_m) && r.error_m <= 0.010) ++within;
      if (r.done) ++done;
    }
    json[mode] = {{"fraction_within_10mm", static_cast<double>(within) / std::max(1, trials)},
                  {"fraction_done", static_cast<double>(done) / std::max(1, trials)},
                  {"error_m", {{"p50", median(err)}, {"p95", p95(err)}}}};
  }
  json["time_scale"] = rt.time_scale;
  json["measured"] =
      "the same targets for both; ball: the orange ball in the gripper, the loop closed on it "
      "(hand: ball); flow: no "
      "ball, the loop closed on the hand tracker (hand: flow, the eye's track_hand); error by "
      "ground truth at the "
      "final joints";
  return true;
}

}  // namespace handeye::experiment
