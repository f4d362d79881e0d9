// handeye-experiment (also `handeye experiment`): paper A's experiment
// against a running handeyed on the simulated robot, over DDS, on one of
// two protocols (`--protocol`):
//   paper:    paper A's: the sample at each fixation alone, so 350
//             fixations give 350 samples, 300 to train and 50 to test;
//   extended: each fixation also stores one sample per head the hand was
//             seen from on the way to it (the hand off the image centre).
// The steps:
//   1. motor babbling until `--samples` (350) movements have fixated the
//      hand, the movements' generator restarted at `--seed`;
//   2. offline training of both networks on them, the samples of the last
//      `--test` (50) fixations held out, for `--iterations` (44,800)
//      iterations (the daemon writes the learning curves into its state
//      directory);
//   3. self-recognition: babbling again, the fraction of views of the hand
//      that eq. 8 recognises as the hand;
//   4. reach trials to random visible, reachable targets;
//   5. Stop-to-Fixate: for each placement a daemon of its own is started
//      on the bottle world with the bottle put on the hand's path and the
//      trained models, and the hand reaches for the ball behind it;
//   6. detours (detour.hpp): reaches past an invisible obstacle on the way,
//      with detours and without.
//   7. learning while reaching (reaching.hpp): consecutive reaches with
//      the networks learning from each view of the hand, and without;
//   8. the hand without a ball (reaching.hpp): reaches closed on the hand
//      tracker's optical flow against reaches closed on the ball.
// `--only stop_to_fixate|detour|reach_learning|hand` runs step 5, 6, 7 or 8
// alone on the daemon's models; `--only paper` runs steps 1-5, paper A's
// experiment, without the steps beyond it.
// Writes DIR/report.json, the CSVs behind it, and the figures (made by
// figures.py with matplotlib).
//
// Errors are normalised as report.json's "normalisation" says: per output,
// the absolute error divided by that output's range over the test set
// (capped at 1, as paper A's Fig. 8 caps at 100%); a sample's error is the
// mean over its outputs.
#include <unistd.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "client.hpp"
#include "common/cli.hpp"
#include "common/tool_support.hpp"
#include "detour.hpp"
#include "handeye/files.hpp"
#include "handeye/stereo_geometry.hpp"
#include "handeye_dds.hpp"
#include "kinematics.hpp"
#include "overlay.hpp"
#include "platform.hpp"
#include "reaching.hpp"
#include "renderer.hpp"
#include "retina.hpp"
#include "sim_robot.hpp"
#include "world.hpp"

