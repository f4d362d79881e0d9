#include "detour.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

#include "client.hpp"
#include "common/tool_support.hpp"
#include "handeye/files.hpp"
#include "platform.hpp"
#include "reaching.hpp"
#include "world.hpp"

namespace handeye::experiment {
namespace {

namespace fs = std::filesystem;

/// The sim's initial_pw for arm joints q (the head as by default).
std::string start_pose(const Platform& g, const double* q) {
  std::ostringstream o;
  o << "initial_pw: [";
  for (int j = 0; j < sim::kJointCount; ++j) {
    const auto k = static_cast<std::size_t>(j);
    o << (j ? ", " : "") << (j < 3 ? g.c.calibration[k].to_pw(q[j]) : g.c.initial_pw[k]);
  }
  return o.str() + "]";
}

struct Outcome {
  bool success = false;
  double error_m = NAN, time_s = NAN;
  int contacts = 0;
  std::string reason;
};

Outcome one_trial(const DetourSetup& s, const std::string& xml, const std::string& dir,
                  const std::string& world_text, const double* start, const Eigen::Vector3d& target,
                  bool detour, const Platform& g, std::string& error) {
  Outcome out;
  TrialDaemon daemon;
  const std::string config = trial_daemon_config(
      dir, s, detour ? "detour: true" : "detour: false",
      detour ? "after_contact: resume" : "after_contact: abort", start_pose(g, start));
  if (daemon.start(s, xml, dir, world_text, config, error)) {
    const ReachOutcome r = reach_once(daemon.client(), g, target, 60);
    out.time_s = r.time_s * s.time_scale;
    out.reason = r.reason;
    out.error_m = r.error_m;
    for (const handeye_Event& e : daemon.client().events())
      if (e.kind == handeye_EV_TOUCH || e.kind == handeye_EV_STALL) ++out.contacts;
    out.success = std::isfinite(out.error_m) && out.error_m <= 0.010;
  }
  return out;
}

struct Summary {
  int n = 0, successes = 0, contacts = 0, within_max_contacts = 0;
  std::vector<double> times;
  void add(const Outcome& o) {
    ++n;
    if (o.success) ++successes;
    if (o.success && o.contacts <= 3) ++within_max_contacts;
    contacts += o.contacts;
    if (std::isfinite(o.time_s)) times.push_back(o.time_s);
  }
  tools::Json json() const {
    const Percentile t = percentile(times);
    return {{"trials", n},
            {"success_fraction", n ? static_cast<double>(successes) / n : 0.0},
            {"success_within_3_contacts_fraction",
             n ? static_cast<double>(within_max_contacts) / n : 0.0},
            {"contacts_mean", n ? static_cast<double>(contacts) / n : 0.0},
            {"time_s", {{"p50", t.p50}, {"p95", t.p95}}}};
  }
};

}  // namespace

std::vector<int> hidden_solids(const sim::World& w) {
  std::vector<int> out;
  for (std::size_t i = 0; i < w.objects.size(); ++i)
    if (w.objects[i].solid && !w.objects[i].visible && w.objects[i].shape != sim::Shape::plane)
      out.push_back(static_cast<int>(i));
  return out;
}

bool world_with_obstacle(const std::string& world_file, const sim::Object& obstacle,
                         std::string& text, std::string& error) {
  sim::World parsed;
  if (!sim::load_world(world_file, parsed, error)) return false;
  YAML::Node w;
  try {
    w = YAML::LoadFile(world_file);
  } catch (const YAML::Exception& e) {
    error = world_file + ": " + e.what();
    return false;
  }
  YAML::Node kept(YAML::NodeType::Sequence);
  for (YAML::Node o : w["objects"]) {
    const std::string name = o["name"].as<std::string>();
    const sim::Object* p = parsed.find(name);
    if (name == obstacle.name) {
      o["position"] =
          std::vector<double>{obstacle.position.x(), obstacle.position.y(), obstacle.position.z()};
      if (o["radius"]) o["radius"] = obstacle.radius;
      if (o["height"]) o["height"] = obstacle.height;
      if (o["size"])
        o["size"] = std::vector<double>{obstacle.size.x(), obstacle.size.y(), obstacle.size.z()};
      kept.push_back(o);
    } else if (p == nullptr || p->visible || !p->solid) {
      kept.push_back(o);  // the other hidden solids are not in this world
    }
  }
  w["objects"] = kept;
  YAML::Emitter emit;
  emit << w;
  text = std::string(emit.c_str()) + "\n";
  return true;
}

bool detour_trials(const DetourSetup& s, tools::Json& json, std::string& error) {
  sim::World parsed;
  if (!sim::load_world(s.world, parsed, error)) return false;
  // The obstacles to draw from: the world's invisible solids.
  const std::vector<int> templates = hidden_solids(parsed);
  if (templates.empty()) {
    error =
        s.world + ": no invisible solid object (sphere, box or cylinder) to put on the hand's path";
    return false;
  }
  const Platform g;
  std::string xml;  // the trials' clients join with it
  if (Result r = read_file(s.xml_path, xml); !r) {
    error = r.message();
    return false;
  }
  double q0[3];
  std::mt19937_64 rng(s.seed);
  auto uniform = [&](double a, double b) {
    return a + (b - a) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  };
  fs::create_directories(s.out + "/detour");
  std::ofstream csv(s.out + "/detour.csv");
  csv << "trial,mode,target_x,target_y,target_z,obstacle,obstacle_x,obstacle_y,obstacle_z,scale,"
         "success,"
         "error_m,contacts,time_s,outcome\n";
  Summary with, without;
  for (int k = 0; k < s.trials; ++k) {
    // A start pose and a reachable, fixatable target 12 cm or more from
    // where the hand starts there, and an obstacle on the straight joint-space path to it (35-60%
    // of the way) that the arm meets, clear of the start pose by 2 cm and of
    // the target pose by 5 cm (the robot's estimate of it is 3 cm about the
    // contact point, and grows).
    Eigen::Vector3d target;
    sim::Object obstacle;
    double scale = 1;
    bool placed = false;
    int near = 0, unseen = 0, in_the_way = 0, missed = 0;  // why tries failed
    for (int tries = 0; tries < 2000 && !placed; ++tries) {
      double qt[3];
      for (int j = 0; j < 3; ++j) {
        const double m = 0.15 * (g.hi(j) - g.lo(j));
        qt[j] = uniform(g.lo(j) + m, g.hi(j) - m);
        q0[j] = uniform(g.lo(j) + m, g.hi(j) - m);  // the trial's start pose
      }
      if (g.pose(q0).hand.z() <= 0.04) continue;
      target = g.pose(qt).hand;
      if ((target - g.pose(q0).hand).norm() < 0.12) {  // room for an obstacle between
        ++near;
        continue;
      }
      double pan = 0, tilt = 0;
      if (target.z() <= 0.04 || !g.fixatable(target, pan, tilt)) {
        ++unseen;
        continue;
      }
      obstacle = parsed.objects[static_cast<std::size_t>(
          templates[static_cast<std::size_t>(rng() % templates.size())])];
      scale = uniform(0.7, 1.3);
      obstacle.radius *= scale;
      obstacle.height *= scale;
      obstacle.size *= scale;
      const double f = uniform(0.35, 0.6);
      double qs[3];
      for (int j = 0; j < 3; ++j) qs[j] = q0[j] + f * (qt[j] - q0[j]);
      const Eigen::Vector3d on_path = g.pose(qs).hand;
      obstacle.position = on_path;
      // A post tall enough stands on the table; the rest hang where the path is.
      if (obstacle.shape == sim::Shape::cylinder && on_path.z() < obstacle.height - 0.01)
        obstacle.position.z() = 0.5 * obstacle.height;
      if (g.overlaps(q0, obstacle, 0.02) || g.overlaps(qt, obstacle, 0.05)) {
        ++in_the_way;
        continue;
      }
      bool met = false;
      for (int i = 1; i < 100 && !met; ++i) {
        double q[3];
        for (int j = 0; j < 3; ++j) q[j] = q0[j] + (i / 100.0) * (qt[j] - q0[j]);
        met = g.overlaps(q, obstacle, 0.0);
      }
      placed = met;
      missed += met ? 0 : 1;
    }
    if (!placed) {
      error =
          "no obstacle placement met the straight path in 2000 tries (targets within 12 cm of the "
          "start " +
          std::to_string(near) + ", not fixatable " + std::to_string(unseen) +
          ", obstacle within 2 cm of the start pose or 5 cm of the target's " +
          std::to_string(in_the_way) + ", not met " + std::to_string(missed) + ")";
      return false;
    }
    std::string world_text;
    if (!world_with_obstacle(s.world, obstacle, world_text, error)) return false;
    for (int mode = 0; mode < 2; ++mode) {
      const bool detour = mode == 0;
      const std::string dir =
          s.out + "/detour/" + std::to_string(k) + (detour ? "-detour" : "-baseline");
      const Outcome o = one_trial(s, xml, dir, world_text, q0, target, detour, g, error);
      if (!error.empty()) return false;
      (detour ? with : without).add(o);
      csv << k << "," << (detour ? "detour" : "baseline") << "," << target.x() << "," << target.y()
          << "," << target.z() << "," << obstacle.name << "," << obstacle.position.x() << ","
          << obstacle.position.y() << "," << obstacle.position.z() << "," << scale << ","
          << o.success << "," << o.error_m << "," << o.contacts << "," << o.time_s << ","
          << tools::csv_text(o.reason) << "\n";
      std::printf("detour %d/%d %s: %s, %d contact(s), error %.1f mm: %s\n", k + 1, s.trials,
                  detour ? "with detours" : "baseline", o.success ? "reached" : "missed",
                  o.contacts, o.error_m * 1000, o.reason.c_str());
      std::fflush(stdout);
    }
  }
  const double frac = with.n ? static_cast<double>(with.within_max_contacts) / with.n : 0.0;
  char success[200];
  std::snprintf(success, sizeof success,
                "the hand within 10 mm of the target at the end (ground truth), with at most 3 "
                "contacts; time in "
                "the daemon's time (the trials' daemons run at time_scale %g)",
                s.time_scale);
  json = {{"world", s.world}, {"with_detour", with.json()}, {"baseline", without.json()},
          {"target", 0.9},    {"met", frac >= 0.9},         {"success", success}};
  return true;
}

}  // namespace handeye::experiment
