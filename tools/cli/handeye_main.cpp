// handeye: the command-line DDS client of handeyed, for people and scripts.
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/cli.hpp"
#include "common/tool_support.hpp"
#include "handeye/client.hpp"
#include "handeye/files.hpp"

namespace {

constexpr int kDone = 0, kFailed = 1, kUsage = 2, kNoDaemon = 3;

using handeye::tools::default_dds_config;
using handeye::tools::Json;
using handeye::tools::print_json;
using handeye::tools::rounded;

const char* const kFooter =
    "The domain is --domain, else HANDEYE_DDS_DOMAIN, else 0. --identity (else "
    "HANDEYE_DDS_IDENTITY)\n"
    "joins with DDS Security as DIR/NAME (handeye-security identity DIR NAME --role R).\n"
    "With --json, every line written is one JSON object (JSON Lines).\n"
    "Exit status: 0 done, 1 rejected or failed, 2 bad usage, 3 no daemon answered. --timeout is\n"
    "how long to wait for the first reply; once the daemon has accepted a command, the client\n"
    "waits for its end for as long as the daemon is there (the goal's own timeout applies in the\n"
    "daemon). 'handeye COMMAND --help' tells of each command.";

// What the command line asks for.
struct Request {
  std::string domain_text, dds_config, identity_text;
  double timeout_s = 3.0;
  bool json = false;
  enum class Show {
    command,
    status,
    obstacles,
    watch,
    events,
    percepts,
    camera
  } show = Show::command;
  handeye::client::Command cmd;
  double stream_s = 1e30;
  std::string camera_out = "camera.jpg";
  long camera_frames = 1;
  std::vector<std::string> experiment_args;
  bool experiment = false;
  // The values of options that select the command's kind.
  double xyz[3] = {0, 0, 0};
  bool object = false, cancel = false, release = false, clear = false;
  std::vector<std::string> moves;
};

// NAME=RAD: the joint's name and the value, or why not.
std::string joint_value(const std::string& s, std::string& name, double& rad) {
  const auto eq = s.find('=');
  if (eq == std::string::npos || eq == 0 || !handeye::tools::all_number(s.substr(eq + 1), rad))
    return "'" + s + "' is not NAME=RAD";
  if (eq > 32) return "'" + s.substr(0, eq) + "' is too long a name";
  name = s.substr(0, eq);
  return {};
}

// The commands and their options, into `r`.
void define(CLI::App& app, Request& r) {
  using K = handeye::client::Command::Kind;
  using handeye::tools::no_default;
  using handeye::tools::number;
  using handeye::tools::positive;
  using handeye::tools::whole_in;
  using Show = Request::Show;
  handeye::tools::configure(app);
  app.add_option("--domain", r.domain_text, "DDS domain (0..232)")
      ->envname("HANDEYE_DDS_DOMAIN")
      ->check(whole_in(0, 232));
  app.add_option("--timeout", r.timeout_s, "seconds to wait for the first reply")
      ->check(positive());
  app.add_flag("--json", r.json, "JSON Lines output");
  app.add_option("--dds-config", r.dds_config,
                 "Cyclone DDS configuration (else HANDEYE_DDS_CONFIG)");
  app.add_option("--identity", r.identity_text, "DDS Security identity DIR/NAME");
  app.require_subcommand(1);

  auto show = [&r](CLI::App* sub, Show what) { sub->callback([&r, what] { r.show = what; }); };
  auto goal_timeout = [&r](CLI::App* sub) {
    sub->add_option("--goal-timeout", r.cmd.timeout_s, "seconds the daemon gives the goal")
        ->check(positive());
  };
  auto kind = [&r](CLI::App* sub, K k) { sub->callback([&r, k] { r.cmd.kind = k; }); };

  show(app.add_subcommand("status", "the daemon's latched status"), Show::status);

  for (const auto& [name, what, help] :
       {std::tuple{"watch", Show::watch, "stream joint states (measured and commanded)"},
        std::tuple{"events", Show::events, "stream events (goals, touches, faults, reconnections)"},
        std::tuple{"percepts", Show::percepts, "stream what the eye sees, frame by frame"}}) {
    CLI::App* sub = app.add_subcommand(name, help);
    sub->add_option("--seconds", r.stream_s, "for how long (default: until interrupted)")
        ->check(positive());
    show(sub, what);
  }

  CLI::App* camera = app.add_subcommand(
      "camera", "the eye's view from the camera topic (the left image, the retina drawn on it)");
  camera->add_option("--out", r.camera_out, "the JPEG file written")
      ->check(CLI::NonexistentPath | CLI::ExistingFile);
  camera->add_option("--frames", r.camera_frames, "how many images")->check(whole_in(1, 1e6));
  show(camera, Show::camera);

  CLI::App* reach =
      app.add_subcommand("reach", "reach a point in the root frame (m), or the salient object");
  for (int k = 0; k < 3; ++k)
    no_default(reach->add_option(std::string(1, static_cast<char>('x' + k)), r.xyz[k], "m")
                   ->check(number()));
  reach->add_flag("--object", r.object, "reach the salient object instead")->excludes("x");
  reach->add_option("--tolerance", r.cmd.tolerance, "m")->check(number());
  goal_timeout(reach);
  reach->callback([&r, reach] {
    // Sent as given (NaN and infinity included): the daemon says why it refuses.
    if (r.object) {
      r.cmd.kind = K::reach_object;
      return;
    }
    if (reach->count("z") == 0) throw CLI::ValidationError("X Y Z (m), or --object, are needed");
    r.cmd.kind = K::reach;
    for (int k = 0; k < 3; ++k) r.cmd.target[k] = r.xyz[k];
  });

  CLI::App* look = app.add_subcommand("look", "fixate a point in the root frame (m)");
  for (int k = 0; k < 3; ++k)
    no_default(look->add_option(std::string(1, static_cast<char>('x' + k)), r.xyz[k], "m")
                   ->check(number()))
        ->required();
  look->callback([&r] {
    r.cmd.kind = K::look;
    for (int k = 0; k < 3; ++k) r.cmd.target[k] = r.xyz[k];
  });

  CLI::App* move =
      app.add_subcommand("move", "move joints (minimum jerk, safe speed), then hold them there");
  move->add_option("joints", r.moves, "NAME=RAD, at most 8")
      ->required()
      ->check(CLI::Validator(
          [](std::string& s) -> std::string {
            std::string name;
            double rad = 0;
            return joint_value(s, name, rad);
          },
          "NAME=RAD"));
  goal_timeout(move);
  move->callback([&r] {
    if (r.moves.size() > 8) throw CLI::ValidationError("at most 8 joints at once");
    r.cmd.kind = K::move;
    for (const std::string& m : r.moves) {
      std::string name;
      double rad = 0;
      joint_value(m, name, rad);  // checked by the option's validator
      r.cmd.joints.emplace_back(name, rad);
    }
  });

  CLI::App* track =
      app.add_subcommand("track", "fixate the largest salience and hold it (until stop)");
  track->add_option("--for", r.cmd.timeout_s, "seconds")->check(positive());
  kind(track, K::track);
  CLI::App* saccades =
      app.add_subcommand("calibrate-saccades", "learn the saccade map on a still salient point");
  goal_timeout(saccades);
  kind(saccades, K::calibrate_saccades);

  CLI::App* babble =
      app.add_subcommand("babble", "N babbling movements (paper A Fig. 5); samples are stored");
  babble->add_option("N", r.cmd.count, "movements")->required()->check(whole_in(1, 1e6));
  babble->add_option("--seed", r.cmd.seed, "restart the movements at S")
      ->check(whole_in(1, 0x1p53));
  babble->add_flag("--fixations-only", r.cmd.fixations_only,
                   "the sample at fixation alone, not the views before it");
  kind(babble, K::babble);

  CLI::App* train = app.add_subcommand(
      "train", "offline training on the stored samples (the last --test held out)");
  train->add_option("NETWORK", r.cmd.name, "forward or reverse (default: both)");
  CLI::Option* its =
      train->add_option("--iterations", r.cmd.count, "at most 10,000,000")->check(whole_in(0, 4e9));
  CLI::Option* test =
      train->add_option("--test", r.cmd.test, "samples held out")->check(whole_in(0, 4e9));
  CLI::Option* samples =
      train->add_option("--samples", r.cmd.samples, "the newest N")->check(whole_in(0, 4e9));
  train->add_flag("--cancel", r.cancel, "end the training runs going on (stop ends them too)")
      ->excludes(its)
      ->excludes(test)
      ->excludes(samples);
  train->callback([&r] { r.cmd.kind = r.cancel ? K::train_cancel : K::train; });

  for (const auto& [name, k, help] :
       {std::tuple{"save", K::save, "save the networks' models (in the state directory)"},
        std::tuple{"load", K::load, "load the networks' models (from the state directory)"}}) {
    CLI::App* sub = app.add_subcommand(name, help);
    sub->add_option("NETWORK", r.cmd.name, "forward or reverse (default: both)");
    sub->add_option("FILE", r.cmd.value, "in the state directory");
    kind(sub, k);
  }

  CLI::App* estop =
      app.add_subcommand("estop", "emergency stop (the drives hold; nothing moves until released)");
  estop->add_flag("--release", r.release, "release the e-stop");
  estop->callback([&r] { r.cmd.kind = r.release ? K::estop_release : K::estop; });

  CLI::App* obstacles = app.add_subcommand(
      "obstacles", "the obstacle map (what the arm met and the eye did not see), or clear it");
  obstacles->add_flag("--clear", r.clear, "clear the map (and its file)");
  obstacles->callback([&r] {
    if (r.clear)
      r.cmd.kind = K::clear_obstacles;
    else
      r.show = Show::obstacles;
  });

  CLI::App* reload = app.add_subcommand("reload", "reload a component's plugin from disk");
  reload->add_option("COMPONENT", r.cmd.name)->required();
  kind(reload, K::reload);
  CLI::App* learner = app.add_subcommand("learner", "the networks' learners");
  learner->require_subcommand(1);
  CLI::App* set = learner->add_subcommand("set", "swap a network's learner plugin");
  set->add_option("NETWORK", r.cmd.name)->required();
  set->add_option("PLUGIN", r.cmd.value)->required();
  kind(set, K::set_learner);

  for (const auto& [name, k, help] :
       {std::tuple{"explore", K::explore, "look for an object (thesis B: explore, confirm, grasp)"},
        std::tuple{"confirm", K::confirm, "confirm what explore found"},
        std::tuple{"reject", K::reject, "reject what explore found"},
        std::tuple{"grasp", K::grasp, "close the hand"},
        std::tuple{"release", K::release, "open the hand"},
        std::tuple{"home", K::home, "go to the home pose"},
        std::tuple{"stop", K::stop, "end the goals and training runs going on"},
        std::tuple{"workspace", K::workspace,
                   "where the arm reaches, as the reverse network knows it"},
        std::tuple{"plugins", K::status, "the components and their plugins"}})
    kind(app.add_subcommand(name, help), k);

  CLI::App* experiment = app.add_subcommand(
      "experiment", "paper A's experiment (handeye-experiment --help tells of its options)");
  experiment->prefix_command();
  experiment->fallthrough(false);  // its --help too is handeye-experiment's
  experiment->set_help_flag();
  experiment->allow_extras();
  experiment->callback([&r, experiment] {
    r.experiment = true;
    r.experiment_args = experiment->remaining();
  });
  app.footer(kFooter);  // the program's alone, not its commands'
}

}  // namespace

