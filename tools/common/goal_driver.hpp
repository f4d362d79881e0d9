// Drives a running Daemon's behaviours in-process, as the DDS bridge does:
// goals pushed to the control loop, its events read back. For tests and
// benchmarks that run the daemon without DDS. Not for the RT thread.
#pragma once

#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "daemon.hpp"
#include "handeye/behaviour.hpp"

namespace handeye::tools {

/// The shipped etc/experiment.yaml (under `source_dir`) made to run from a
/// build tree (in-process or as a child daemon): plugins from `plugin_dir`, state in `state_dir`, the default
/// world (explore has the ball on the table to find) and DDS off, then
/// `more` edits (each a line's text and its replacement). Empty, with
/// `error` saying which text is missing, when a line to rewrite is not there.
inline std::string in_process_config(const std::string& source_dir, const std::string& plugin_dir,
                                     const std::string& state_dir, std::string& error,
                                     const std::vector<std::pair<std::string, std::string>>& more = {}) {
  std::ifstream in(source_dir + "/etc/experiment.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string text = ss.str();
  std::vector<std::pair<std::string, std::string>> edits = {
      {"plugin_path: []", "plugin_path: [" + plugin_dir + "]"},
      {"state_dir: /var/lib/handeye", "state_dir: " + state_dir},
      {"world: worlds/babble.yaml", "world: " + source_dir + "/etc/worlds/default.yaml"},
      {"  enabled: true\n", "  enabled: false\n"},
  };
  edits.insert(edits.end(), more.begin(), more.end());
  for (const auto& [from, to] : edits) {
    const auto at = text.find(from);
    if (at == std::string::npos) {
      error = source_dir + "/etc/experiment.yaml has no '" + from + "'";
      return {};
    }
    text.replace(at, from.size(), to);
  }
  return text;
}

class GoalDriver {
 public:
  explicit GoalDriver(Daemon& daemon) : daemon_(daemon) {}

  /// Queues a goal for the behaviours; false without a loop or when full.
  bool push(GoalKind kind, std::uint64_t id, std::uint32_t count = 0, double timeout_s = 0,
            const double* target = nullptr) {
    ControlLoop* loop = daemon_.loop();
    if (loop == nullptr) return false;
    Goal g;
    g.kind = kind;
    std::snprintf(g.ticket.client, sizeof g.ticket.client, "%s", "goal-driver");
    g.ticket.request_id = id;
    g.count = count;
    g.timeout_s = timeout_s;
    if (target != nullptr)
      for (int i = 0; i < 3; ++i) g.target[i] = target[i];
    return loop->push_goal(g);
  }

  /// Reads events and polls the daemon until `until` holds or `seconds`
  /// pass; whether `until` held.
  bool pump(double seconds, const std::function<bool()>& until) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    for (;;) {
      if (ControlLoop* loop = daemon_.loop()) {
        Event e;
        while (loop->pop_event(e)) events_.push_back(e);
      }
      if (until()) return true;
      if (std::chrono::steady_clock::now() >= end) return false;
      daemon_.poll();
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  /// Whether goal `id` has had its final answer (done, failed, rejected).
  bool ended(std::uint64_t id) const {
    for (const Event& e : events_) {
      if (e.ticket.request_id == id &&
          (e.kind == EventKind::goal_done || e.kind == EventKind::goal_failed ||
           e.kind == EventKind::goal_rejected))
        return true;
    }
    return false;
  }
  /// Whether an event about goal `id` says `text`.
  bool said(std::uint64_t id, const char* text) const {
    for (const Event& e : events_)
      if (e.ticket.request_id == id && std::strstr(e.text, text) != nullptr) return true;
    return false;
  }
  /// Every event's text, a line each.
  std::string transcript() const {
    std::string out;
    for (const Event& e : events_) out += std::string(e.text) + "\n";
    return out;
  }
  const std::vector<Event>& events() const { return events_; }

  /// Thesis B's and paper A's goals in turn, on the shipped behaviours:
  /// babble `movements`, track for 1 s, explore until it asks, confirm
  /// (handed on as a reach), grasp, release, a reach beyond the joint
  /// limits, the workspace survey. Empty when every step ended
  /// in time, else the step that did not.
  std::string run_script(std::uint32_t movements) {
    auto step = [&](GoalKind kind, std::uint64_t id, double seconds, std::uint32_t count = 0,
                    double timeout_s = 0) {
      return push(kind, id, count, timeout_s) && pump(seconds, [&] { return ended(id); });
    };
    if (!step(GoalKind::babble, 1, 30 + 5.0 * movements, movements)) return "babble";
    if (!step(GoalKind::track, 2, 10, 0, 1.0)) return "track";
    if (!push(GoalKind::explore, 3) ||
        !pump(30, [&] { return said(3, "confirm or reject") || ended(3); }))
      return "explore";
    if (!step(GoalKind::confirm, 4, 60)) return "confirm";
    if (!step(GoalKind::grasp, 5, 10)) return "grasp";
    if (!step(GoalKind::release, 6, 10)) return "release";
    const double beyond[3] = {0.30, -0.06, 0.04};  // 26 mm beyond the limits
    if (!push(GoalKind::reach, 7, 0, 0, beyond) || !pump(30, [&] { return ended(7); })) return "reach beyond";
    if (!step(GoalKind::workspace, 8, 10)) return "workspace";
    return {};
  }

 private:
  Daemon& daemon_;
  std::vector<Event> events_;
};

}  // namespace handeye::tools
