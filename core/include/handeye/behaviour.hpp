// What the host gives behaviours beyond the joints (paper A Fig. 3's
// loop): the newest percepts, the touch sensor, the learned networks, goals
// from remote clients, and a way to report events. Everything a behaviour
// calls on its BehaviourHost from update() is RT-safe: no allocation, lock,
// system call or exception.
//
// Goals and arbitration: the host hands a goal to the one active behaviour
// that accepts its kind. While a behaviour reports itself busy it owns the
// arm, and a goal for another behaviour is refused with the owner's name
// and phase. A reflex (stop_to_fixate) runs after the other behaviours in
// every cycle, so what it writes wins in the same cycle; while it reports
// itself engaged the others are suspended (not updated), and they are
// reseeded from the measured state when it lets go.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string_view>

#include "handeye/obstacles.hpp"

namespace handeye {

struct TouchState;
struct StereoModel;
struct PerceptSet;
struct SaccadeMap;
class LearnedMap;

enum class GoalKind : int {
  reach = 0,         ///< target: a point in the root frame
  reach_object = 1,  ///< the salient object in view
  babble = 2,        ///< count: movements
  explore = 3,
  confirm = 4,
  reject = 5,
  grasp = 6,
  release = 7,
  home = 8,
  stop = 9,   ///< cancels whatever runs (handled by the host)
  look = 10,  ///< target: fixate this point (root frame)
  track = 11, ///< fixate the largest salience and hold it; timeout_s 0: until stop
  move = 12,  ///< joint[], position[]: these joints to these positions, then hold them
  calibrate_saccades = 13,  ///< measure the saccade map on a still salient point
  workspace = 14,  ///< survey where the arm can reach (no motion)
};
inline constexpr int kGoalKinds = 15;

/// The reason Behaviour::cancel is given when a stop goal ends what runs
/// (a goal with no end of its own, such as track, ends normally by it).
inline constexpr const char* kStoppedReason = "stopped";

inline const char* goal_name(GoalKind k) noexcept {
  switch (k) {
    case GoalKind::reach: return "reach";
    case GoalKind::reach_object: return "reach the salient object";
    case GoalKind::babble: return "babble";
    case GoalKind::explore: return "explore";
    case GoalKind::confirm: return "confirm";
    case GoalKind::reject: return "reject";
    case GoalKind::grasp: return "grasp";
    case GoalKind::release: return "release";
    case GoalKind::home: return "home";
    case GoalKind::stop: return "stop";
    case GoalKind::look: return "look";
    case GoalKind::track: return "track";
    case GoalKind::move: return "move";
    case GoalKind::calibrate_saccades: return "calibrate saccades";
    case GoalKind::workspace: return "workspace";
  }
  return "?";
}

/// Who asked: copied from a goal into the events about it, so that the
/// answer reaches the client that asked.
struct GoalTicket {
  char client[49] = {};
  std::uint64_t request_id = 0;
};

struct Goal {
  static constexpr std::uint32_t kMaxJoints = 8;  ///< of one move goal
  GoalKind kind = GoalKind::stop;
  GoalTicket ticket;
  double target[3] = {0, 0, 0};  ///< m, root frame
  double tolerance = 0;          ///< m; 0: the behaviour's default
  double timeout_s = 0;          ///< s; 0: the behaviour's default
  std::uint32_t count = 0;
  /// move: joint_count joints (indices in the joint layout, each once) and
  /// their positions (rad, within the joint's limits: the host checked).
  std::uint32_t joint_count = 0;
  std::uint32_t joint[kMaxJoints] = {};
  double position[kMaxJoints] = {};
  /// babble: restart the movements' random generator at this seed (0: go
  /// on where it is), and store the sample at fixation alone (not the views
  /// of the hand before it).
  std::uint64_t seed = 0;
  bool fixations_only = false;
};

enum class EventKind : int {
  goal_accepted = 0,
  goal_rejected = 1,
  goal_done = 2,
  goal_failed = 3,
  progress = 4,  ///< a long goal's progress (value in [0, 1])
  obstacle = 5,  ///< position: where the hand touched what the eye did not see (with has_end, the segment to end: a stalled link's)
  touch = 6,     ///< position: the contact point, when the sensor knows it
  fault = 7,
  sample = 8,  ///< a babbling sample was stored (value: how many so far)
  stall = 9,   ///< an arm joint held short of its command (a link met something); position: the hand
};

/// One event, fixed-size: it crosses from the RT thread to the DDS bridge
/// through a lock-free queue.
struct Event {
  EventKind kind = EventKind::fault;
  GoalTicket ticket;  ///< empty client: not about a goal
  std::int64_t stamp_ns = 0;
  double position[3] = {0, 0, 0};  ///< m, root frame
  /// obstacle with has_end: the estimate is the segment position-end (a
  /// stalled link's), not a point.
  double end[3] = {0, 0, 0};
  bool has_end = false;
  double value = 0;
  char source[33] = {};  ///< the behaviour's name (set by the host)
  char text[256] = {};