namespace handeye::experiment {
namespace {

namespace fs = std::filesystem;
using tools::csv_text;
using tools::Json;
using tools::spawn;
using tools::stop;

struct Options {
  std::string out;
  int reach_trials = 50, placements = 20;
  std::uint32_t samples = 350, test = 50, iterations = 44'800, recognition_moves = 150;
  std::uint32_t domain = 0;
  std::string dds_config;
  ddsmodel::Identity identity;  // the client's; the Stop-to-Fixate daemons are local and plain
  double time_scale = 3.0;      // for the Stop-to-Fixate daemons
  bool skip_babble = false;     // train on the samples the daemon has stored already
  bool skip_training = false;
  std::uint64_t seed = 1;
  bool paper = true;  // --protocol paper (else extended)
  std::string only;  // "": every step; paper: steps 1-5; stop_to_fixate, detour, reach_learning or hand: that one, on
                     // the daemon's models
  std::string world;  // --world: for Stop-to-Fixate and the detours (else the shipped ones)
  int detour_trials = 20;
  int learning_reaches = 200, hand_trials = 50;
};

constexpr const char* kFooter =
    "Runs paper A's experiment against the handeyed on --domain (else HANDEYE_DDS_DOMAIN,\n"
    "else 0) on the simulated robot. --samples: babbling movements that fixate the hand;\n"
    "each stores its fixated sample (--protocol paper, the default) or that and the hand\n"
    "as seen before the saccades (extended); the samples of the last --test of them are\n"
    "held out. --seed: the babbling movements, reach targets and obstacle placements.\n"
    "--skip-babble trains on the newest --samples samples the daemon has stored already,\n"
    "the last --test held out; --skip-training also keeps its models and curves.\n"
    "The detour trials put an invisible obstacle on the straight path to a reachable\n"
    "target and reach with detours, and without (the baseline). --world FILE: the world\n"
    "they use (its invisible solids are the obstacles; Stop-to-Fixate's also needs its\n"
    "target_ball); default etc/worlds/bottle.yaml and etc/worlds/detour.yaml.\n"
    "reach_learning: 4N consecutive reaches to random targets with the networks learning\n"
    "from each view of the hand (learn_while_reaching), then the same without.\n"
    "hand: N reaches closing the loop on the ball, then the same targets with no ball in\n"
    "the gripper, closing it on the hand tracker's optical flow (hand: flow).\n"
    "Exit status: 0 done (the report says which figures were met), 1 failed, 2 bad usage.";

int usage(const std::string& why) {
  std::fprintf(stderr, "handeye-experiment: %s\nRun 'handeye-experiment --help' for more.\n",
               why.c_str());
  return 2;
}

/// The number before `key` in `text` ("25 samples stored" -> 25), or NaN.
double number_before(const std::string& text, const std::string& key) {
  const auto at = text.find(key);
  if (at == std::string::npos || at == 0) return NAN;
  std::size_t b = at;
  while (b > 0 && text[b - 1] == ' ') --b;
  std::size_t a = b;
  while (a > 0 && (std::isdigit(static_cast<unsigned char>(text[a - 1])) || text[a - 1] == '.'))
    --a;
  return a < b ? std::atof(text.substr(a, b - a).c_str()) : NAN;
}

/// The plugin of component `name` in a daemon's status ("name kind plugin
/// version state" per line), or `fallback` when it has none.
std::string plugin_of(const std::string& components, const std::string& name,
                      const std::string& fallback) {
  std::istringstream lines(components);
  for (std::string line; std::getline(lines, line);) {
    std::istringstream f(line);
    std::string n, kind, plugin;
    if (f >> n >> kind >> plugin && n == name) return plugin;
  }
  return fallback;
}

struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  int column(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return static_cast<int>(i);
    return -1;
  }
};

bool read_csv(const std::string& path, Csv& csv) {
  std::ifstream in(path);
  std::string line;
  if (!std::getline(in, line)) return false;
  std::stringstream h(line);
  for (std::string f; std::getline(h, f, ',');) csv.header.push_back(f);
  while (std::getline(in, line)) {
    std::stringstream r(line);
    std::vector<double> row;
    for (std::string f; std::getline(r, f, ',');) row.push_back(std::atof(f.c_str()));
    if (row.size() == csv.header.size()) csv.rows.push_back(std::move(row));
  }
  return !csv.rows.empty();
}

void say(const char* fmt, const std::string& s) {
  std::printf(fmt, s.c_str());
  std::fflush(stdout);
}

int run(const Options& o) {
  std::string xml;
  const std::string xml_path = o.dds_config;
  if (Result r = read_file(xml_path, xml); !r) {
    std::fprintf(stderr, "handeye-experiment: DDS configuration: %s\n", r.message().c_str());
    return 2;
  }
  fs::create_directories(o.out);
  Client client;
  std::string error, state_dir, components;
  if (!client.open(o.domain, xml, error, o.identity)) {
    std::fprintf(stderr, "handeye-experiment: %s\n", error.c_str());
    return 1;
  }
  if (!client.wait_daemon(30, state_dir, &components)) {
    std::fprintf(stderr, "handeye-experiment: no handeyed answered on domain %u\n", o.domain);
    return 3;
  }
  std::printf("daemon on domain %u, state in %s\n", o.domain, state_dir.c_str());
  // The networks' plugins, for the report and for the Stop-to-Fixate
  // daemons, which load the trained models with them (each model file holds
  // its learner's parameters).
  const std::string forward_plugin = plugin_of(components, "forward", "lwpr");
  const std::string reverse_plugin = plugin_of(components, "reverse", "lwpr");
  auto progress = [](const std::string& s) { say("  %s\r", s); };
  Json report;
  report["paper"] = "A: LWPR hand-eye coordination with Stop-to-Fixate";
  report["protocol"] = o.paper ? "paper" : "extended";
  report["protocol_says"] = o.paper
                                ? "paper A's: each fixation stores its sample alone"
                                : "extended: each fixation stores its sample and one per head the "
                                  "hand was seen from before it";
  report["seed"] = o.seed;
  report["learners"] = {{"forward", forward_plugin}, {"reverse", reverse_plugin}};
  if (forward_plugin == "lwpr" && reverse_plugin == "lwpr") {
    report["learner_parameters"] =
        "Table II (etc/experiment.yaml), except norm_in and norm_out: Table II's 1 is for the "
        "paper's units (mm, pulse widths); in SI units init_D 50 would make one field span the "
        "workspace, so each input is divided by its range over babbled data (init_D 50 is then a "
        "field about 0.14 of each range wide), the reverse network's by 0.8 of it, which gives it "
        "47-52 fields, where the paper has 50 (over the whole range it had 31-34)";
  }
  report["reverse_network"] =
      "j1 j2 j3 -> x y z in visual space (the left camera's frame with the head at home), where "
      "paper A also gives it pan and tilt: the hand's place there depends on the arm alone, and "
      "from fixations alone a network given the head learns it only along the head's path at "
      "fixation";
  report["normalisation"] =
      "per output, |predicted - true| divided by that output's range over the test set, capped at "
      "1; a sample's "
      "error is the mean over its outputs; a curve's error is the mean over the test samples";

  Platform plat;
  std::mt19937_64 rng(o.seed);
  auto uniform = [&](double a, double b) {
    return a + (b - a) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  };
  const bool every_step = o.only.empty(), paper_steps = every_step || o.only == "paper";
  if (paper_steps) {
    // 1. Babbling. A movement whose salience is fixated stores one sample at
    // fixation and one for each head the hand was seen from before it. The
    // split is by movement: the samples of the first --samples minus --test
    // fixations train, those of the last --test fixations test (a sample's
    // companions never straddle the split). Each movement fixates at most
    // once, so asking for as many movements as fixations are missing never
    // overshoots.
    struct Babbled {
      std::uint32_t movements = 0, fixations = 0, samples = 0;
    };
    Babbled train_part, test_part;
    std::uint32_t rounds = 0;
    auto babble_until = [&](std::uint32_t fixations, Babbled& b) {
      for (int fruitless = 0; b.fixations < fixations; ++rounds) {
        if (fruitless == 10) {
          std::fprintf(
              stderr, "handeye-experiment: no fixation in 10 rounds: %u of %u after %u movements\n",
              b.fixations, fixations, b.movements);
          return false;
        }
        const std::uint32_t want = fixations - b.fixations;
        const Reply r = client.send(
            [&](handeye_Command& c) {
              c.kind = handeye_CMD_BABBLE;
              c.count = want;
              c.fixations_only = o.paper;
              c.seed = rounds == 0 ? o.seed : 0;  // the first round restarts the movements
            },
            120, progress);
        if (!r.answered || r.kind != handeye_REPLY_DONE) {
          std::fprintf(stderr, "\nhandeye-experiment: babble: %s\n", r.reason.c_str());
          return false;
        }
        const double s = number_before(r.reason, "samples stored");
        const double f = number_before(r.reason, "fixations");
        if (!std::isfinite(s) || !std::isfinite(f)) {
          std::fprintf(stderr, "\nhandeye-experiment: babble's reply has no counts: %s\n",
                       r.reason.c_str());
          return false;
        }
        if (o.paper && s != f) {
          std::fprintf(stderr,
                       "\nhandeye-experiment: babble stored %.0f samples from %.0f fixations: the "
                       "daemon does not store fixations alone (data model before 6?)\n",
                       s, f);
          return false;
        }
        b.movements += want;
        b.samples += static_cast<std::uint32_t>(s);
        b.fixations += static_cast<std::uint32_t>(f);
        fruitless = f > 0 ? 0 : fruitless + 1;
        std::printf("\nbabble round %u: %s\n", rounds + 1, r.reason.c_str());
      }
      return true;
    };
    std::uint32_t train_samples = o.samples - o.test, test_samples = o.test;
    if (o.skip_babble) {
      std::printf("babbling skipped: training on the newest %u stored samples\n", o.samples);
    } else {
      if (!babble_until(o.samples - o.test, train_part) || !babble_until(o.test, test_part))
        return 1;
      train_samples = train_part.samples;
      test_samples = test_part.samples;
    }
    report["babble"] = {
        {"skipped", o.skip_babble},
        {"movements", train_part.movements + test_part.movements},
        {"fixations", train_part.fixations + test_part.fixations},
        {"samples", train_samples + test_samples},
        {"split", o.skip_babble ? "the newest samples, the last held out"
                  : o.paper     ? "by fixation: the last fixations' samples held out"
                                : "by movement: the samples of the last fixations held out, with "
                                  "the heads they were seen from"},
        {"paper", "[350 movements, 300 training and 50 test samples, all fixated]"}};

    // 2. Offline training.
    Reply t;
    if (o.skip_training) {
      t.kind = handeye_REPLY_DONE;
      t.answered = true;
      t.reason = "training skipped: the daemon's models and last curves";
    } else {
      t = client.send(
          [&](handeye_Command& c) {
            c.kind = handeye_CMD_TRAIN;
            c.count = o.iterations;
            c.test = test_samples;
            c.samples = train_samples + test_samples;
          },
          900, progress);
    }
    if (!t.answered || t.kind != handeye_REPLY_DONE) {
      std::fprintf(stderr, "\nhandeye-experiment: train: %s\n", t.reason.c_str());
      return 1;
    }
    std::printf("\n%s\n", t.reason.c_str());
    for (const char* net : {"forward", "reverse"}) {
      const std::string from = state_dir + "/" + net + ".curve.csv";
      std::error_code ec;
      fs::copy_file(from, o.out + "/" + net + "_curve.csv", fs::copy_options::overwrite_existing,
                    ec);
      fs::copy_file(from + ".test.csv", o.out + "/" + net + "_test.csv",
                    fs::copy_options::overwrite_existing, ec);
      if (ec) {
        std::fprintf(stderr, "handeye-experiment: %s: %s\n", from.c_str(), ec.message().c_str());
        return 1;
      }
    }
    Csv fwd, rev, rev_test;
    if (!read_csv(o.out + "/forward_curve.csv", fwd) ||
        !read_csv(o.out + "/reverse_curve.csv", rev) ||
        !read_csv(o.out + "/reverse_test.csv", rev_test)) {
      std::fprintf(stderr, "handeye-experiment: the learning curves are unreadable\n");
      return 1;
    }
    auto rfs = [](const Csv& c) {
      std::ostringstream s;
      s << "[";
      for (int k = 0; k < 3; ++k)
        s << (k ? ", " : "")
          << c.rows.back()[static_cast<std::size_t>(c.column("rf_" + std::to_string(k)))];
      return s.str() + "]";
    };
    double fwd600 = NAN;
    for (const auto& row : fwd.rows)
      if (row[0] == 600) fwd600 = row[static_cast<std::size_t>(fwd.column("error_mean"))];
    const double rev_frac =
        rev.rows.back()[static_cast<std::size_t>(rev.column("fraction_below_0_05"))];
    const double fwd_final = fwd.rows.back()[static_cast<std::size_t>(fwd.column("error_mean"))];
    report["training"] = {{"iterations", o.iterations},
                          {"train_samples", train_samples},
                          {"test_samples", test_samples},
                          {"daemon_says", t.reason}};
    report["reverse"] = {
        {"fraction_error_below_0_05", rev_frac},
        {"target", 0.96},
        {"met", rev_frac >= 0.96},
        {"receptive_fields", rfs(rev)},
        {"final_error_mean", rev.rows.back()[static_cast<std::size_t>(rev.column("error_mean"))]},
        {"paper", "[96% below 0.05, 50 RFs]"}};
    report["forward"] = {{"error_after_600_iterations", fwd600},
                         {"target", 0.10},
                         {"met", fwd600 < 0.10},
                         {"final_error_mean", fwd_final},
                         {"receptive_fields", rfs(fwd)},
                         {"paper", "[<10% after 600 iterations, 108 RFs]"}};

    // 3. Self-recognition after training.
    const Reply sr = client.send(
        [&](handeye_Command& c) {
          c.kind = handeye_CMD_BABBLE;
          c.count = o.recognition_moves;
          c.fixations_only = o.paper;
        },
        120, progress);
    const double seen = number_before(sr.reason, "times, recognised");
    const double recognised = number_after(sr.reason, "recognised ");
    const double sr_frac = seen > 0 ? recognised / seen : 0.0;
    std::printf("\nself-recognition: %s\n", sr.reason.c_str());
    report["self_recognition"] = {{"fraction", sr_frac},
                                  {"target", 0.95},
                                  {"met", sr_frac >= 0.95},
                                  {"hand_seen", std::isfinite(seen) ? seen : 0},
                                  {"recognised", std::isfinite(recognised) ? recognised : 0},
                                  {"movements", o.recognition_moves},
                                  {"threshold_m", 0.02},
                                  {"measured",
                                   "babbling after training, eq. 8 once per movement on the first "
                                   "view where the image's edge does not cut "
                                   "the hand: in 3-D in the central area, else in the image (the "
                                   "pixel distance at the predicted depth)"},
                                  {"paper", "[eq. 8, threshold 20 (mm)]"}};

    // 4. Reach trials.
    std::ofstream reach_csv(o.out + "/reach.csv");
    reach_csv << "trial,x,y,z,outcome,error_m,open_loop_m,visual_error_m,eye_hand_error_m\n";
    std::vector<double> errors, open_loop, eye_bias;
    int within = 0, trials = 0;
    for (int k = 0; k < o.reach_trials; ++k) {
      const Eigen::Vector3d target = random_target(plat, rng);  // the generator's draws as before
      const ReachOutcome r = reach_once(client, plat, target);
      const double err = r.error_m, ol = r.open_loop_m;
      if (std::isfinite(r.eye_hand_m)) eye_bias.push_back(r.eye_hand_m);
      ++trials;
      if (std::isfinite(err)) {
        errors.push_back(err);
        if (err <= 0.010) ++within;
      }
      if (std::isfinite(ol)) open_loop.push_back(ol);
      reach_csv << k << "," << target.x() << "," << target.y() << "," << target.z() << ","
                << (r.done ? "reached" : "failed") << "," << err << "," << ol << "," << r.visual_m
                << "," << r.eye_hand_m << "\n";
      std::printf("reach %d/%d: %s\n", k + 1, o.reach_trials, r.reason.c_str());
    }
    reach_csv.close();
    const Percentile pe = percentile(errors), po = percentile(open_loop), pb = percentile(eye_bias);
    const double reach_frac = trials > 0 ? static_cast<double>(within) / trials : 0.0;
    auto spread = [](const Percentile& p) {
      return Json{{"p50", p.p50}, {"p95", p.p95}, {"max", p.max}};
    };
    report["reach"] = {
        {"fraction_within_10mm", reach_frac},
        {"target", 0.95},
        {"met", reach_frac >= 0.95},
        {"trials", trials},
        {"error_m", spread(pe)},
        {"open_loop_error_m", spread(po)},
        {"eye_hand_error_m", spread(pb)},
        {"measured",
         "ground truth: the simulator's hand at the final joint states; open loop: the eye's "
         "measure "
         "after the forward network's move; eye_hand_error: the eye's 3-D position of the hand "
         "against the simulator's"},
        {"paper", "[iCub demo tolerance 1 cm]"}};
  }  // steps 1-4

  // The models, for the daemons of the steps below.
  const Reply saved = client.send([](handeye_Command& c) { c.kind = handeye_CMD_SAVE; }, 30);
  if (saved.kind != handeye_REPLY_DONE) {
    std::fprintf(stderr, "handeye-experiment: save: %s\n", saved.reason.c_str());
    return 1;
  }
  const fs::path bin = fs::read_symlink("/proc/self/exe").parent_path();
  const std::string src = HANDEYE_SOURCE_DIR;
  // The daemons of the steps below: each on a world of its own, with the
  // trained models, on the next domain.
  TrialSetup trials;
  trials.out = o.out;
  trials.models = state_dir;
  trials.forward_plugin = forward_plugin;
  trials.reverse_plugin = reverse_plugin;
  trials.xml_path = xml_path;
  trials.bin = bin.string();
  trials.domain = o.domain + 1;
  trials.seed = o.seed;
  trials.time_scale = o.time_scale;
  if (paper_steps || o.only == "stop_to_fixate") {
    // 5. Stop-to-Fixate placements, each on a daemon of its own.
    const std::string stf_world = o.world.empty() ? src + "/etc/worlds/bottle.yaml" : o.world;
    const vision::Retina retina(plat.c.stereo.intrinsics);
    const CameraIntrinsics& k = plat.c.stereo.intrinsics;
    sim::World bottle_world;
    if (!sim::load_world(stf_world, bottle_world, error)) {
      std::fprintf(stderr, "handeye-experiment: %s\n", error.c_str());
      return 1;
    }
    const sim::Object* ball = bottle_world.find("target_ball");
    const std::vector<int> hidden = hidden_solids(bottle_world);
    if (ball == nullptr || hidden.empty()) {
      std::fprintf(
          stderr,
          "handeye-experiment: %s: Stop-to-Fixate needs an object named target_ball and an "
          "invisible solid to put on the way to it\n",
          stf_world.c_str());
      return 2;
    }
    const Eigen::Vector3d ball_at = ball->position;
    const sim::Object bottle = bottle_world.objects[static_cast<std::size_t>(hidden.front())];
    // The hand's start and its joint-space path to the ball (what reach's
    // minimum-jerk open loop follows, the forward network permitting).
    double q0[3], q1[3];
    for (int j = 0; j < 3; ++j)
      q0[j] = plat.c.calibration[static_cast<std::size_t>(j)].to_rad(
          plat.c.initial_pw[static_cast<std::size_t>(j)]);
    // The hand reaches towards the ball: the farthest point on the way from
    // where the hand starts that the arm can reach and the head can fixate
    // (the ball itself, low on the table, is beyond the arm).
    const Eigen::Vector3d start_hand = plat.hand(q0);
    Eigen::Vector3d reach_at = ball_at;
    bool reachable = false;
    for (int step = 0; step <= 14 && !reachable; ++step) {
      const double f = 1.0 - 0.05 * step;
      reach_at = start_hand + f * (ball_at - start_hand);
      reach_at.z() = std::max(reach_at.z(), 0.05);
      double pan = 0, tilt = 0;
      reachable = plat.inverse(reach_at, q1) && plat.fixatable(reach_at, pan, tilt);
    }
    if (!reachable) {
      std::fprintf(stderr, "handeye-experiment: nothing on the way to the ball is in reach\n");
      return 1;
    }
    std::ofstream stf_csv(o.out + "/stop_to_fixate.csv");
    stf_csv << "placement,bottle_x,bottle_y,touched,stopped,fixated,fixation_s,contact_x,contact_y,"
               "contact_z,outcome\n";
    int touched_n = 0, success_n = 0;
    for (int p = 0; p < o.placements; ++p) {
      // The bottle on the path, between 40% and 75% of the way.
      double s = uniform(0.4, 0.75);
      const double shape = s * s * s * (10 + s * (-15 + 6 * s));
      double qs[3];
      for (int j = 0; j < 3; ++j) qs[j] = q0[j] + (q1[j] - q0[j]) * shape;
      const Eigen::Vector3d on_path = plat.hand(qs);
      const double bx = on_path.x() + uniform(-0.01, 0.01), by = on_path.y() + uniform(-0.01, 0.01);
      const std::string dir = o.out + "/stf/" + std::to_string(p);
      std::string world_text;
      {
        // Move the bottle (the world's first invisible solid) onto the path.
        sim::Object moved = bottle;
        moved.position.x() = bx;
        moved.position.y() = by;
        if (!world_with_obstacle(stf_world, moved, world_text, error)) {
          std::fprintf(stderr, "handeye-experiment: %s\n", error.c_str());
          return 1;
        }
      }
      TrialDaemon helper;
      bool touched = false, stopped = false, fixated = false;
      double fixation_s = NAN;
      Eigen::Vector3d contact = Eigen::Vector3d::Constant(NAN);
      std::string outcome = "no daemon";
      if (helper.start(trials, xml, dir, world_text,
                       trial_daemon_config(dir, trials, "", "after_contact: abort"), error)) {
        Client& h = helper.client();
        const Reply r = h.send(
            [&](handeye_Command& c) {
              c.kind = handeye_CMD_REACH;
              for (int i = 0; i < 3; ++i) c.target[i] = reach_at(i);
              c.tolerance = 0.004;
              c.timeout_s = 20;
            },
            60);
        std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // the fixation's second
        outcome = r.reason;
        std::int64_t contact_ns = -1;
        for (const handeye_Event& e : h.events()) {
          if (e.kind == handeye_EV_TOUCH && contact_ns < 0) {
            contact_ns = e.stamp_ns;
            contact = Eigen::Vector3d(e.position[0], e.position[1], e.position[2]);
          }
        }
        touched = contact_ns >= 0;
        if (touched) {
          const auto js = h.joints();
          // Stopped in the cycle of contact: the arm's commands do not change
          // after it.
          const JointRecord* first = nullptr;
          double drift = 0;
          for (const JointRecord& j : js) {
            if (j.stamp_ns < contact_ns + 1'000'000 || j.stamp_ns > contact_ns + 500'000'000)
              continue;
            if (first == nullptr) first = &j;
            for (int a = 0; a < 3; ++a)
              drift = std::max(drift, std::abs(j.command[static_cast<std::size_t>(a)] -
                                               first->command[static_cast<std::size_t>(a)]));
          }
          stopped = first != nullptr && drift < 1e-3;
          // Within 1 s the contact point projects into the central area.
          for (const JointRecord& j : js) {
            if (j.stamp_ns < contact_ns || j.stamp_ns > contact_ns + 1'000'000'000) continue;
            const Eigen::Vector3d c =
                left_camera_in_root(plat.c.stereo, j.position[sim::kPan], j.position[sim::kTilt])
                    .inverse() *
                contact;
            double u = 0, v = 0;
            if (project(k, c, u, v) && std::hypot(u - retina.centre_u(), v - retina.centre_v()) <=
                                           retina.central_radius()) {
              fixated = true;
              fixation_s = static_cast<double>(j.stamp_ns - contact_ns) * 1e-9;
              break;
            }
          }
          if (p == 0) {
            // Fig. 12's strip: before the reach, at contact, after fixation.
            sim::Renderer renderer(plat.c.stereo, plat.c.arm, bottle_world, plat.c.render);
            StereoFrame frame;
            renderer.allocate(frame);
            std::vector<cv::Mat> strip;
            const std::int64_t at[3] = {
                js.empty() ? 0 : js.front().stamp_ns, contact_ns,
                contact_ns + static_cast<std::int64_t>(
                                 (std::isfinite(fixation_s) ? fixation_s : 1.0) * 1e9)};
            for (std::int64_t when : at) {
              const JointRecord* best = js.empty() ? nullptr : &js.front();
              for (const JointRecord& j : js)
                if (std::abs(j.stamp_ns - when) < std::abs(best->stamp_ns - when)) best = &j;
              if (best == nullptr) break;
              sim::SceneState sc;
              for (int a = 0; a < 3; ++a) sc.arm[a] = best->position[static_cast<std::size_t>(a)];
              sc.pan = sc.measured_pan = best->position[sim::kPan];
              sc.tilt = sc.measured_tilt = best->position[sim::kTilt];
              renderer.render(sc, frame);
              cv::Mat img = vision::overlay(frame, retina, PerceptSet{});
              const Eigen::Vector3d c =
                  left_camera_in_root(plat.c.stereo, sc.pan, sc.tilt).inverse() * contact;
              double u = 0, v = 0;
              if (project(k, c, u, v))
                cv::drawMarker(img, cv::Point(static_cast<int>(u), static_cast<int>(v)),
                               cv::Scalar(255, 0, 255), cv::MARKER_CROSS, 30, 3);
              strip.push_back(img);
            }
            if (strip.size() == 3) {
              cv::Mat row;
              cv::hconcat(strip, row);
              cv::Mat small;
              cv::resize(row, small, cv::Size(), 0.5, 0.5);
              cv::imwrite(o.out + "/fig12_stop_to_fixate.png", small);
            }
          }
        }
      }
      if (touched) ++touched_n;
      if (touched && stopped && fixated) ++success_n;
      stf_csv << p << "," << bx << "," << by << "," << touched << "," << stopped << "," << fixated
              << "," << fixation_s << "," << contact.x() << "," << contact.y() << "," << contact.z()
              << "," << csv_text(outcome) << "\n";
      std::printf("placement %d/%d: touched %d stopped %d fixated %d (%.3f s): %s\n", p + 1,
                  o.placements, touched, stopped, fixated, fixation_s, outcome.c_str());
    }
    stf_csv.close();
    const double stf_frac = o.placements > 0 ? static_cast<double>(success_n) / o.placements : 0.0;
    char success[256];
    std::snprintf(
        success, sizeof success,
        "the arm's commands held from the cycle of contact on, and within 1 s the contact point "
        "(the "
        "simulator's, ground truth) projects inside the retina's central area (radius %g px)",
        retina.central_radius());
    report["stop_to_fixate"] = {
        {"success_fraction", stf_frac}, {"target", 0.95},       {"met", stf_frac >= 0.95},
        {"placements", o.placements},   {"touched", touched_n}, {"succeeded", success_n},
        {"success", success},           {"world", stf_world},   {"paper", "[Fig. 12]"}};
  }  // step 5

  if (every_step || o.only == "detour") {
    // 6. Detours around what the eye cannot see (detour.hpp).
    DetourSetup d;
    static_cast<TrialSetup&>(d) = trials;
    d.world = o.world.empty() ? src + "/etc/worlds/detour.yaml" : o.world;
    d.trials = o.detour_trials;
    Json json;
    if (!detour_trials(d, json, error)) {
      std::fprintf(stderr, "handeye-experiment: detour: %s\n", error.c_str());
      return 1;
    }
    report["detour"] = json;
  }
  const std::string babble_world = src + "/etc/worlds/babble.yaml";
  if (every_step || o.only == "reach_learning") {
    // 7. Learning while reaching (reaching.hpp).
    Json json;
    if (!reach_learning_trials(trials, babble_world, o.learning_reaches, json, error)) {
      std::fprintf(stderr, "handeye-experiment: reach_learning: %s\n", error.c_str());
      return 1;
    }
    report["reach_learning"] = json;
  }
  if (every_step || o.only == "hand") {
    // 8. The hand without a ball: its optical flow against the ball (reaching.hpp).
    Json json;
    if (!hand_trials(trials, babble_world, o.hand_trials, json, error)) {
      std::fprintf(stderr, "handeye-experiment: hand: %s\n", error.c_str());
      return 1;
    }
    report["hand"] = json;
  }
  report["steps"] = every_step ? "all" : o.only == "paper" ? "1-5 (paper A's)" : o.only;
  if (Result r =
          write_file_atomically(o.out + "/report.json",
                                report.dump(2, ' ', false, Json::error_handler_t::replace) + "\n");
      !r) {
    std::fprintf(stderr, "handeye-experiment: %s\n", r.message().c_str());
    return 1;
  }
  // The figures (of the steps that ran).
  if (!paper_steps && o.only != "reach_learning") {
    std::printf("report: %s/report.json\n", o.out.c_str());
    return 0;
  }
  const std::string script = src + "/tools/experiment/figures.py";
  const pid_t fig = spawn({"/usr/bin/python3", script, o.out}, o.out + "/figures.log");
  const int status = tools::wait_for(fig);
  std::printf("report: %s/report.json%s\n", o.out.c_str(),
              WIFEXITED(status) && WEXITSTATUS(status) == 0 ? " (figures beside it)"
                                                            : " (figures failed: see figures.log)");
  return 0;
}

}  // namespace
}  // namespace handeye::experiment

