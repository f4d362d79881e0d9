// handeye: the command-line DDS client of handeyed, for people and scripts.
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cerrno>
#include <condition_variable>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "common/tool_support.hpp"
#include "handeye/files.hpp"
#include "handeye/client.hpp"

namespace {

constexpr int kDone = 0, kFailed = 1, kUsage = 2, kNoDaemon = 3;

const char* const kUsageText =
    "usage: handeye [--domain N] [--timeout S] [--json] [--dds-config FILE] [--identity DIR/NAME]\n"
    "               COMMAND [ARGS]\n"
    "commands:\n"
    "  status                      the daemon's latched status\n"
    "  watch [--seconds S]         stream joint states (measured and commanded)\n"
    "  events [--seconds S]        stream events (goals, touches, faults, reconnections)\n"
    "  percepts [--seconds S]      stream what the eye sees, frame by frame\n"
    "  camera [--out FILE.jpg] [--frames N]   the eye's view (the left image with the retina\n"
    "                              drawn on it) from the camera topic: N images, the last\n"
    "                              kept in FILE (default camera.jpg)\n"
    "  reach X Y Z [--tolerance M] [--goal-timeout S]   reach a point in the root frame (m)\n"
    "  reach --object              reach the salient object\n"
    "  look X Y Z                  fixate a point in the root frame (m)\n"
    "  move NAME=RAD [NAME=RAD ...] [--goal-timeout S]   move joints (minimum jerk, safe speed),\n"
    "                              then hold them there (the hold behaviour)\n"
    "  track [--for S]             fixate the largest salience and hold it (until stop)\n"
    "  calibrate-saccades [--goal-timeout S]   learn the saccade map on a still salient point\n"
    "  workspace                   where the arm reaches: the extent of the hand's positions\n"
    "                              over the joint limits, as the reverse network knows it\n"
    "                              (the eye uses it from then on; kept in the state directory)\n"
    "  babble N [--seed S] [--fixations-only]\n"
    "                              N babbling movements (paper A Fig. 5); samples are stored\n"
    "                              (--fixations-only: the sample at fixation alone, not the\n"
    "                              views before it; --seed: restart the movements at S)\n"
    "  train [NETWORK] [--iterations N] [--test N] [--samples N]\n"
    "                              offline training on the (newest N) stored samples, the last\n"
    "                              --test of them held out (at most 10,000,000 iterations)\n"
    "  train [NETWORK] --cancel    end the training runs going on (stop ends them too)\n"
    "  save [NETWORK [FILE]] | load [NETWORK [FILE]]   FILE: a file name in the state directory\n"
    "  explore | confirm | reject\n"
    "  grasp | release | home | stop | estop [--release] | plugins\n"
    "  reload COMPONENT | learner set NETWORK PLUGIN\n"
    "  obstacles [--clear]         the obstacle map (what the arm met and the eye did not\n"
    "                              see, as capsules), or clear it\n"
    "  experiment --out DIR [--trials N]   paper A's experiment (handeye-experiment --help)\n"
    "The domain is --domain, else HANDEYE_DDS_DOMAIN, else 0. --identity (else HANDEYE_DDS_IDENTITY)\n"
    "joins with DDS Security as DIR/NAME (handeye-security identity DIR NAME --role R).\n"
    "Exit status: 0 done, 1 rejected or\n"
    "failed, 2 bad usage, 3 no daemon answered. --timeout is how long to wait for the first\n"
    "reply; once the daemon has accepted a command, the client waits for its end for as long as\n"
    "the daemon is there (the goal's own timeout applies in the daemon).\n";

int usage(const std::string& why) {
  std::fprintf(stderr, "handeye: %s\n%s", why.c_str(), kUsageText);
  return kUsage;
}

using handeye::tools::default_dds_config;
using handeye::tools::json_string;


}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string domain_text, dds_config, identity_text;
  double timeout_s = 3.0;
  bool json = false;
  std::vector<std::string> rest;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= args.size()) return false;
      out = args[++i];
      return true;
    };
    if (a == "--domain") {
      if (!value(domain_text)) return usage("--domain needs a value");
    } else if (a == "--timeout") {
      std::string v;
      if (!value(v)) return usage("--timeout needs a value");
      char* end = nullptr;
      timeout_s = std::strtod(v.c_str(), &end);
      if (*end != '\0' || !(timeout_s > 0) || !std::isfinite(timeout_s))
        return usage("--timeout: '" + v + "' is not a duration");
    } else if (a == "--json") {
      json = true;
    } else if (a == "--dds-config") {
      if (!value(dds_config)) return usage("--dds-config needs a value");
    } else if (a == "--identity") {
      if (!value(identity_text)) return usage("--identity needs DIR/NAME");
    } else if (a == "--help" || a == "-h") {
      std::fputs(kUsageText, stdout);
      return kDone;
    } else {
      rest.push_back(a);
    }
  }
  if (rest.empty()) return usage("no command");
  if (rest[0] == "experiment") {
    // Paper A's experiment is its own program, beside this one.
    std::error_code ec;
    const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
    const std::string prog = (exe.parent_path() / "handeye-experiment").string();
    std::vector<std::string> a{prog};
    if (!domain_text.empty()) a.insert(a.end(), {"--domain", domain_text});
    if (!dds_config.empty()) a.insert(a.end(), {"--dds-config", dds_config});
    if (!identity_text.empty()) a.insert(a.end(), {"--identity", identity_text});
    a.insert(a.end(), rest.begin() + 1, rest.end());
    std::vector<char*> argv2;
    for (auto& x : a) argv2.push_back(x.data());
    argv2.push_back(nullptr);
    execv(prog.c_str(), argv2.data());
    std::fprintf(stderr, "handeye: %s: %s\n", prog.c_str(), std::strerror(errno));
    return kUsage;
  }
  if (domain_text.empty() && std::getenv("HANDEYE_DDS_DOMAIN") != nullptr)
    domain_text = std::getenv("HANDEYE_DDS_DOMAIN");
  std::uint32_t domain = 0;
  if (!domain_text.empty()) {
    char* end = nullptr;
    const long d = std::strtol(domain_text.c_str(), &end, 10);
    if (*end != '\0' || d < 0 || d > 232)
      return usage("domain '" + domain_text + "' is not in [0, 232]");
    domain = static_cast<std::uint32_t>(d);
  }

  // The command, checked before anything goes out.
  using K = handeye::client::Command::Kind;
  handeye::client::Command cmd;
  const std::string& verb = rest[0];
  auto number = [&](const std::string& s, double& out) {
    char* end = nullptr;
    out = std::strtod(s.c_str(), &end);
    return !s.empty() && *end == '\0';
  };
  bool watch = false, events = false, percepts = false, camera = false;
  std::string camera_out = "camera.jpg";
  long camera_frames = 1;
  double watch_s = 1e30;
  bool status = false, obstacles = false;
  if (verb == "status" && rest.size() == 1) {
    status = true;
  } else if (verb == "obstacles") {
    if (rest.size() == 2 && rest[1] == "--clear")
      cmd.kind = K::clear_obstacles;
    else if (rest.size() == 1)
      obstacles = true;
    else
      return usage("obstacles [--clear]");
  } else if (verb == "watch" || verb == "events" || verb == "percepts") {
    (verb == "watch" ? watch : verb == "events" ? events : percepts) = true;
    if (rest.size() == 3 && rest[1] == "--seconds" && number(rest[2], watch_s) && watch_s > 0) {
    } else if (rest.size() != 1) {
      return usage(verb + " [--seconds S]");
    }
  } else if (verb == "camera") {
    camera = true;
    for (std::size_t i = 1; i < rest.size(); i += 2) {
      double v = 0;
      if (i + 1 >= rest.size()) return usage("camera: " + rest[i] + " without its value");
      if (rest[i] == "--out" && !rest[i + 1].empty())
        camera_out = rest[i + 1];
      else if (rest[i] == "--frames" && number(rest[i + 1], v) && v >= 1 && v <= 1e6 && v == std::floor(v))
        camera_frames = static_cast<long>(v);
      else
        return usage("camera [--out FILE.jpg] [--frames N]");
    }
  } else if (verb == "reach") {
    if (rest.size() == 2 && rest[1] == "--object") {
      cmd.kind = K::reach_object;
    } else {
      if (rest.size() < 4)
        return usage("reach X Y Z [--tolerance M] [--goal-timeout S] | reach --object");
      cmd.kind = K::reach;
      for (int k = 0; k < 3; ++k) {
        // Sent as given (NaN and infinity included): the daemon says why it refuses.
        if (!number(rest[static_cast<std::size_t>(k) + 1], cmd.target[k])) {
          return usage("reach: '" + rest[static_cast<std::size_t>(k) + 1] + "' is not a number");
        }
      }
      cmd.tolerance = 0.01;
      cmd.timeout_s = 30;
      for (std::size_t i = 4; i + 1 < rest.size(); i += 2) {
        double v = 0;
        if (!number(rest[i + 1], v))
          return usage(rest[i] + ": '" + rest[i + 1] + "' is not a number");
        if (rest[i] == "--tolerance")
          cmd.tolerance = v;
        else if (rest[i] == "--goal-timeout")
          cmd.timeout_s = v;
        else
          return usage("reach: unknown option " + rest[i]);
      }
      if (rest.size() % 2 != 0) return usage("reach: an option without its value");
    }
  } else if (verb == "move") {
    // move NAME=RAD [NAME=RAD ...] [--goal-timeout S]
    cmd.kind = K::move;
    for (std::size_t i = 1; i < rest.size(); ++i) {
      if (rest[i] == "--goal-timeout" && i + 1 < rest.size()) {
        if (!number(rest[++i], cmd.timeout_s)) return usage("move: --goal-timeout needs seconds");
        continue;
      }
      const auto eq = rest[i].find('=');
      double v = 0;
      if (eq == std::string::npos || eq == 0 || !number(rest[i].substr(eq + 1), v))
        return usage("move: '" + rest[i] + "' is not NAME=RAD");
      if (cmd.joints.size() >= 8) return usage("move: at most 8 joints at once");
      if (eq > 32) return usage("move: '" + rest[i].substr(0, eq) + "' is too long a name");
      cmd.joints.emplace_back(rest[i].substr(0, eq), v);
    }
    if (cmd.joints.empty()) return usage("move NAME=RAD [NAME=RAD ...] [--goal-timeout S]");
  } else if (verb == "look") {
    if (rest.size() != 4) return usage("look X Y Z");
    cmd.kind = K::look;
    for (int k = 0; k < 3; ++k) {
      if (!number(rest[static_cast<std::size_t>(k) + 1], cmd.target[k]))
        return usage("look: '" + rest[static_cast<std::size_t>(k) + 1] + "' is not a number");
    }
  } else if (verb == "calibrate-saccades") {
    cmd.kind = K::calibrate_saccades;
    if (rest.size() == 3 && rest[1] == "--goal-timeout" && number(rest[2], cmd.timeout_s) &&
        cmd.timeout_s > 0) {
    } else if (rest.size() != 1) {
      return usage("calibrate-saccades [--goal-timeout S]");
    }
  } else if (verb == "track") {
    cmd.kind = K::track;
    if (rest.size() == 3 && rest[1] == "--for" && number(rest[2], cmd.timeout_s) &&
        cmd.timeout_s > 0) {
    } else if (rest.size() != 1) {
      return usage("track [--for S]");
    }
  } else if (verb == "babble" && rest.size() >= 2) {
    double n = 0;
    if (!number(rest[1], n) || n < 1 || n != std::floor(n) || n > 1e6)
      return usage("babble N [--seed S] [--fixations-only]: N movements, 1..1000000");
    cmd.kind = K::babble;
    cmd.count = static_cast<std::uint32_t>(n);
    for (std::size_t i = 2; i < rest.size(); ++i) {
      double s = 0;
      if (rest[i] == "--fixations-only") {
        cmd.fixations_only = true;
      } else if (rest[i] == "--seed" && i + 1 < rest.size() && number(rest[i + 1], s) && s >= 1 &&
                 s == std::floor(s) && s < 0x1p53) {
        cmd.seed = static_cast<std::uint64_t>(s);
        ++i;
      } else {
        return usage("babble N [--seed S] [--fixations-only]: S a whole number >= 1");
      }
    }
  } else if (verb == "estop") {
    if (rest.size() == 2 && rest[1] == "--release")
      cmd.kind = K::estop_release;
    else if (rest.size() == 1)
      cmd.kind = K::estop;
    else
      return usage("estop [--release]");
  } else if (verb == "save" && rest.size() <= 3) {
    cmd.kind = K::save;
    if (rest.size() >= 2) cmd.name = rest[1];
    if (rest.size() == 3) cmd.value = rest[2];
  } else if (verb == "load" && rest.size() <= 3) {
    cmd.kind = K::load;
    if (rest.size() >= 2) cmd.name = rest[1];
    if (rest.size() == 3) cmd.value = rest[2];
  } else if (verb == "train") {
    cmd.kind = K::train;
    std::size_t i = 1;
    if (i < rest.size() && rest[i].rfind("--", 0) != 0) cmd.name = rest[i++];
    if (i + 1 == rest.size() && rest[i] == "--cancel") {
      cmd.kind = K::train_cancel;
      ++i;
    }
    for (; i < rest.size(); i += 2) {
      double v = 0;
      if (i + 1 >= rest.size() || !number(rest[i + 1], v) || v < 0 || v != std::floor(v) || v > 4e9)
        return usage("train [NETWORK] [--iterations N] [--test N] [--samples N]");
      if (rest[i] == "--iterations")
        cmd.count = static_cast<std::uint32_t>(v);
      else if (rest[i] == "--test")
        cmd.test = static_cast<std::uint32_t>(v);
      else if (rest[i] == "--samples")
        cmd.samples = static_cast<std::uint32_t>(v);
      else
        return usage("train: unknown option " + rest[i]);
    }
  } else if (verb == "reload" && rest.size() == 2) {
    cmd.kind = K::reload;
    cmd.name = rest[1];
  } else if (verb == "learner" && rest.size() == 4 && rest[1] == "set") {
    cmd.kind = K::set_learner;
    cmd.name = rest[2];
    cmd.value = rest[3];
  } else if (rest.size() == 1) {
    struct {
      const char* name;
      K kind;
    } const simple[] = {{"explore", K::explore},
                        {"confirm", K::confirm}, {"reject", K::reject},
                        {"grasp", K::grasp},     {"release", K::release},
                        {"home", K::home},       {"stop", K::stop},
                        {"workspace", K::workspace},
                        {"plugins", K::status}};
    bool found = false;
    for (const auto& s : simple) {
      if (verb == s.name) {
        cmd.kind = s.kind;
        found = true;
      }
    }
    if (!found) return usage("unknown command '" + verb + "'");
  } else {
    return usage("bad arguments for '" + verb + "'");
  }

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
    const bool usage_error = c.error().rfind("DDS configuration", 0) == 0 ||
                             c.error().rfind("identity ", 0) == 0 ||
                             c.error().find("is not in [0, 232]") != std::string::npos;
    return usage_error ? kUsage : kFailed;
  }

  if (status) {
    const std::optional<hc::Status> st = c.status(timeout_s);
    if (!st) {
      std::fprintf(stderr, "handeye: no daemon answered on domain %u within %.1f s\n", domain,
                   timeout_s);
      return kNoDaemon;
    }
    if (json) {
      // The joints in the joint states' order, with their limits.
      std::string joints;
      for (std::size_t i = 0; i < st->joint_names.size(); ++i) {
        char limits[96];
        std::snprintf(limits, sizeof limits, ", \"min\": %.17g, \"max\": %.17g}", st->joint_min[i], st->joint_max[i]);
        joints += (i == 0 ? "{\"name\": " : ", {\"name\": ") + json_string(st->joint_names[i]) + limits;
      }
      std::printf(
          "{\"state\": %s, \"version\": %s, \"data_model_version\": %u, \"config\": %s, "
          "\"components\": %s, \"estopped\": %s, \"joints\": [%s]}\n",
          json_string(st->state).c_str(), json_string(st->version).c_str(), st->data_model_version,
          json_string(st->config_digest).c_str(), json_string(st->components).c_str(),
          st->estopped ? "true" : "false", joints.c_str());
    } else {
      std::printf("handeyed %s: %s%s (data model %u, %s)\n%s", st->version.c_str(), st->state.c_str(),
                  st->estopped ? ", e-stopped" : "", st->data_model_version, st->config_digest.c_str(),
                  st->components.c_str());
    }
    return kDone;
  }

  if (obstacles) {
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
      std::printf("{\"revision\": %llu, \"estimates\": [", static_cast<unsigned long long>(map->revision));
      for (std::size_t i = 0; i < map->estimates.size(); ++i) {
        const hc::Obstacles::Estimate& e = map->estimates[i];
        std::printf("%s{\"kind\": %s, \"contacts\": %u, \"a\": [%.4f, %.4f, %.4f], \"b\": [%.4f, %.4f, %.4f], "
                    "\"radius\": %.4f}",
                    i ? ", " : "", json_string(e.kind).c_str(), e.contacts, e.a[0], e.a[1], e.a[2], e.b[0], e.b[1],
                    e.b[2], e.radius);
      }
      std::printf("]}\n");
    } else if (map->estimates.empty()) {
      std::printf("no obstacles known\n");
    } else {
      for (std::size_t i = 0; i < map->estimates.size(); ++i) {
        const hc::Obstacles::Estimate& e = map->estimates[i];
        const bool sphere = e.a == e.b;
        std::printf("%zu: %s, %u contact%s: ", i + 1, e.kind.c_str(), e.contacts, e.contacts == 1 ? "" : "s");
        if (sphere)
          std::printf("sphere at (%.3f, %.3f, %.3f) m, radius %.3f m\n", e.a[0], e.a[1], e.a[2], e.radius);
        else
          std::printf("capsule (%.3f, %.3f, %.3f)-(%.3f, %.3f, %.3f) m, radius %.3f m\n", e.a[0], e.a[1],
                      e.a[2], e.b[0], e.b[1], e.b[2], e.radius);
      }
    }
    return kDone;
  }

  // The streams: each sample is printed on the client's thread, in order.
  const auto stream_end =
      std::chrono::steady_clock::now() + std::chrono::duration<double>(std::min(watch_s, 1e9));
  if (watch) {
    std::mutex out;
    long seen = 0;
    auto last = std::chrono::steady_clock::now();
    auto sub = c.on_joints([&](const hc::JointStates& js) {
      const std::lock_guard<std::mutex> lock(out);
      ++seen;
      last = std::chrono::steady_clock::now();
      std::string pos, command;
      for (std::size_t j = 0; j < js.position.size(); ++j) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%s%.5f", j ? ", " : "", js.position[j]);
        pos += buf;
        std::snprintf(buf, sizeof buf, "%s%.6f", j ? ", " : "", js.command[j]);
        command += buf;
      }
      if (json)
        std::printf("{\"cycle\": %llu, \"position\": [%s], \"command\": [%s], \"estopped\": %s}\n",
                    static_cast<unsigned long long>(js.cycle), pos.c_str(), command.c_str(),
                    js.estopped ? "true" : "false");
      else
        std::printf("cycle %llu: %s%s\n", static_cast<unsigned long long>(js.cycle), pos.c_str(),
                    js.estopped ? " (e-stop)" : "");
      std::fflush(stdout);
    });
    while (std::chrono::steady_clock::now() < stream_end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      const std::lock_guard<std::mutex> lock(out);
      if (std::chrono::steady_clock::now() - last > std::chrono::duration<double>(timeout_s)) {
        std::fprintf(stderr, "handeye: no joint states on domain %u for %.1f s\n", domain, timeout_s);
        sub.reset();
        return kNoDaemon;
      }
    }
    sub.reset();
    return seen > 0 ? kDone : kNoDaemon;
  }

  if (events) {
    // Every event from now on, for --seconds (or until interrupted).
    static const char* const kinds[] = {"accepted", "rejected", "done", "failed", "progress",
                                        "obstacle", "touch", "fault", "sample", "stall"};
    auto sub = c.on_events([&](const hc::Event& ev) {
      const int k = static_cast<int>(ev.kind);
      const char* kind = k >= 0 && k < static_cast<int>(std::size(kinds)) ? kinds[k] : "unknown";
      if (json)
        std::printf("{\"kind\": \"%s\", \"source\": %s, \"client\": %s, \"request_id\": %llu, "
                    "\"text\": %s, \"value\": %g, \"position\": [%g, %g, %g]}\n",
                    kind, json_string(ev.source).c_str(), json_string(ev.client).c_str(),
                    static_cast<unsigned long long>(ev.request_id), json_string(ev.text).c_str(),
                    ev.value, ev.position[0], ev.position[1], ev.position[2]);
      else
        std::printf("%s %s: %s\n", ev.source.c_str(), kind, ev.text.c_str());
      std::fflush(stdout);
    });
    while (std::chrono::steady_clock::now() < stream_end)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    sub.reset();
    return kDone;
  }

  if (camera) {
    // N images from the camera topic (the daemon draws them while this
    // reader is matched), each said, the last written whole to the file.
    std::mutex m;
    std::condition_variable got;
    long n = 0;
    hc::CameraImage last;
    auto sub = c.on_camera([&](const hc::CameraImage& img) {
      const std::lock_guard<std::mutex> lock(m);
      if (n >= camera_frames) return;
      ++n;
      last = img;
      if (json)
        std::printf("{\"frame\": %llu, \"stamp_ns\": %lld, \"head\": [%g, %g], \"width\": %u, \"height\": %u, "
                    "\"encoding\": %s, \"bytes\": %zu, \"draw_us\": %.1f}\n",
                    static_cast<unsigned long long>(img.frame), static_cast<long long>(img.stamp_ns), img.head[0],
                    img.head[1], img.width, img.height, json_string(img.encoding).c_str(), img.data.size(), img.draw_us);
      else
        std::printf("frame %llu: %u x %u %s, %zu bytes, drawn and encoded in %.1f ms\n",
                    static_cast<unsigned long long>(img.frame), img.width, img.height, img.encoding.c_str(),
                    img.data.size(), img.draw_us * 1e-3);
      std::fflush(stdout);
      got.notify_all();
    });
    std::unique_lock<std::mutex> lock(m);
    // The first within --timeout (discovery, then the daemon's first
    // drawing); each next within 2 s.
    if (!got.wait_for(lock, std::chrono::duration<double>(timeout_s + 1.0), [&] { return n > 0; })) {
      lock.unlock();
      sub.reset();
      std::fprintf(stderr, "handeye: no image within %.1f s (no daemon, no eye, or dds.image_rate_hz 0)\n",
                   timeout_s + 1.0);
      return kNoDaemon;
    }
    while (n < camera_frames) {
      const long before = n;
      if (!got.wait_for(lock, std::chrono::seconds(2), [&] { return n > before; })) break;
    }
    const long received = n;
    const hc::CameraImage image = last;
    lock.unlock();
    sub.reset();
    if (const auto r = handeye::write_file_atomically(
            camera_out, std::string_view(reinterpret_cast<const char*>(image.data.data()), image.data.size()));
        !r) {
      std::fprintf(stderr, "handeye: %s\n", r.message().c_str());
      return kFailed;
    }
    if (received < camera_frames) {
      std::fprintf(stderr, "handeye: %ld of %ld images (the stream stopped)\n", received, camera_frames);
      return kFailed;
    }
    return kDone;
  }

  if (percepts) {
    // Each frame's percepts from now on, for --seconds: the pixel, the
    // retina's area and cell, the 3-D position (central area only), and
    // whether the hand tracker sees the hand.
    auto sub = c.on_percepts([&](const hc::Percepts& ps) {
      const std::size_t n = ps.items.size();
      if (json) {
        char hand[64] = "null";
        if (ps.hand_found) std::snprintf(hand, sizeof hand, "[%f, %f]", ps.hand[0], ps.hand[1]);
        std::printf("{\"frame\": %llu, \"head\": [%g, %g], \"fixated\": %ld, \"hand\": %s, \"percepts\": [",
                    static_cast<unsigned long long>(ps.frame), ps.head[0], ps.head[1], ps.fixated, hand);
        for (std::size_t i = 0; i < n; ++i) {
          const hc::Percepts::Item& p = ps.items[i];
          std::printf("%s{\"u\": %.2f, \"v\": %.2f, \"colour\": %ld, \"area\": \"%s\", \"cell\": %ld, "
                      "\"saccade\": [%g, %g], \"position_root\": ",
                      i == 0 ? "" : ", ", p.u, p.v, p.colour, p.area.c_str(), p.cell, p.saccade[0],
                      p.saccade[1]);
          if (p.has_position) {
            std::printf("[%.4f, %.4f, %.4f]}", p.position_root[0], p.position_root[1], p.position_root[2]);
          } else {
            std::printf("null}");
          }
        }
        std::printf("]}\n");
      } else {
        std::printf("frame %llu  head pan %.3f tilt %.3f rad  %zu percept(s)%s\n",
                    static_cast<unsigned long long>(ps.frame), ps.head[0], ps.head[1], n,
                    ps.hand_found ? "  hand seen" : "");
        for (const hc::Percepts::Item& p : ps.items) {
          std::printf("  colour %ld at (%.1f, %.1f) px, %s%s", p.colour, p.u, p.v, p.area.c_str(),
                      p.cell >= 0 ? (" cell " + std::to_string(p.cell)).c_str() : "");
          if (p.has_position) {
            std::printf(", at (%.3f, %.3f, %.3f) m\n", p.position_root[0], p.position_root[1], p.position_root[2]);
          } else {
            std::printf(", saccade (%.3f, %.3f) rad\n", p.saccade[0], p.saccade[1]);
          }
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
      std::printf("{\"reply\": \"accepted\", \"reason\": %s}\n", json_string(reason).c_str());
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
        std::printf("{\"reply\": \"%s\", \"reason\": %s}\n", kind, json_string(o.reason).c_str());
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
      std::fprintf(stderr, "handeye: no daemon answered on domain %u within %.1f s\n", domain,
                   timeout_s);
      return kNoDaemon;
  }
  return kFailed;
}