  /// Copies `s` into text, cut to fit (RT-safe).
  void set_text(std::string_view s) noexcept {
    const std::size_t n = s.size() < sizeof text - 1 ? s.size() : sizeof text - 1;
    if (n > 0) std::memcpy(text, s.data(), n);  // an empty view's data() may be null
    text[n] = '\0';
  }
  /// Appends `s` to text, cut to fit (RT-safe).
  void add_text(std::string_view s) noexcept {
    const std::size_t used = std::strlen(text);
    const std::size_t room = sizeof text - 1 - used;
    const std::size_t n = s.size() < room ? s.size() : room;
    if (n > 0) std::memcpy(text + used, s.data(), n);
    text[used + n] = '\0';
  }
};

/// What a behaviour reports each cycle (for arbitration and the behaviour
/// status topic). `phase` points to a string literal.
struct BehaviourStatus {
  bool busy = false;  ///< owns the arm (a reflex: engaged)
  const char* phase = "idle";
  double progress = 0;  ///< [0, 1] of the current goal
};

/// The host side, given to Behaviour::attach(). Lifecycle calls are marked;
/// the rest are for update() on the RT thread.
class BehaviourHost {
 public:
  virtual ~BehaviourHost() = default;
  /// Lifecycle: the network (learner component) called `name`, or -1.
  virtual int find_network(std::string_view name) const = 0;
  /// Lifecycle: the stereo head's model, or null when there is no camera.
  virtual const StereoModel* stereo_model() const = 0;

  /// RT: the newest percepts (count 0 and sequence 0 before the first).
  virtual const PerceptSet& percepts() const noexcept = 0;
  /// RT: the touch sensor as of this cycle (no contact when there is none).
  virtual const TouchState& touch() const noexcept = 0;
  /// RT: the obstacle map's estimates as of this cycle (none by default).
  virtual const ObstacleSet& obstacles() const noexcept {
    static constexpr ObstacleSet kNone{};
    return kNone;
  }
  /// RT: the network's newest snapshot, valid for this cycle, or null while
  /// it has no model or its learner is not active.
  virtual const LearnedMap* map(int network) const noexcept = 0;
  /// RT: hands one training sample (the network's inputs and outputs) to
  /// its trainer, which stores it and learns from it. False when the network
  /// is not active or its queue is full.
  virtual bool submit(int network, std::span<const double> x,
                      std::span<const double> y) noexcept = 0;
  /// RT: reports an event (the host fills in the source and the time).
  /// False when the queue is full; the event is then counted as lost.
  virtual bool emit(Event& event) noexcept = 0;
  /// RT, for reflexes: makes every busy non-reflex behaviour give up its
  /// goal (Behaviour::cancel with `why`).
  virtual void cancel_others(const char* why) noexcept = 0;
  /// RT: opens or closes the gripper, when there is one.
  virtual void gripper(bool close) noexcept = 0;
  /// RT: whether the gripper says it is closed (false without one).
  virtual bool gripper_closed() const noexcept = 0;
  /// RT: hands a goal on to the behaviour that takes its kind (explore's
  /// confirm goes on as a reach). It is served at the start of the next
  /// cycle like a client's goal, with the same arbitration, and answered to
  /// goal.ticket. False when too many are waiting (the host keeps 4).
  virtual bool request(const Goal& goal) noexcept = 0;
  /// RT: hands the host a saccade map the behaviour learned, for the
  /// behaviours' eye: the host keeps it in its state directory and the eye
  /// uses it from then on instead of its innate map. False when the host
  /// keeps none (the default) or one is still waiting to be stored.
  virtual bool learned_saccades(const SaccadeMap& map) noexcept {
    (void)map;
    return false;
  }
  /// Lifecycle: the configured inputs and outputs of a network found by
  /// find_network(); false when the host does not know them. (ABI 7.1:
  /// appended, so that the slots before it stay where 7.0 has them.)
  virtual bool network_shape(int network, int& inputs, int& outputs) const {
    (void)network;
    (void)inputs;
    (void)outputs;
    return false;
  }
};

}  // namespace handeye
