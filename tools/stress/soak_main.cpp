// handeye-soak: drives handeyed on the simulated robot (started here, DDS on
// loopback) with random valid and invalid commands, goals, e-stops, reloads,
// learner swaps, saves and training runs for --minutes, and checks all the
// time that
// - every commanded joint stays within its limits (Table I's, from the sim),
// - every command is answered exactly once (a final reply: done, rejected
//   or failed), and nothing is answered that was not asked,
// - the RT cycle counter advances (no gap of a second in the joint states),
// - the daemon's resident memory is flat after the warm-up,
// - the daemon's log holds nothing but what was provoked.
// Prints the figures (and --json them); exit 0 when every check held.
//
//   handeye-soak --minutes M [--domain N] [--seed S] [--json] [--keep DIR]
#include <dds/dds.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/cli.hpp"
#include "common/tool_support.hpp"
#include "handeye.h"
#include "handeye/files.hpp"
#include "handeye_dds.hpp"
#include "sim_robot.hpp"

namespace {

namespace fs = std::filesystem;
using clock_type = std::chrono::steady_clock;

long rss_kb(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atol(line.c_str() + 6);
  }
  return -1;
}

struct Sent {
  std::string what;
  clock_type::time_point at;
  double patience_s = 30;
  int finals = 0;
  bool expect_reject = false;  // an invalid command: must be rejected
  std::string reject_part;     // ... with this in its reason
  int reuses = 0;              // commands sent again under this id while it ran
};

struct Figures {
  long commands = 0, invalid = 0, goals = 0, estops = 0, reloads = 0, swaps = 0, saves = 0,
       trains = 0, replies = 0, joint_samples = 0, reuses_refused = 0;
  long rss_warm_kb = 0, rss_peak_kb = 0, rss_final_kb = 0;
  double max_cycle_gap_s = 0;
  std::vector<std::string> failures;
};

}  // namespace

