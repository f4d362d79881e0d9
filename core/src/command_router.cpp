#include "command_router.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "plugin_loader.hpp"

namespace handeye {

const char* command_name(int kind) noexcept {
  switch (kind) {
    case handeye_CMD_STATUS: return "status";
    case handeye_CMD_REACH: return "reach";
    case handeye_CMD_REACH_OBJECT: return "reach the salient object";
    case handeye_CMD_BABBLE: return "babble";
    case handeye_CMD_TRAIN: return "train";
    case handeye_CMD_SAVE: return "save";
    case handeye_CMD_LOAD: return "load";
    case handeye_CMD_EXPLORE: return "explore";
    case handeye_CMD_CONFIRM: return "confirm";
    case handeye_CMD_REJECT: return "reject";
    case handeye_CMD_GRASP: return "grasp";
    case handeye_CMD_RELEASE: return "release";
    case handeye_CMD_HOME: return "home";
    case handeye_CMD_STOP: return "stop";
    case handeye_CMD_ESTOP: return "estop";
    case handeye_CMD_ESTOP_RELEASE: return "estop release";
    case handeye_CMD_RELOAD: return "reload";
    case handeye_CMD_SET_LEARNER: return "learner set";
    case handeye_CMD_LOOK: return "look";
    case handeye_CMD_TRACK: return "track";
    case handeye_CMD_TRAIN_CANCEL: return "train cancel";
    case handeye_CMD_MOVE: return "move";
    case handeye_CMD_CALIBRATE_SACCADES: return "calibrate saccades";
    case handeye_CMD_CLEAR_OBSTACLES: return "obstacles clear";
    case handeye_CMD_WORKSPACE: return "workspace";
    default: return nullptr;
  }
}

std::optional<GoalKind> goal_kind_of(int kind) noexcept {
  switch (kind) {
    case handeye_CMD_REACH: return GoalKind::reach;
    case handeye_CMD_REACH_OBJECT: return GoalKind::reach_object;
    case handeye_CMD_BABBLE: return GoalKind::babble;
    case handeye_CMD_EXPLORE: return GoalKind::explore;
    case handeye_CMD_CONFIRM: return GoalKind::confirm;
    case handeye_CMD_REJECT: return GoalKind::reject;
    case handeye_CMD_GRASP: return GoalKind::grasp;
    case handeye_CMD_RELEASE: return GoalKind::release;
    case handeye_CMD_HOME: return GoalKind::home;
    case handeye_CMD_STOP: return GoalKind::stop;
    case handeye_CMD_LOOK: return GoalKind::look;
    case handeye_CMD_TRACK: return GoalKind::track;
    case handeye_CMD_MOVE: return GoalKind::move;
    case handeye_CMD_CALIBRATE_SACCADES: return GoalKind::calibrate_saccades;
    case handeye_CMD_WORKSPACE: return GoalKind::workspace;
    default: return std::nullopt;
  }
}

bool is_state_file_name(std::string_view name) noexcept {
  if (name.empty() || name.size() > 64 || name.front() == '.') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
           c == '_' || c == '-' || c == '.';
  });
}

std::optional<std::string> text_problem(const char* s, std::size_t size) {
  const void* nul = std::memchr(s, '\0', size);
  if (nul == nullptr) return std::string("is not terminated");
  const std::size_t n = static_cast<std::size_t>(static_cast<const char*>(nul) - s);
  for (std::size_t i = n + 1; i < size; ++i) {
    if (s[i] != '\0') return "has an embedded NUL at byte " + std::to_string(n);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) return "has a control character at byte " + std::to_string(i);
  }
  return std::nullopt;
}

namespace {

Routed answer(handeye_ReplyKind kind, std::string reason) {
  Routed r;
  r.route = Route::reply;
  r.reply = kind;
  r.reason = std::move(reason);
  return r;
}

Routed refuse(const char* what, const std::string& why) {
  return answer(handeye_REPLY_REJECTED, std::string(what) + ": " + why);
}

bool finite_at_least(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}

std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

}  // namespace

int kind_of(const handeye_Command& c) noexcept {
  int kind = 0;
  static_assert(sizeof kind == sizeof c.kind);
  std::memcpy(&kind, &c.kind, sizeof kind);
  return kind;
}