int main(int argc, char** argv) {
  Request r;
  r.cmd.tolerance = 0.01;
  r.cmd.timeout_s = 30;
  CLI::App app("handeye: the command-line DDS client of handeyed, for people and scripts.",
               "handeye");
  define(app, r);
  if (const int status = handeye::tools::parse(app, argc, argv); status >= 0) return status;
  const std::string& domain_text = r.domain_text;
  const std::string& dds_config = r.dds_config;
  const std::string& identity_text = r.identity_text;
  const double timeout_s = r.timeout_s;
  const bool json = r.json;
  if (r.experiment) {
    // Paper A's experiment is its own program, beside this one.
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    const std::string prog = (exe.parent_path() / "handeye-experiment").string();
    std::vector<std::string> a{prog};
    if (!domain_text.empty()) a.insert(a.end(), {"--domain", domain_text});
    if (!dds_config.empty()) a.insert(a.end(), {"--dds-config", dds_config});
    if (!identity_text.empty()) a.insert(a.end(), {"--identity", identity_text});
    a.insert(a.end(), r.experiment_args.begin(), r.experiment_args.end());
    std::vector<char*> argv2;
    for (auto& x : a) argv2.push_back(x.data());
    argv2.push_back(nullptr);
    execv(prog.c_str(), argv2.data());
    std::fprintf(stderr, "handeye: %s: %s\n", prog.c_str(), std::strerror(errno));
    return kUsage;
  }
  const auto domain = static_cast<std::uint32_t>(domain_text.empty() ? 0 : std::stoul(domain_text));
  const handeye::client::Command& cmd = r.cmd;
  using Show = Request::Show;

  // Everything below goes through handeye::client (the installed client
  // library): no DDS code here.
  namespace hc = handeye::client;
  hc::Options options;
  options.domain = domain;
  options.config_file = dds_config.empty() ? default_dds_config() : dds_config;
  options.identity = identity_text;  // empty: HANDEYE_DDS_IDENTITY, else none
  char host[64] = "host";
  gethostname(host, sizeof host - 1);
  options.name = "cli-";
  options.name += std::to_string(getpid());
  options.name += '@';
  options.name += host;
  hc::Client c(options);
  if (!c.connected()) {
    std::fprintf(stderr, "handeye: %s\n", c.error().c_str());
    // A file that cannot be read, or an identity that is not one, is
    // usage; DDS (or DDS Security) refusing is a failure.
    return c.failure() == hc::Client::Failure::options ? kUsage : kFailed;
  }

  if (r.show == Show::status) {
    const std::optional<hc::Status> st = c.status(timeout_s);
    if (!st) {
      std::fprintf(stderr, "handeye: no daemon answered on domain %u within %.1f s\n", domain,
                   timeout_s);
      return kNoDaemon;
    }
    if (json) {
      // The joints in the joint states' order, with their limits.
      Json joints = Json::array();
      for (std::size_t i = 0; i < st->joint_names.size(); ++i)
        joints.push_back(
            {{"name", st->joint_names[i]}, {"min", st->joint_min[i]}, {"max", st->joint_max[i]}});
      print_json({{"state", st->state},
                  {"version", st->version},
                  {"data_model_version", st->data_model_version},
                  {"config", st->config_digest},
                  {"components", st->components},
                  {"estopped", st->estopped},
                  {"joints", joints}});
    } else {
      std::printf("handeyed %s: %s%s (data model %u, %s)\n%s", st->version.c_str(),
                  st->state.c_str(), st->estopped ? ", e-stopped" : "", st->data_model_version,
                  st->config_digest.c_str(), st->components.c_str());
    }
    return kDone;
  }

  if (r.show == Show::obstacles) {
    if (!c.status(timeout_s)) {
      std::fprintf(stderr, "handeye: no daemon answered on domain %u within %.1f s\n", domain,
                   timeout_s);
      return kNoDaemon;
    }
    const std::optional<hc::Obstacles> map = c.obstacles(timeout_s);
    if (!map) {
      std::fprintf(stderr,
                   "handeye: the daemon publishes no obstacle map on domain %u (a daemon before "
                   "data model 7, or an identity whose permissions predate it)\n",
                   domain);
      return kFailed;
    }
    if (json) {
      Json estimates = Json::array();
      for (const hc::Obstacles::Estimate& e : map->estimates) {
        estimates.push_back({{"kind", e.kind},
                             {"contacts", e.contacts},
                             {"a", {rounded(e.a[0], 4), rounded(e.a[1], 4), rounded(e.a[2], 4)}},
                             {"b", {rounded(e.b[0], 4), rounded(e.b[1], 4), rounded(e.b[2], 4)}},
                             {"radius", rounded(e.radius, 4)}});
      }
      print_json({{"revision", map->revision}, {"estimates", estimates}});
    } else if (map->estimates.empty()) {
      std::printf("no obstacles known\n");
    } else {
      for (std::size_t i = 0; i < map->estimates.size(); ++i) {
        const hc::Obstacles::Estimate& e = map->estimates[i];
        const bool sphere = e.a == e.b;
        std::printf("%zu: %s, %u contact%s: ", i + 1, e.kind.c_str(), e.contacts,
                    e.contacts == 1 ? "" : "s");
        if (sphere)
          std::printf("sphere at (%.3f, %.3f, %.3f) m, radius %.3f m\n", e.a[0], e.a[1], e.a[2],
                      e.radius);
        else
          std::printf("capsule (%.3f, %.3f, %.3f)-(%.3f, %.3f, %.3f) m, radius %.3f m\n", e.a[0],
                      e.a[1], e.a[2], e.b[0], e.b[1], e.b[2], e.radius);
      }
    }
    return kDone;
  }

  // The streams: each sample is printed on the client's thread, in order.
  const auto stream_end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(std::min(r.stream_s, 1e9));
  if (r.show == Show::watch) {
    std::mutex out;
    long seen = 0;
    auto last = std::chrono::steady_clock::now();
    auto sub = c.on_joints([&](const hc::JointStates& js) {
      const std::lock_guard<std::mutex> lock(out);
      ++seen;
      last = std::chrono::steady_clock::now();
      if (json) {
        Json pos = Json::array(), command = Json::array();
        for (std::size_t j = 0; j < js.position.size(); ++j) {
          pos.push_back(rounded(js.position[j], 5));
          command.push_back(rounded(js.command[j], 6));
        }
        print_json({{"cycle", js.cycle},
                    {"position", pos},
                    {"command", command},
                    {"estopped", js.estopped}});
        return;
      }
      std::string pos;
      for (std::size_t j = 0; j < js.position.size(); ++j) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%s%.5f", j ? ", " : "", js.position[j]);
        pos += buf;
      }
      std::printf("cycle %llu: %s%s\n", static_cast<unsigned long long>(js.cycle), pos.c_str(),
                  js.estopped ? " (e-stop)" : "");
      std::fflush(stdout);
    });
    while (std::chrono::steady_clock::now() < stream_end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      const std::lock_guard<std::mutex> lock(out);
      if (std::chrono::steady_clock::now() - last > std::chrono::duration<double>(timeout_s)) {
        std::fprintf(stderr, "handeye: no joint states on domain %u for %.1f s\n", domain,
                     timeout_s);
        sub.reset();
        return kNoDaemon;
      }
    }
    sub.reset();
    return seen > 0 ? kDone : kNoDaemon;
  }

  if (r.show == Show::events) {
    // Every event from now on, for --seconds (or until interrupted).
    static const char* const kinds[] = {"accepted", "rejected", "done",  "failed", "progress",
                                        "obstacle", "touch",    "fault", "sample", "stall"};
    auto sub = c.on_events([&](const hc::Event& ev) {
      const int k = static_cast<int>(ev.kind);
      const char* kind = k >= 0 && k < static_cast<int>(std::size(kinds)) ? kinds[k] : "unknown";
      if (json) {
        print_json({{"kind", kind},
                    {"source", ev.source},
                    {"client", ev.client},
                    {"request_id", ev.request_id},
                    {"text", ev.text},
                    {"value", ev.value},
                    {"position", {ev.position[0], ev.position[1], ev.position[2]}}});
        return;
      }
      std::printf("%s %s: %s\n", ev.source.c_str(), kind, ev.text.c_str());
      std::fflush(stdout);
    });
    while (std::chrono::steady_clock::now() < stream_end)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    sub.reset();
    return kDone;
  }

  if (r.show == Show::camera) {
    // N images from the camera topic (the daemon draws them while this
    // reader is matched), each said, the last written whole to the file.
    std::mutex m;
    std::condition_variable got;
    long n = 0;
    hc::CameraImage last;
    auto sub = c.on_camera([&](const hc::CameraImage& img) {
      const std::lock_guard<std::mutex> lock(m);
      if (n >= r.camera_frames) return;
      ++n;
      last = img;
      if (json)
        print_json({{"frame", img.frame},
                    {"stamp_ns", img.stamp_ns},
                    {"head", {img.head[0], img.head[1]}},
                    {"width", img.width},
                    {"height", img.height},
                    {"encoding", img.encoding},
                    {"bytes", img.data.size()},
                    {"draw_us", rounded(img.draw_us, 1)}});
      else
        std::printf("frame %llu: %u x %u %s, %zu bytes, drawn and encoded in %.1f ms\n",
                    static_cast<unsigned long long>(img.frame), img.width, img.height,
                    img.encoding.c_str(), img.data.size(), img.draw_us * 1e-3);
      std::fflush(stdout);
      got.notify_all();
    });
    std::unique_lock<std::mutex> lock(m);
    // The first within --timeout (discovery, then the daemon's first
    // drawing); each next within 2 s.
    if (!got.wait_for(lock, std::chrono::duration<double>(timeout_s + 1.0),
                      [&] { return n > 0; })) {
      lock.unlock();
      sub.reset();
      std::fprintf(stderr,
                   "handeye: no image within %.1f s (no daemon, no eye, or dds.image_rate_hz 0)\n",
                   timeout_s + 1.0);
      return kNoDaemon;
    }
    while (n < r.camera_frames) {
      const long before = n;
      if (!got.wait_for(lock, std::chrono::seconds(2), [&] { return n > before; })) break;
    }
    const long received = n;
    const hc::CameraImage image = last;
    lock.unlock();
    sub.reset();
    if (const auto written = handeye::write_file_atomically(
            r.camera_out,
            std::string_view(reinterpret_cast<const char*>(image.data.data()), image.data.size()));
        !written) {
      std::fprintf(stderr, "handeye: %s\n", written.message().c_str());
      return kFailed;
    }
    if (received < r.camera_frames) {
      std::fprintf(stderr, "handeye: %ld of %ld images (the stream stopped)\n", received,
                   r.camera_frames);
      return kFailed;
    }
    return kDone;
  }

  if (r.show == Show::percepts) {
    // Each frame's percepts from now on, for --seconds: the pixel, the
    // retina's area and cell, the 3-D position (central area only), and
    // whether the hand tracker sees the hand.
    auto sub = c.on_percepts([&](const hc::Percepts& ps) {
      const std::size_t n = ps.items.size();
      if (json) {
        Json items = Json::array();
        for (const hc::Percepts::Item& p : ps.items) {
          items.push_back({{"u", rounded(p.u, 2)},
                           {"v", rounded(p.v, 2)},
                           {"colour", p.colour},
                           {"area", p.area},
                           {"cell", p.cell},
                           {"saccade", {p.saccade[0], p.saccade[1]}},
                           {"position_root", p.has_position ? Json{rounded(p.position_root[0], 4),
                                                                   rounded(p.position_root[1], 4),
                                                                   rounded(p.position_root[2], 4)}
                                                            : Json()}});
        }
        print_json({{"frame", ps.frame},
                    {"head", {ps.head[0], ps.head[1]}},
                    {"fixated", ps.fixated},
                    {"hand", ps.hand_found ? Json{ps.hand[0], ps.hand[1]} : Json()},
                    {"percepts", items}});
        return;
      }
      std::printf("frame %llu  head pan %.3f tilt %.3f rad  %zu percept(s)%s\n",
                  static_cast<unsigned long long>(ps.frame), ps.head[0], ps.head[1], n,
                  ps.hand_found ? "  hand seen" : "");
      for (const hc::Percepts::Item& p : ps.items) {
        std::printf("  colour %ld at (%.1f, %.1f) px, %s%s", p.colour, p.u, p.v, p.area.c_str(),
                    p.cell >= 0 ? (" cell " + std::to_string(p.cell)).c_str() : "");
        if (p.has_position) {
          std::printf(", at (%.3f, %.3f, %.3f) m\n", p.position_root[0], p.position_root[1],
                      p.position_root[2]);
        } else {
          std::printf(", saccade (%.3f, %.3f) rad\n", p.saccade[0], p.saccade[1]);
        }
      }
      std::fflush(stdout);
    });
    while (std::chrono::steady_clock::now() < stream_end)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    sub.reset();
    return kDone;
  }

  // A command: every reply printed as it comes (accepted, progress), then
  // the final one. The first must come within --timeout; once accepted,
  // the client waits for the end for as long as the daemon is there.
  hc::Progress progress;
  progress.accepted = [&](const std::string& reason) {
    if (json)
      print_json({{"reply", "accepted"}, {"reason", reason}});
    else
      std::printf("accepted: %s\n", reason.c_str());
    std::fflush(stdout);
  };
  const hc::Outcome o = c.call(cmd, progress, timeout_s);
  switch (o.kind) {
    case hc::Outcome::Kind::done:
    case hc::Outcome::Kind::failed:
    case hc::Outcome::Kind::rejected: {
      const char* kind = o.kind == hc::Outcome::Kind::done       ? "done"
                         : o.kind == hc::Outcome::Kind::rejected ? "rejected"
                                                                 : "failed";
      if (json)
        print_json({{"reply", kind}, {"reason", o.reason}});
      else
        std::printf("%s: %s\n", kind, o.reason.c_str());
      return o.ok() ? kDone : kFailed;
    }
    case hc::Outcome::Kind::not_allowed:
      // Access control refused the command writer: nothing was sent.
      std::fprintf(stderr, "handeye: %s; the command was not sent\n", o.reason.c_str());
      return kFailed;
    case hc::Outcome::Kind::no_daemon:
      if (o.reason.find("went away") != std::string::npos) {
        std::fprintf(stderr, "handeye: the daemon went away before the command finished\n");
        return kFailed;
      }
      if (o.reason.find("may have started") != std::string::npos) {
        std::fprintf(stderr,
                     "handeye: no reply on domain %u within %.1f s of sending the command; the "
                     "daemon may have started it ('handeye status', 'handeye stop')\n",
                     domain, timeout_s);
        return kNoDaemon;
      }
      std::fprintf(stderr, "handeye: no daemon answered on domain %u within %.1f s\n", domain,
                   timeout_s);
      return kNoDaemon;
  }
  return kFailed;
}
