// handeye-bench dds: a command's round trip through handeyed (the real
// daemon on the simulated robot, started here) on loopback, beside ddsperf's
// ping-pong on another domain in the same run, and the RT thread's share of
// publishing the joint states (the snapshot copy into its Latest, timed in
// isolation: the rest happens on the bridge's thread). --secure: the same
// with DDS Security on both sides (handeye-security's governance: discovery
// and data encrypted), ddsperf included.
#include <dds/dds.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bench.hpp"
#include "common/tool_support.hpp"
#include "control_loop.hpp"
#include "handeye.h"
#include "handeye/files.hpp"
#include "handeye_dds.hpp"

namespace handeye::bench {
namespace {

using tools::spawn;
using tools::stop;

// The last "50% Xus ... 99% Yus" of ddsperf's ping output: one-way times.
bool ddsperf_percentiles(const std::string& log, double& p50, double& p99) {
  std::ifstream in(log);
  std::string line;
  bool found = false;
  while (std::getline(in, line)) {
    const auto a = line.find(" 50% "), b = line.find(" 99% ");
    if (a == std::string::npos || b == std::string::npos) continue;
    p50 = std::atof(line.c_str() + a + 5);
    p99 = std::atof(line.c_str() + b + 5);
    found = p50 > 0 && p99 > 0;
  }
  return found;
}

// The daemon's configuration for a run: the sim and hold, on loopback.
void write_daemon_config(const std::string& work, const std::filesystem::path& bin,
                         const std::string& src, const std::string& xml_path, bool secure) {
  std::ofstream cfg(work + "/handeyed.yaml");
  cfg << "daemon:\n  plugin_path: [" << (bin.parent_path() / "lib/handeye/plugins").string()
      << "]\n  state_dir: " << work
      << "/state\n  stats_period_s: 0\nexecutive:\n  period_s: 0.001\ndds:\n  config: "
      << xml_path;
  if (secure) cfg << "\n  security: {dir: " << work << "/sec, identity: handeyed}";
  cfg << "\ncomponents:\n  - {name: robot, plugin: sim, kind: hardware, params: {world: " << src
      << "/etc/worlds/default.yaml}}\n  - {name: hold, plugin: hold, kind: behaviour}\n";
}

struct Options {
  bool json = false, secure = false, goal = false, query = false;
  int count = 2000;
  int flood = 0;  ///< --flood N: the joint states under N commands instead
  long domain = 190 + (getpid() % 10) * 2;  // apart from the tests' domains (tests/CMakeLists.txt)
};

void define(CLI::App& sub, Options& o) {
  sub.add_flag("--json", o.json, "one JSON line");
  sub.add_option("--count", o.count, "commands timed")->check(CLI::Range(1, 10000000));
  sub.add_option("--domain", o.domain, "the daemon's DDS domain (default: one of 190..209)")
      ->check(CLI::Range(0, 231));
  sub.add_flag("--secure", o.secure, "with DDS Security (identities made for the run)");
  CLI::Option* goal = sub.add_flag("--goal", o.goal, "time a goal (stop) through the RT thread");
  sub.add_option("--flood", o.flood,
                 "instead: the joint states' gaps while N commands arrive at once, beside the "
                 "same run's gaps with none")
      ->check(CLI::Range(1, 10000000))
      ->excludes(goal);
  sub.add_flag("--status", o.query, "time a status query")->excludes(goal);
}

// The joint states' arrival gaps (ms) over `seconds`, or while `busy`.
std::vector<double> joint_gaps(dds_entity_t reader, double seconds, const std::atomic<bool>* busy) {
  handeye_JointStates js{};
  void* samples[1] = {&js};
  dds_sample_info_t info[1];
  std::vector<double> gaps;
  std::chrono::steady_clock::time_point last{};
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (busy != nullptr ? busy->load() : std::chrono::steady_clock::now() < end) {
    while (dds_take(reader, samples, info, 1, 1) > 0) {
      if (!info[0].valid_data) continue;
      const auto now = std::chrono::steady_clock::now();
      if (last.time_since_epoch().count() != 0)
        gaps.push_back(std::chrono::duration<double, std::milli>(now - last).count());
      last = now;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  return gaps;
}

// --flood N: the state publisher against a command flood. The joint states
// (100 Hz) are read for 2 s with no commands, then while N commands (status
// and malformed reaches, each answered at once) are written as fast as a
// keep-all writer takes them; both phases' gaps, side by side.
int flood(const Options& o, const std::string& work, const std::filesystem::path& bin,
          const std::string& src, const std::string& xml_path, const std::string& xml) {
  write_daemon_config(work, bin, src, xml_path, false);
  setenv("CYCLONEDDS_URI", ("file://" + xml_path).c_str(), 1);
  const pid_t daemon = spawn({(bin / "handeyed").string(), "--config", work + "/handeyed.yaml",
                              "--domain", std::to_string(o.domain)},
                             work + "/handeyed.log");
  const auto dom = static_cast<dds_domainid_t>(o.domain);
  const dds_entity_t d = dds_create_domain(dom, xml.c_str());
  namespace m = ddsmodel;
  const dds_entity_t p = dds_create_participant(dom, nullptr, nullptr);
  const dds_entity_t w = m::writer(m::publisher(p), m::create_topic(p, m::Topic::command), m::Topic::command);
  const dds_entity_t joints = m::reader(m::subscriber(p), m::create_topic(p, m::Topic::joints), m::Topic::joints);
  // Replies kept whatever their number, and counted.
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  const dds_entity_t replies = dds_create_reader(m::subscriber(p), m::create_topic(p, m::Topic::reply), q, nullptr);
  dds_delete_qos(q);
  dds_publication_matched_status_t pm{};
  for (int i = 0; i < 5000 && pm.current_count == 0; ++i) {
    dds_get_publication_matched_status(w, &pm);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  int rc = 0;
  std::vector<double> quiet, busy;
  long answered = 0;
  double flood_s = 0;
  if (pm.current_count == 0 || joint_gaps(joints, 3.0, nullptr).empty()) {
    std::fprintf(stderr, "handeye-bench dds --flood: no daemon on domain %ld\n", o.domain);
    rc = 1;
  } else {
    quiet = joint_gaps(joints, 2.0, nullptr);
    std::atomic<bool> sending{true};
    const auto t0 = std::chrono::steady_clock::now();
    std::thread sender([&] {
      handeye_Command c{};
      m::copy(c.client, "bench-flood");
      for (int i = 0; i < o.flood; ++i) {
        c.request_id = static_cast<std::uint64_t>(i);
        c.kind = i % 2 == 0 ? handeye_CMD_STATUS : handeye_CMD_REACH;
        c.target[0] = 5;  // outside the workspace
        dds_write(w, &c);
      }
      sending = false;
    });
    busy = joint_gaps(joints, 0, &sending);
    sender.join();
    flood_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    handeye_Reply r{};
    void* samples[1] = {&r};
    dds_sample_info_t info[1];
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (answered < o.flood && std::chrono::steady_clock::now() < end) {
      while (dds_take(replies, samples, info, 1, 1) > 0) answered += info[0].valid_data ? 1 : 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  dds_delete(d);
  stop(daemon);
  std::filesystem::remove_all(work);
  if (rc != 0 || quiet.empty() || busy.empty()) return 1;
  const Percentiles a = percentiles(quiet), b = percentiles(busy);
  const double a_max = *std::max_element(quiet.begin(), quiet.end()),
               b_max = *std::max_element(busy.begin(), busy.end());
  if (o.json) {
    tools::print_json({{"joint_gap_ms_quiet", {{"p50", tools::rounded(a.p50, 2)}, {"p99", tools::rounded(a.p99, 2)},
                                               {"max", tools::rounded(a_max, 2)}}},
                       {"joint_gap_ms_flood", {{"p50", tools::rounded(b.p50, 2)}, {"p99", tools::rounded(b.p99, 2)},
                                               {"max", tools::rounded(b_max, 2)}}},
                       {"ratio_p99", a.p99 > 0 ? tools::rounded(b.p99 / a.p99, 2) : 0.0},
                       {"commands", o.flood},
                       {"answered", answered},
                       {"flood_s", tools::rounded(flood_s, 3)}});
  } else {
    std::printf("joint states, no commands:        gap p50 %.2f ms  p99 %.2f ms  max %.2f ms (%zu)\n", a.p50,
                a.p99, a_max, quiet.size());
    std::printf("joint states, %d commands in %.2f s: gap p50 %.2f ms  p99 %.2f ms  max %.2f ms (%zu); %ld answered\n",
                o.flood, flood_s, b.p50, b.p99, b_max, busy.size(), answered);
  }
  return answered == o.flood ? 0 : 1;
}

int dds(const Options& o) {
  const bool json = o.json, secure = o.secure, goal = o.goal, query = o.query;
  const int count = o.count;
  const long domain = o.domain;
  const std::string src = HANDEYE_SOURCE_DIR, xml_path = src + "/etc/cyclonedds.xml";
  std::string xml;
  if (!read_file(xml_path, xml)) {
    std::fprintf(stderr, "handeye-bench dds: cannot read %s\n", xml_path.c_str());
    return 1;
  }
  const std::filesystem::path bin = std::filesystem::read_symlink("/proc/self/exe").parent_path();
  const std::string work =
      std::filesystem::temp_directory_path() / ("handeye-bench-dds-" + std::to_string(getpid()));
  std::filesystem::create_directories(work);
  if (o.flood > 0) return flood(o, work, bin, src, xml_path, xml);
  std::string perf_xml_path = xml_path;  // ddsperf: loopback too
  ddsmodel::Identity client_identity;
  if (secure) {
    // A CA of the run's own: the daemon, this client (an operator) and
    // ddsperf (the perf role), all with the shipped governance.
    const std::string sec = work + "/sec", tool = (bin / "handeye-security").string();
    for (const std::string& a : {" init " + sec, " identity " + sec + " handeyed --role daemon",
                                 " identity " + sec + " bench --role operator",
                                 " identity " + sec + " perf --role perf"}) {
      if (std::system((tool + a + " >/dev/null").c_str()) != 0) {
        std::fprintf(stderr, "handeye-bench dds: %s%s failed\n", tool.c_str(), a.c_str());
        std::filesystem::remove_all(work);
        return 1;
      }
    }
    client_identity = {sec, "bench"};
    std::string why;
    if (!ddsmodel::check_identity(client_identity, why)) {
      std::fprintf(stderr, "handeye-bench dds: %s\n", why.c_str());
      std::filesystem::remove_all(work);
      return 1;
    }
#ifdef HANDEYE_DDS_SECURITY_PLUGINS
    // ddsperf takes security from its configuration file.
    const std::string lib = HANDEYE_DDS_SECURITY_PLUGINS;
    const auto lib_el = [&](const char* so, const char* init, const char* fini) {
      return "<Library path=\"" + lib + "/" + so + "\" initFunction=\"" + init +
             "\" finalizeFunction=\"" + fini + "\"/>";
    };
    const std::string security =
        "<Security><Authentication>" +
        lib_el("libdds_security_auth.so", "init_authentication", "finalize_authentication") +
        "<IdentityCertificate>file:" + sec +
        "/perf/cert.pem</IdentityCertificate><IdentityCA>file:" + sec +
        "/ca.pem</IdentityCA><PrivateKey>file:" + sec +
        "/perf/key.pem</PrivateKey></Authentication><AccessControl>" +
        lib_el("libdds_security_ac.so", "init_access_control", "finalize_access_control") +
        "<PermissionsCA>file:" + sec + "/ca.pem</PermissionsCA><Governance>file:" + sec +
        "/governance.p7s</Governance><Permissions>file:" + sec +
        "/perf/permissions.p7s</Permissions></AccessControl><Cryptographic>" +
        lib_el("libdds_security_crypto.so", "init_crypto", "finalize_crypto") +
        "</Cryptographic></Security>";
    std::string perf_xml = xml;
    const std::size_t at = perf_xml.rfind("</Domain>");
    if (at == std::string::npos) {
      std::fprintf(stderr, "handeye-bench dds: %s has no </Domain>\n", xml_path.c_str());
      return 1;
    }
    perf_xml.insert(at, security);
    perf_xml_path = work + "/ddsperf-secure.xml";
    std::ofstream(perf_xml_path) << perf_xml;
#endif
  }
  setenv("CYCLONEDDS_URI", ("file://" + perf_xml_path).c_str(), 1);
  write_daemon_config(work, bin, src, xml_path, secure);
  const pid_t daemon = spawn({(bin / "handeyed").string(), "--config", work + "/handeyed.yaml",
                              "--domain", std::to_string(domain)},
                             work + "/handeyed.log");
  // A client like the handeye CLI, on the daemon's domain.
  const auto dom = static_cast<dds_domainid_t>(domain);
  const dds_entity_t d = dds_create_domain(dom, xml.c_str());
  namespace m = ddsmodel;
  const dds_entity_t p = m::participant(dom, client_identity);
  // The next command is written in the reply listener, on Cyclone's
  // receive thread. A keep-all writer there can block on its unacknowledged
  // history (Cyclone's WhcHighInit, 30 kB: ~116 commands here) while the
  // acknowledgements wait for that very thread: the run stalled at command
  // 116 once in ~15 runs. A ping-pong has one command in flight, so the
  // bench's writer is keep-last (same reliability, so it matches the same).
  dds_qos_t* wq = m::qos(m::Topic::command);
  dds_qset_history(wq, DDS_HISTORY_KEEP_LAST, 8);
  const dds_entity_t w =
      dds_create_writer(m::publisher(p, m::command_partition(m::kPartition, client_identity)),
                        m::create_topic(p, m::Topic::command), wq, nullptr);
  dds_delete_qos(wq);
  // Like ddsperf's ping: the reply listener (on Cyclone's receive thread)
  // times the reply and writes the next command at once.
  struct PingState {
    dds_entity_t writer = 0;
    handeye_Command c{};
    int sent = 0, total = 0, warmup = 100;
    std::chrono::steady_clock::time_point t0;
    std::vector<double> rtt;
    std::mutex mutex;
    std::condition_variable done;
    bool finished = false;
  } pinger;
  pinger.writer = w;
  dds_listener_t* listener = dds_create_listener(&pinger);
  dds_lset_data_available(listener, [](dds_entity_t reader, void* arg) {
    auto& s = *static_cast<PingState*>(arg);
    handeye_Reply reply{};
    void* samples[1] = {&reply};
    dds_sample_info_t info[1];
    bool got = false;
    while (dds_take(reader, samples, info, 1, 1) > 0)
      got = got || (info[0].valid_data && reply.request_id == s.c.request_id);
    if (!got) return;
    const auto now = std::chrono::steady_clock::now();
    if (s.sent > s.warmup)
      s.rtt.push_back(std::chrono::duration<double, std::micro>(now - s.t0).count());
    if (s.sent >= s.total) {
      const std::lock_guard<std::mutex> lock(s.mutex);
      s.finished = true;
      s.done.notify_one();
      return;
    }
    s.c.request_id = static_cast<std::uint64_t>(s.sent++);
    s.t0 = std::chrono::steady_clock::now();
    dds_write(s.writer, &s.c);
  });
  const dds_entity_t r =
      m::reader(m::subscriber(p), m::create_topic(p, m::Topic::reply), m::Topic::reply, listener);
  dds_delete_listener(listener);
  dds_publication_matched_status_t pm{};
  dds_subscription_matched_status_t sm{};
  for (int i = 0; i < 5000 && !(pm.current_count > 0 && sm.current_count > 0); ++i) {
    dds_get_publication_matched_status(w, &pm);
    dds_get_subscription_matched_status(r, &sm);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  std::vector<double> rtt;
  if (pm.current_count > 0 && sm.current_count > 0) {
    m::copy(pinger.c.client, "bench");
    // estop release is answered by the command handler at once;
    // --goal sends stop, a goal: through the RT thread's goal queue, its
    // final event back, and the bridge's thread that turns it into a reply.
    // --status sends the status query (answered at once with the
    // components, and no latched status written, which estop release does).
    pinger.c.kind = goal    ? handeye_CMD_STOP
                    : query ? handeye_CMD_STATUS
                            : handeye_CMD_ESTOP_RELEASE;
    pinger.total = count + pinger.warmup;
    {
      std::unique_lock<std::mutex> lock(pinger.mutex);
      pinger.c.request_id = static_cast<std::uint64_t>(pinger.sent++);
      pinger.t0 = std::chrono::steady_clock::now();
      dds_write(w, &pinger.c);
      // A lost reply ends the run (what was timed so far is reported).
      pinger.done.wait_for(lock, std::chrono::seconds(30), [&] { return pinger.finished; });
    }
  }
  dds_set_listener(r, nullptr);
  rtt = pinger.rtt;
  dds_delete(d);
  stop(daemon);
  // The daemon's own account of the hops (logged at its stop).
  double hop[4] = {0, 0, 0, 0};
  {
    std::ifstream log(work + "/handeyed.log");
    std::string line;
    while (std::getline(log, line)) {
      const auto at = line.find("arrival to the take p50 ");
      if (at == std::string::npos) continue;
      std::sscanf(line.c_str() + at,
                  "arrival to the take p50 %lf us p99 %lf us; handling p50 %lf us p99 %lf us",
                  &hop[0], &hop[1], &hop[2], &hop[3]);
    }
  }
  // ddsperf ping-pong on the next domain, in the same run.
  const std::string d2 = std::to_string(domain + 1);
  const pid_t pong = spawn({"/usr/bin/ddsperf", "-D", "5", "-i", d2, "pong"}, work + "/pong.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const pid_t ping = spawn({"/usr/bin/ddsperf", "-D", "3", "-i", d2, "ping"}, work + "/ping.log");
  tools::wait_for(ping);
  stop(pong);
  double one_way_p50 = 0, one_way_p99 = 0;
  const bool have_ddsperf = ddsperf_percentiles(work + "/ping.log", one_way_p50, one_way_p99);
  // The RT thread's share: one cycle's snapshot into the Latest.
  JointSnapshot snap;
  Latest<JointSnapshot> latest;
  std::vector<double> publish;
  for (int k = 0; k < 20000; ++k) {
    const auto t0 = std::chrono::steady_clock::now();
    snap.cycle = static_cast<std::uint64_t>(k);
    snap.count = 5;
    for (std::size_t j = 0; j < 5; ++j) {
      snap.position[j] = 0.1 * static_cast<double>(j + k);
      snap.velocity[j] = 0;
      snap.command[j] = snap.position[j];
    }
    latest.write(snap);
    publish.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  std::filesystem::remove_all(work);
  if (rtt.empty()) {
    std::fprintf(stderr, "handeye-bench dds: no reply from handeyed on domain %ld\n", domain);
    return 1;
  }
  const Percentiles ours = percentiles(rtt), pub_cost = percentiles(publish);
  const double ref50 = 2 * one_way_p50, ref99 = 2 * one_way_p99;  // ddsperf prints one-way times
  if (json) {
    tools::print_json(
        {{"roundtrip_us", percentiles_json(ours, 1)},
         {"ddsperf_roundtrip_us",
          {{"p50", have_ddsperf ? tools::rounded(ref50, 1) : 0.0},
           {"p99", have_ddsperf ? tools::rounded(ref99, 1) : 0.0}}},
         {"rt_publish_cost_us", percentiles_json(pub_cost, 3)},
         {"ratio_p50", have_ddsperf && ref50 > 0 ? tools::rounded(ours.p50 / ref50, 2) : 0.0},
         {"commands", rtt.size()},
         {"secure", secure},
         {"command", goal    ? "stop"
                     : query ? "status"
                             : "estop_release"},
         {"daemon_hops_us",
          {{"arrival_p50", tools::rounded(hop[0], 1)},
           {"arrival_p99", tools::rounded(hop[1], 1)},
           {"handling_p50", tools::rounded(hop[2], 1)},
           {"handling_p99", tools::rounded(hop[3], 1)}}}});
  } else {
    std::printf(
        "command round trip through handeyed: p50 %.1f us  p99 %.1f us (%zu %s commands%s)\n",
        ours.p50, ours.p99, rtt.size(),
        goal    ? "stop"
        : query ? "status"
                : "estop release",
        secure ? ", DDS Security" : "");
    std::printf("ddsperf ping-pong round trip:        p50 %.1f us  p99 %.1f us%s\n", ref50, ref99,
                have_ddsperf ? "" : " (ddsperf gave nothing)");
    std::printf("RT thread's publishing share:        p50 %.3f us  p99 %.3f us\n", pub_cost.p50,
                pub_cost.p99);
    std::printf(
        "in the daemon: arrival to the take p50 %.1f us p99 %.1f us; handling "
        "(routing, the reply when at once) p50 %.1f us p99 %.1f us\n",
        hop[0], hop[1], hop[2], hop[3]);
  }
  return have_ddsperf ? 0 : 1;
}

}  // namespace

void add_dds(CLI::App& app, Run& chosen) {
  add<Options>(app, chosen, "dds",
               "a command's round trip through a handeyed it starts (sim, loopback), beside "
               "ddsperf's ping-pong",
               define, dds);
}

}  // namespace handeye::bench