int main(int argc, char** argv) {
  double minutes = 1;
  long domain = 170 + getpid() % 20;  // 170-189 (tests/CMakeLists.txt)
  unsigned seed = 1;
  bool json = false;
  std::string keep;
  CLI::App app(
      "handeye-soak: random valid and invalid commands at a handeyed of its own (the sim, "
      "loopback), "
      "checking that every one gets its reply and nothing leaks or stalls.",
      "handeye-soak");
  handeye::tools::configure(app);
  app.add_option("--minutes", minutes, "how long it runs")->check(handeye::tools::positive());
  handeye::tools::no_default(
      app.add_option("--domain", domain, "the daemon's DDS domain (default: one of 170..189)"))
      ->check(CLI::Range(0L, 231L));
  app.add_option("--seed", seed, "the commands' random sequence");
  app.add_flag("--json", json, "one JSON line");
  app.add_option("--keep", keep,
                 "the directory for the daemon's files, kept (default: a temporary one)");
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  const fs::path exe = fs::read_symlink("/proc/self/exe");
  const fs::path bin = exe.parent_path();
  const std::string source = HANDEYE_SOURCE_DIR;
  const std::string dir =
      keep.empty()
          ? (fs::temp_directory_path() / ("handeye-soak." + std::to_string(getpid()))).string()
          : keep;
  fs::create_directories(dir);
  const std::string xml_path = source + "/etc/cyclonedds.xml";

  // The experiment's configuration (the sim, 5x real time), learning online.
  std::string config;
  if (!handeye::read_file(source + "/etc/experiment.yaml", config)) return 1;
  auto replace = [&](const std::string& from, const std::string& to) {
    const auto at = config.find(from);
    if (at != std::string::npos) config.replace(at, from.size(), to);
  };
  replace("plugin_path: []",
          "plugin_path: [" + (bin.parent_path() / "lib/handeye/plugins").string() + "]");
  replace("state_dir: /var/lib/handeye", "state_dir: " + dir + "/state");
  replace("world: worlds/babble.yaml", "world: " + source + "/etc/worlds/default.yaml");
  replace("config: cyclonedds.xml", "config: " + xml_path);
  replace("stats_period_s: 30.0", "stats_period_s: 0");
  for (int k = 0; k < 2; ++k) replace("online: false", "online: true");
  if (!handeye::write_file_atomically(dir + "/handeyed.yaml", config)) return 1;

  const std::string log_path = dir + "/handeyed.log";
  setenv("CYCLONEDDS_URI", ("file://" + xml_path).c_str(), 1);
  const pid_t daemon =
      handeye::tools::spawn({(bin / "handeyed").string(), "--config", dir + "/handeyed.yaml",
                             "--domain", std::to_string(domain)},
                            log_path);
  if (daemon < 0) return 1;

  std::string xml;
  (void)handeye::read_file(xml_path, xml);
  const auto dom = static_cast<dds_domainid_t>(domain);
  const dds_entity_t d = dds_create_domain(dom, xml.c_str());
  const dds_entity_t p = dds_create_participant(dom, nullptr, nullptr);
  namespace m = handeye::ddsmodel;
  const dds_entity_t pub = m::publisher(p), sub = m::subscriber(p);
  const dds_entity_t w = m::writer(pub, m::create_topic(p, m::Topic::command), m::Topic::command);
  const dds_entity_t rr = m::reader(sub, m::create_topic(p, m::Topic::reply), m::Topic::reply);
  const dds_entity_t jr = m::reader(sub, m::create_topic(p, m::Topic::joints), m::Topic::joints);
  const dds_entity_t sr = m::reader(sub, m::create_topic(p, m::Topic::status), m::Topic::status);
  (void)d;

  Figures f;
  auto fail = [&](const std::string& why) {
    if (f.failures.size() < 50) f.failures.push_back(why);
  };
  // Ready: the latched status.
  {
    handeye_DaemonStatus st{};
    void* s[1] = {&st};
    dds_sample_info_t info[1];
    bool ready = false;
    for (int i = 0; i < 3000 && !ready; ++i) {
      ready = dds_take(sr, s, info, 1, 1) > 0 && info[0].valid_data;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    dds_publication_matched_status_t pm{};
    for (int i = 0; i < 1000 && pm.current_count == 0; ++i) {
      dds_get_publication_matched_status(w, &pm);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    if (!ready || pm.current_count == 0) {
      std::fprintf(stderr, "handeye-soak: no daemon on domain %ld (log: %s)\n", domain,
                   log_path.c_str());
      handeye::tools::stop(daemon);
      return 1;
    }
  }
  // Joint limits: the sim's, Table I.
  const handeye::sim::SimConfig sim = handeye::sim::default_config();
  double lo[5], hi[5];
  for (int j = 0; j < 5; ++j) {
    lo[j] = sim.calibration[j].min_rad();
    hi[j] = sim.calibration[j].max_rad();
  }

  std::mt19937 rng(seed);
  auto uniform = [&](double a, double b) {
    return std::uniform_real_distribution<double>(a, b)(rng);
  };
  const std::string client = "soak-" + std::to_string(getpid());
  std::map<std::uint64_t, Sent> sent;  // by request id
  std::uint64_t next_id = 1;
  int empty_client_pending = 0;
  auto send = [&](handeye_Command c, const std::string& what, double patience_s,
                  bool invalid = false, const std::string& reject_part = "") {
    if (c.client[0] == '\0' && !invalid) m::copy(c.client, client);
    if (c.request_id == 0) c.request_id = next_id++;
    ++f.commands;
    if (invalid) ++f.invalid;
    if (dds_write(w, &c) < 0) fail("write of " + what + " failed");
    if (c.client[0] == '\0') {
      ++empty_client_pending;
      return;
    }
    Sent& s = sent[c.request_id];
    if (s.what.empty()) {
      s = Sent{what, clock_type::now(), patience_s, 0, invalid, reject_part};
    }
  };
  auto command = [](handeye_CommandKind k) {
    handeye_Command c{};
    c.kind = k;
    return c;
  };

  // Replies and joint states, taken as they come.
  auto drain = [&] {
    handeye_Reply r{};
    void* s[1] = {&r};
    dds_sample_info_t info[1];
    while (dds_take(rr, s, info, 1, 1) > 0) {
      if (!info[0].valid_data) continue;
      if (r.kind == handeye_REPLY_ACCEPTED) continue;
      if (r.client[0] == '\0') {
        if (empty_client_pending-- <= 0)
          fail("a reply under the empty name nobody asked for");
        else if (r.kind != handeye_REPLY_REJECTED)
          fail("an empty client name was not rejected");
        ++f.replies;
        continue;
      }
      if (client != r.client) continue;  // another client's
      ++f.replies;
      auto it = sent.find(r.request_id);
      if (it == sent.end()) {
        fail("a reply to request " + std::to_string(r.request_id) + ", never sent");
        continue;
      }
      Sent& x = it->second;
      if (x.reuses > 0 && std::strstr(r.reason, "is still in flight") != nullptr) {
        --x.reuses;  // the reused id's refusal, not the first command's reply
        ++f.reuses_refused;
        continue;
      }
      if (x.finals >= 1 && x.reuses > 0) {
        --x.reuses;  // it came after the first command had ended: answered as itself
        continue;
      }
      if (++x.finals > 1)
        fail(x.what + " (request " + std::to_string(r.request_id) + ") answered twice");
      if (x.expect_reject) {
        if (r.kind != handeye_REPLY_REJECTED)
          fail(x.what + ": not rejected: " + r.reason);
        else if (!x.reject_part.empty() &&
                 std::string(r.reason).find(x.reject_part) == std::string::npos)
          fail(x.what + ": rejected for another reason: " + r.reason);
      }
    }
  };

  // The joint states on a thread of their own, at the rate they come (the
  // topic is keep-last 1): limits, the RT cycle, and the gaps between them.
  std::atomic<bool> watching{true};
  std::vector<std::string> joint_failures;
  std::thread joint_watch([&] {
    handeye_JointStates js{};
    void* j[1] = {&js};
    dds_sample_info_t info[1];
    std::uint64_t last_cycle = 0;
    clock_type::time_point last_at{};
    while (watching.load()) {
      if (dds_take(jr, j, info, 1, 1) <= 0 || !info[0].valid_data) {
        std::this_thread::sleep_for(std::chrono::microseconds(500));
        continue;
      }
      ++f.joint_samples;
      const auto now = clock_type::now();
      if (last_cycle != 0) {
        if (js.cycle <= last_cycle && joint_failures.size() < 10)
          joint_failures.push_back("the RT cycle counter went back or stood still");
        f.max_cycle_gap_s =
            std::max(f.max_cycle_gap_s, std::chrono::duration<double>(now - last_at).count());
      }
      last_cycle = js.cycle;
      last_at = now;
      for (std::uint32_t k = 0; k < js.count && k < 5; ++k) {
        if ((js.command[k] < lo[k] - 1e-9 || js.command[k] > hi[k] + 1e-9) &&
            joint_failures.size() < 10) {
          char buf[128];
          std::snprintf(buf, sizeof buf, "joint %u commanded %.4f outside [%.4f, %.4f]", k,
                        js.command[k], lo[k], hi[k]);
          joint_failures.push_back(buf);
        }
      }
    }
  });

  const auto start = clock_type::now();
  const auto end = start + std::chrono::duration<double>(minutes * 60);
  const auto warm = start + std::chrono::duration<double>(std::min(60.0, minutes * 60 / 3));
  auto next_rss = start;
  bool estopped = false;
  clock_type::time_point estop_until{};
  while (clock_type::now() < end) {
    drain();
    const auto now = clock_type::now();
    if (now >= next_rss) {
      next_rss = now + std::chrono::seconds(2);
      const long kb = rss_kb(daemon);
      if (kb < 0) {
        fail("the daemon is gone");
        break;
      }
      if (now >= warm && f.rss_warm_kb == 0) f.rss_warm_kb = kb;
      f.rss_peak_kb = std::max(f.rss_peak_kb, kb);
      f.rss_final_kb = kb;
    }
    if (estopped && now >= estop_until) {
      send(command(handeye_CMD_ESTOP_RELEASE), "estop release", 10);
      estopped = false;
    }
    const int pick = std::uniform_int_distribution<int>(0, 99)(rng);
    handeye_Command c{};
    if (pick < 10) {
      send(command(handeye_CMD_STATUS), "status", 10);
    } else if (pick < 20) {
      c = command(handeye_CMD_BABBLE);
      c.count = static_cast<std::uint32_t>(1 + rng() % 3);
      ++f.goals;
      send(c, "babble", 120);
    } else if (pick < 32) {
      c = command(handeye_CMD_REACH);
      const double r = uniform(0.2, 0.35), a = uniform(-0.6, 0.6);
      c.target[0] = r * std::cos(a);
      c.target[1] = r * std::sin(a);
      c.target[2] = uniform(0.0, 0.15);
      c.tolerance = 0.01;
      c.timeout_s = 5;
      ++f.goals;
      send(c, "reach", 60);
    } else if (pick < 40) {
      c = command(handeye_CMD_LOOK);
      c.target[0] = uniform(0.2, 0.5);
      c.target[1] = uniform(-0.2, 0.2);
      c.target[2] = uniform(0.0, 0.2);
      c.timeout_s = 2;
      ++f.goals;
      send(c, "look", 30);
    } else if (pick < 46) {
      ++f.goals;
      send(command(pick % 2 ? handeye_CMD_STOP : handeye_CMD_HOME), pick % 2 ? "stop" : "home", 60);
    } else if (pick < 50) {
      if (!estopped) {
        ++f.estops;
        send(command(handeye_CMD_ESTOP), "estop", 10);
        estopped = true;
        estop_until = now + std::chrono::milliseconds(200 + rng() % 800);
      }
    } else if (pick < 55) {
      c = command(handeye_CMD_SAVE);
      if (rng() % 2) m::copy(c.name, "forward");
      ++f.saves;
      send(c, "save", 30);
    } else if (pick < 59) {
      c = command(handeye_CMD_TRAIN);
      m::copy(c.name, rng() % 2 ? "forward" : "reverse");
      c.count = static_cast<std::uint32_t>(500 + rng() % 2000);
      ++f.trains;
      send(c, "train", 120);
      if (rng() % 2) {
        handeye_Command cancel = command(handeye_CMD_TRAIN_CANCEL);
        send(cancel, "train cancel", 30);
      }
    } else if (pick < 61) {
      c = command(handeye_CMD_SET_LEARNER);
      m::copy(c.name, "reverse");
      m::copy(c.value, rng() % 2 ? "issgpr" : "lwpr");
      ++f.swaps;
      send(c, "learner set", 60);
    } else if (pick < 63) {
      c = command(handeye_CMD_RELOAD);
      m::copy(c.name, rng() % 2 ? "eye" : "gaze");
      ++f.reloads;
      send(c, "reload", 60);
    } else {
      // Invalid: each must be rejected, with its reason.
      switch (pick % 9) {
        case 0:
          c = command(handeye_CMD_REACH);
          c.target[0] = NAN;
          send(c, "reach NaN", 10, true, "not finite");
          break;
        case 1:
          c = command(handeye_CMD_BABBLE);
          c.count = 2;
          c.timeout_s = -1;
          send(c, "babble timeout -1", 10, true, "timeout");
          break;
        case 2:
          c = command(handeye_CMD_SET_LEARNER);
          m::copy(c.name, "forward");
          m::copy(c.value, "../../tmp/evil");
          send(c, "learner set path", 10, true, "not a plugin name");
          break;
        case 3:
          c = command(handeye_CMD_LOAD);
          m::copy(c.name, "forward");
          m::copy(c.value, "/etc/passwd");
          send(c, "load path", 10, true, "not a file name");
          break;
        case 4:
          c = command(handeye_CMD_TRAIN);
          c.count = 4294967295u;
          send(c, "train 2^32-1", 10, true, "at most");
          break;
        case 5:
          c = command(handeye_CMD_STOP);  // empty client name
          send(c, "stop from nobody", 10, true);
          break;
        case 6: {
          // A babble, then a status under its id while it runs: refused
          // (the babble's own reply follows under the same id).
          c = command(handeye_CMD_BABBLE);
          c.count = 2;
          ++f.goals;
          const std::uint64_t id = next_id++;
          c.request_id = id;
          send(c, "babble", 120);
          handeye_Command dup = command(handeye_CMD_STATUS);
          m::copy(dup.client, client);
          dup.request_id = id;
          ++sent[id].reuses;
          ++f.commands;
          ++f.invalid;
          if (dds_write(w, &dup) < 0) fail("write of a reused id failed");
          break;
        }
        case 7:
          c = command(handeye_CMD_REACH);
          c.target[0] = 5;
          send(c, "reach outside", 10, true, "outside the workspace");
          break;
        default:
          c = command(handeye_CMD_LOOK);
          c.target[2] = INFINITY;
          send(c, "look inf", 10, true, "not finite");
          break;
      }
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20 + rng() % 60));
  }
  if (estopped) send(command(handeye_CMD_ESTOP_RELEASE), "estop release", 10);
  send(command(handeye_CMD_STOP), "stop", 30);
  handeye_Command cancel = command(handeye_CMD_TRAIN_CANCEL);
  send(cancel, "train cancel", 30);
  // Every command answered: wait for the last ones.
  const auto last = clock_type::now() + std::chrono::seconds(120);
  auto outstanding = [&] {
    long n = 0;
    for (const auto& [id, s] : sent) n += (s.finals == 0 ? 1 : 0) + s.reuses;
    return n + std::max(0, empty_client_pending);
  };
  while (outstanding() > 0 && clock_type::now() < last) {
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  drain();
  for (const auto& [id, s] : sent) {
    if (s.finals == 0) fail(s.what + " (request " + std::to_string(id) + ") never answered");
    if (s.reuses > 0)
      fail("a command under the reused id " + std::to_string(id) + " never answered");
  }
  if (empty_client_pending > 0) fail("a command from an empty client name never answered");
  f.rss_final_kb = rss_kb(daemon);
  if (f.rss_warm_kb > 0 && f.rss_final_kb > f.rss_warm_kb + f.rss_warm_kb / 10 + 16 * 1024) {
    fail("resident memory grew from " + std::to_string(f.rss_warm_kb) +
         " kB after the warm-up to " + std::to_string(f.rss_final_kb) + " kB");
  }
  watching.store(false);
  joint_watch.join();
  for (const std::string& why : joint_failures) fail(why);
  if (f.max_cycle_gap_s > 1.0)
    fail("the joint states stopped for " + std::to_string(f.max_cycle_gap_s) + " s");
  const int rc = handeye::tools::stop(daemon);
  if (!(WIFEXITED(rc) && WEXITSTATUS(rc) == 0)) fail("the daemon did not exit cleanly");
  dds_delete(d);

  // The log: nothing but what was provoked.
  std::string log;
  (void)handeye::read_file(log_path, log);
  // What the soak provokes: a learner swap leaves the network's model file
  // (the other plugin's) alone and does not write over it
  // (Daemon::set_learner). Each entry: all of its parts on one line.
  const std::vector<std::vector<std::string>> provoked = {
      {"reverse: ", "reverse.model: not a handeye ",
       "starting from an empty model and leaving the file alone"},
      {"reverse: not saving over ", "reverse.model, which could not be loaded"},
  };
  auto is_provoked = [&](const std::string& line) {
    return std::any_of(
        provoked.begin(), provoked.end(), [&](const std::vector<std::string>& parts) {
          return std::all_of(parts.begin(), parts.end(), [&](const std::string& part) {
            return line.find(part) != std::string::npos;
          });
        });
  };
  std::istringstream lines(log);
  std::string line;
  int unexpected = 0;
  while (std::getline(lines, line)) {
    if (line.find("error:") == std::string::npos && line.find("warning:") == std::string::npos)
      continue;
    if (line.find("SCHED_FIFO") != std::string::npos ||
        line.find("mlockall") != std::string::npos || line.find("CPU") != std::string::npos)
      continue;  // RT privileges on this machine
    if (is_provoked(line)) continue;
    if (++unexpected <= 10) fail("log: " + line);
  }

  if (json) {
    handeye::tools::print_json({{"minutes", handeye::tools::rounded(minutes, 2)},
                                {"commands", f.commands},
                                {"invalid", f.invalid},
                                {"goals", f.goals},
                                {"estops", f.estops},
                                {"reloads", f.reloads},
                                {"learner_swaps", f.swaps},
                                {"saves", f.saves},
                                {"trains", f.trains},
                                {"replies", f.replies},
                                {"joint_samples", f.joint_samples},
                                {"max_joint_gap_s", handeye::tools::rounded(f.max_cycle_gap_s, 3)},
                                {"rss_after_warmup_kb", f.rss_warm_kb},
                                {"rss_peak_kb", f.rss_peak_kb},
                                {"rss_final_kb", f.rss_final_kb},
                                {"reused_ids_refused", f.reuses_refused},
                                {"failures", f.failures.size()}});
  } else {
    std::printf(
        "soak %.1f min: %ld commands (%ld invalid), %ld goals, %ld e-stops, %ld reloads, %ld "
        "learner "
        "swaps, %ld saves, %ld training runs; %ld final replies; joint states %ld, longest gap "
        "%.3f s; "
        "RSS %ld kB after warm-up, peak %ld kB, final %ld kB\n",
        minutes, f.commands, f.invalid, f.goals, f.estops, f.reloads, f.swaps, f.saves, f.trains,
        f.replies, f.joint_samples, f.max_cycle_gap_s, f.rss_warm_kb, f.rss_peak_kb,
        f.rss_final_kb);
  }
  for (const std::string& why : f.failures) std::fprintf(stderr, "handeye-soak: %s\n", why.c_str());
  if (f.failures.empty() && keep.empty()) fs::remove_all(dir);
  if (!f.failures.empty())
    std::fprintf(stderr, "handeye-soak: the daemon's files are in %s\n", dir.c_str());
  return f.failures.empty() ? 0 : 1;
}