Routed route(const handeye_Command& c, const RouterLimits& limits, const RouterView& view) {
  const int kind_value = kind_of(c);
  const char* what = command_name(kind_value);
  if (what == nullptr) return answer(handeye_REPLY_REJECTED, "unknown command " + std::to_string(kind_value));
  if (c.client[0] == '\0') return refuse(what, "the client name is empty");
  if (auto p = text_problem(c.client, sizeof c.client)) return refuse(what, "the client name " + *p);
  if (auto p = text_problem(c.name, sizeof c.name)) return refuse(what, "the name " + *p);
  if (auto p = text_problem(c.value, sizeof c.value)) return refuse(what, "the value " + *p);

  switch (kind_value) {
    case handeye_CMD_STATUS: return answer(handeye_REPLY_DONE, view.status_text());
    case handeye_CMD_ESTOP: {
      if (!view.has_loop()) return answer(handeye_REPLY_FAILED, "estop: no control loop");
      Routed r;
      r.route = Route::estop;
      r.reply = handeye_REPLY_DONE;
      r.reason = "estop: every joint holds; estop release ends it";
      return r;
    }
    case handeye_CMD_ESTOP_RELEASE: {
      Routed r;
      r.route = Route::estop_release;
      r.reply = handeye_REPLY_DONE;
      r.reason = "estop released";
      return r;
    }
    case handeye_CMD_RELOAD:
      if (c.name[0] == '\0') return refuse(what, "which component?");
      break;
    case handeye_CMD_SET_LEARNER:
      if (c.name[0] == '\0' || c.value[0] == '\0')
        return refuse(what, "which network and which plugin?");
      if (!is_plugin_name(c.value)) {
        return refuse(what, std::string("'") + c.value +
                                "' is not a plugin name (a plugin is named, and found on the "
                                "daemon's plugin path; never a path)");
      }
      break;
    case handeye_CMD_SAVE:
    case handeye_CMD_LOAD:
      if (c.value[0] != '\0' && !is_state_file_name(c.value)) {
        return refuse(what, std::string("'") + c.value +
                                "' is not a file name in the state directory (letters, digits, "
                                "'.', '_', '-'; not starting with '.'; never a path)");
      }
      if (c.value[0] != '\0' && c.name[0] == '\0')
        return refuse(what, "a file is for one network: name it");
      break;
    case handeye_CMD_TRAIN:
      if (c.count > limits.max_train_iterations) {
        return refuse(what, std::to_string(c.count) + " iterations: at most " +
                                std::to_string(limits.max_train_iterations) + " in one run");
      }
      break;
    case handeye_CMD_TRAIN_CANCEL:
    case handeye_CMD_CLEAR_OBSTACLES:  // the manager: it writes the map's file
      break;
    default: {
      // A goal.
      const GoalKind kind = *goal_kind_of(kind_value);
      const double* t = c.target;
      if (kind == GoalKind::reach || kind == GoalKind::look) {
        if (!(std::isfinite(t[0]) && std::isfinite(t[1]) && std::isfinite(t[2])))
          return refuse(what, "the target is not finite");
      }
      if (kind == GoalKind::reach &&
          std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) > limits.workspace_radius_m) {
        return refuse(what, "the target is outside the workspace (more than " +
                                number(limits.workspace_radius_m) + " m from the root)");
      }
      if (!finite_at_least(c.tolerance, 0, 1e3))
        return refuse(what, "the tolerance must be finite and >= 0");
      if (!finite_at_least(c.timeout_s, 0, limits.max_timeout_s)) {
        return refuse(what, "the timeout must be finite, >= 0 and at most " +
                                number(limits.max_timeout_s) + " s");
      }
      // A boolean is 0 or 1 on the wire; the byte is read as a byte, so that
      // another value is refused rather than loaded as a bool.
      static_assert(sizeof c.fixations_only == 1);
      unsigned char fixations_only = 0;
      std::memcpy(&fixations_only, &c.fixations_only, 1);
      if (fixations_only > 1)
        return refuse(what, "fixations_only is " + std::to_string(fixations_only) + ", not true or false");
      if (kind == GoalKind::babble && (c.count == 0 || c.count > limits.max_babble)) {
        return refuse(what, "how many movements? (count " + std::to_string(c.count) + ", 1.." +
                                std::to_string(limits.max_babble) + ")");
      }
      if (!view.has_loop()) return answer(handeye_REPLY_FAILED, std::string(what) + ": no control loop");
      if (!view.handles(kind)) return refuse(what, "no active behaviour takes it");
      Goal moves;
      if (kind == GoalKind::move) {
        // Joints by name, each once, to positions within their limits.
        if (c.joint_count == 0 || c.joint_count > Goal::kMaxJoints) {
          return refuse(what, "how many joints? (joint_count " + std::to_string(c.joint_count) +
                                  ", 1.." + std::to_string(Goal::kMaxJoints) + ")");
        }
        for (std::uint32_t i = 0; i < c.joint_count; ++i) {
          const char* name = c.joints[i];
          if (auto bad = text_problem(name, sizeof c.joints[i])) {
            return refuse(what, "joint " + std::to_string(i) + "'s name " + *bad);
          }
          const auto j = view.joint(name);
          if (!j) return refuse(what, std::string("no joint named '") + name + "'");
          for (std::uint32_t k = 0; k < i; ++k) {
            if (moves.joint[k] == j->index) return refuse(what, std::string("joint '") + name + "' is given twice");
          }
          const double p = c.positions[i];
          if (!std::isfinite(p) || p < j->min || p > j->max) {
            return refuse(what, std::string(name) + "=" + number(p) + " rad is outside its limits [" +
                                    number(j->min) + ", " + number(j->max) + "]");
          }
          moves.joint[i] = j->index;
          moves.position[i] = p;
        }
        moves.joint_count = c.joint_count;
      }
      Routed r;
      r.route = Route::goal;
      r.reply = handeye_REPLY_ACCEPTED;
      Goal& g = r.goal;
      g.kind = kind;
      std::memcpy(g.ticket.client, c.client, sizeof g.ticket.client);
      g.ticket.request_id = c.request_id;
      for (int i = 0; i < 3; ++i) g.target[i] = t[i];
      g.tolerance = c.tolerance;
      g.timeout_s = c.timeout_s;
      g.count = c.count;
      g.seed = c.seed;
      g.fixations_only = fixations_only == 1;
      g.joint_count = moves.joint_count;
      for (std::uint32_t i = 0; i < moves.joint_count; ++i) {
        g.joint[i] = moves.joint[i];
        g.position[i] = moves.position[i];
      }
      return r;
    }
  }
  Routed r;
  r.route = Route::manager;
  r.reply = handeye_REPLY_ACCEPTED;
  return r;
}