int main(int argc, char** argv) {
  using handeye::experiment::Options;
  using handeye::experiment::usage;
  using handeye::tools::whole_in;
  Options o;
  std::string domain_text, identity_text, protocol = "paper";
  int trials = 0;
  CLI::App app(
      "handeye-experiment: paper A's experiment against a running handeyed on the simulated robot.",
      "handeye-experiment");
  handeye::tools::configure(app);
  app.add_option("--out", o.out, "the directory for report.json, its CSVs and figures")->required();
  app.add_option("--protocol", protocol,
                 "paper: each fixation's sample alone; extended: and the views before it")
      ->check(CLI::IsMember({"paper", "extended"}));
  handeye::tools::no_default(app.add_option("--trials", trials,
                                            "N reach trials, Stop-to-Fixate placements, detour and "
                                            "hand trials, 4N reach_learning reaches "
                                            "(default 50, 20, 20, 50, 200)"))
      ->check(whole_in(1, 10000));
  app.add_option("--domain", domain_text, "the daemon's DDS domain")
      ->envname("HANDEYE_DDS_DOMAIN")
      ->check(whole_in(0, 231));
  handeye::tools::no_default(app.add_option("--dds-config", o.dds_config,
                                            "Cyclone DDS configuration (else HANDEYE_DDS_CONFIG)"));
  app.add_option("--identity", identity_text,
                 "DDS Security identity DIR/NAME (else HANDEYE_DDS_IDENTITY)")
      ->envname("HANDEYE_DDS_IDENTITY");
  app.add_option("--samples", o.samples, "babbling movements that fixate the hand")
      ->check(whole_in(10, 100000));
  app.add_option("--test", o.test, "the last fixations' samples held out")
      ->check(whole_in(1, 100000));
  app.add_option("--iterations", o.iterations, "offline training iterations")
      ->check(whole_in(1, 100000000));
  app.add_option("--seed", o.seed, "the babbling movements, reach targets and placements")
      ->check(whole_in(0, 4.6e18));
  app.add_option("--recognition", o.recognition_moves,
                 "babbling movements for self-recognition after training")
      ->check(whole_in(1, 100000));
  app.add_flag("--skip-babble", o.skip_babble, "train on the samples stored already");
  app.add_flag("--skip-training", o.skip_training,
               "keep the daemon's models and curves too (implies --skip-babble)");
  app.add_option("--only", o.only,
                 "that step alone, on the models the daemon has; paper: steps 1-5, paper A's "
                 "experiment, without the steps beyond it")
      ->check(CLI::IsMember({"paper", "stop_to_fixate", "detour", "reach_learning", "hand"}));
  app.add_option("--world", o.world, "the world for Stop-to-Fixate and the detours")
      ->check(CLI::ExistingFile);
  app.footer(handeye::experiment::kFooter);
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  o.paper = protocol == "paper";
  if (o.skip_training) o.skip_babble = true;
  if (trials > 0) {
    o.reach_trials = o.placements = o.detour_trials = o.hand_trials = trials;
    o.learning_reaches = 4 * trials;
  }
  if (!identity_text.empty()) {
    std::string why;
    if (!handeye::ddsmodel::parse_identity(identity_text, o.identity, why) ||
        !handeye::ddsmodel::check_identity(o.identity, why))
      return usage("--identity / HANDEYE_DDS_IDENTITY: " + why);
  }
  if (o.test + 2 > o.samples) return usage("--test must leave samples to train on");
  if (!domain_text.empty()) o.domain = static_cast<std::uint32_t>(std::stoul(domain_text));
  if (o.dds_config.empty()) {
    if (const char* e = std::getenv("HANDEYE_DDS_CONFIG"))
      o.dds_config = e;
    else
      o.dds_config = std::string(HANDEYE_SOURCE_DIR) + "/etc/cyclonedds.xml";
  }
  return handeye::experiment::run(o);
}