// ---- RequestTracker -----------------------------------------------------------

std::vector<RequestTracker::Entry>::const_iterator RequestTracker::find(std::string_view client,
                                                                       std::uint64_t id) const {
  return std::find_if(entries_.begin(), entries_.end(),
                      [&](const Entry& e) { return e.id == id && e.client == client; });
}

RequestTracker::Begin RequestTracker::begin(std::string_view client, std::uint64_t id,
                                            const SenderId& sender, std::string_view what) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (find(client, id) != entries_.end()) return Begin::in_flight;
  Begin result = Begin::ok;
  if (entries_.size() >= capacity_) {
    // Only a lost event leaves a request here for ever (the RT thread's
    // event queue was full): the oldest goes, so that the table stays bounded.
    entries_.erase(entries_.begin());
    result = Begin::evicted;
  }
  entries_.push_back({std::string(client), id, sender, std::string(what)});
  return result;
}

std::string RequestTracker::in_flight_as(std::string_view client, std::uint64_t id) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto it = find(client, id);
  return it == entries_.end() ? std::string() : it->what;
}

bool RequestTracker::any_as(std::string_view what) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  for (const Entry& e : entries_) {
    if (e.what == what) return true;
  }
  return false;
}

std::optional<SenderId> RequestTracker::sender(std::string_view client, std::uint64_t id,
                                               bool final) {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto it = find(client, id);
  if (it == entries_.end()) return std::nullopt;
  const SenderId s = it->sender;
  if (final) entries_.erase(it);
  return s;
}

std::size_t RequestTracker::size() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return entries_.size();
}

}  // namespace handeye
