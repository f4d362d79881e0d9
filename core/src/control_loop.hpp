// The RT control path as executive tasks, in this order every cycle:
//   hardware_read  the hardware's measured joints and touch, the newest
//                  percepts and network snapshots;
//   goals          goal arbitration: the e-stop's edge, then each queued goal
//                  to the one behaviour that takes it (or an answer why not),
//                  and which reflex is engaged;
//   behaviours     each at its `every`, a reflex last;
//   limiter_write  the safety limiter (limiter.hpp, a pure function) and the
//                  hardware write, then the joint states for readers.
// Each behaviour gets its own host handle (host()): what it emits carries its
// name, whoever's call is running.
//
// Components take part in the RT path only while their `enabled` flag is set:
// the manager sets it after on_activate succeeded and clears it (then waits
// for the loop to pass, see quiesce()) before on_deactivate. On the first
// cycle after a component is enabled, targets are re-seeded from the measured
// state, so nothing jumps on (re)activation. When an RT call returns error or
// deactivate, the loop disables that component and, in the same cycle, every
// component that depends on it; the manager picks the fault up with
// take_faults() and runs the lifecycle side off the RT thread.
//
// Goals: each accepted goal gets exactly one final answer, whatever the
// behaviour does (open_goals.hpp): the loop answers for a behaviour that
// goes idle, or leaves the RT path, with goals it has not answered. A goal
// for the arm while another behaviour owns it is refused, naming the owner.
//
// Thread contract: build(), enable(), disable(), take_faults() and quiesce()
// on the manager thread; the tasks on the RT thread; estop() from any thread;
// push_goal() from any thread (serialised); push_cancel() from one thread
// (the DDS bridge's).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "executive.hpp"
#include "expected.hpp"
#include "handeye/behaviour.hpp"
#include "handeye/channel.hpp"
#include "handeye/component.hpp"
#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"
#include "handeye/saccades.hpp"
#include "head_history.hpp"
#include "lifecycle.hpp"
#include "open_goals.hpp"

#include <mutex>

namespace handeye {

enum class FaultReason : int { none = 0, failed = 1, requested_deactivate = 2, dependency = 3 };

struct Fault {
  std::size_t slot;
  FaultReason reason;
  std::size_t cause;  ///< for dependency: the slot whose fault disabled this one
};

/// The measured and commanded joints of one cycle, for readers off the RT
/// thread.
struct JointSnapshot {
  static constexpr std::size_t kMax = 16;
  std::uint64_t cycle = 0;
  std::int64_t stamp_ns = 0;
  std::uint32_t count = 0;
  double position[kMax] = {}, velocity[kMax] = {}, command[kMax] = {};
  bool estopped = false;
};

class Trainer;

/// The behaviours as the RT thread saw them, for readers off it (the
/// behaviour status topic, the bridge's checks).
struct BehaviourReport {
  static constexpr std::size_t kMax = 16;
  struct Entry {
    char name[33] = {};
    char phase[24] = {};
    bool enabled = false, busy = false, reflex = false, suspended = false;
    double progress = 0;
  };
  std::uint64_t cycle = 0;
  std::uint32_t count = 0;
  Entry entries[kMax];
};

/// Goals a behaviour cannot carry out without the eye: the salient object,
/// babbling (it learns from the hand it sees), explore and confirm, track.
bool needs_vision(GoalKind kind) noexcept;

class ControlLoop final {
 public:
  ~ControlLoop();
  ControlLoop(const ControlLoop&) = delete;
  ControlLoop& operator=(const ControlLoop&) = delete;

  /// Builds the joint layout from the configured hardware components and
  /// the slots for hardware and behaviours, in configuration order.
  /// Dependencies: a component's depends_on names; a behaviour with none
  /// given depends on every hardware component.
  /// `networks`: the learner components (name and configured shape), which
  /// behaviours find with find_network() and network_shape() (their
  /// trainers come and go with set_network()).
  struct NetworkSpec {
    std::string name;
    int inputs = -1, outputs = -1;  ///< -1: not known
  };
  static Expected<std::unique_ptr<ControlLoop>> build(
      const std::vector<ManagedComponent*>& hardware,
      const std::vector<ManagedComponent*>& behaviours,
      const std::vector<NetworkSpec>& networks = {});

  /// Joint table of the hardware given to build(); behaviours bind to it.
  const JointLayout& layout() const noexcept { return *layout_; }

  /// Registers the RT tasks with the executive (hardware_read, goals, each
  /// behaviour at its `every`, limiter_write).
  void attach(Executive& executive);

  /// The host handle of a behaviour slot, which its component is given
  /// (ManagedComponent::set_host): the behaviour's calls, and the events it
  /// emits carry its name. Demands that `slot` is a behaviour's.
  BehaviourHost& host(std::size_t slot) noexcept;

  std::size_t slot_count() const noexcept { return slots_.size(); }
  std::optional<std::size_t> slot_of(const std::string& component_name) const;
  ManagedComponent& slot_component(std::size_t slot) const { return *slots_[slot]->mc; }
  /// Refreshes the slot's component pointers (after a plugin reload).
  /// @pre the slot is disabled.
  Result rebind(std::size_t slot);

  void enable(std::size_t slot) noexcept;
  void disable(std::size_t slot) noexcept;
  bool enabled(std::size_t slot) const noexcept {
    return slots_[slot]->enabled.load(std::memory_order_acquire);
  }
  /// Slots the RT side disabled since the last call, with why.
  std::vector<Fault> take_faults();
  /// Waits until the RT thread has finished every cycle that may still be
  /// using a component disabled before the call. Returns false on timeout.
  bool quiesce(const Executive& executive, std::chrono::milliseconds timeout) const;
  /// The slots that depend on `slot`, directly or not.
  std::vector<std::size_t> dependents_of(std::size_t slot) const;

  /// Emergency stop: every joint holds its last target until released.
  void estop(bool on) noexcept { estop_.store(on, std::memory_order_release); }
  bool estopped() const noexcept { return estop_.load(std::memory_order_acquire); }

  /// The newest joint states, written every cycle; one reader.
  Latest<JointSnapshot>& joint_states() noexcept { return joints_; }
  /// The head's readings of the last cycles (the joints with roles
  /// head_pan and head_tilt), or null when the layout has no head: a camera
  /// on a fixed mount.
  const HeadHistory* head_history() const noexcept { return head_ ? head_.get() : nullptr; }

  // What the behaviours' hosts serve (behaviour.hpp). Manager thread: the
  // sources.
  /// The trainer of network `name` while it runs, or null before it goes.
  /// Call quiesce() after setting null and before destroying the trainer.
  void set_network(const std::string& name, Trainer* trainer) noexcept;
  /// The percepts the RT thread reads (one reader: this loop), or null.
  /// Call quiesce() after setting null and before the source goes.
  void set_percepts(Latest<PerceptSet>* source) noexcept {
    percepts_source_.store(source, std::memory_order_release);
  }
  /// Manager thread: the stereo model behaviours read at attach (on a
  /// lifecycle worker), or null.
  void set_stereo_model(const StereoModel* model) noexcept {
    stereo_model_.store(model, std::memory_order_release);
  }
  /// The eye the behaviours see is blind (its camera failed; `why` says
  /// how), or sees again (null). While it is blind, goals that need vision
  /// (needs_vision) are refused, and the busy behaviour whose goal needs it
  /// gives the goal up, both with "the eye is blind: why".
  void set_blind(const char* why) noexcept;

  /// One producer thread at a time (callers are serialised by a mutex):
  /// queues a goal for the RT thread, which hands it to the behaviour that
  /// takes it and answers with an event. False when the queue is full.
  bool push_goal(const Goal& goal) noexcept;
  /// The goal producer: whether push_goal has room now.
  bool goal_room() noexcept {
    const std::lock_guard<std::mutex> lock(goal_push_mutex_);
    return goals_.room_approx() > 0;
  }
  /// One producer (the DDS bridge's thread): ends the goal with this ticket,
  /// wherever it runs or waits, as failed with `why` (the goal of a client
  /// that has left the domain). A ticket no goal has is ignored. False when
  /// the queue is full.
  struct Cancel {
    GoalTicket ticket;
    char why[96] = {};
  };
  bool push_cancel(const Cancel& cancel) noexcept { return cancels_.try_push(cancel); }
  /// One consumer thread: the next event from the RT thread.
  bool pop_event(Event& event) noexcept { return events_.try_pop(event); }
  /// One producer (the manager thread): the obstacle map's estimates, for
  /// the behaviours from the next cycle on.
  void set_obstacles(const ObstacleSet& set) noexcept { obstacles_in_.write(set); }
  std::uint64_t events_lost() const noexcept { return events_lost_.load(); }
  /// Any thread: whether an active behaviour takes goals of this kind
  /// (stop: always).
  bool handles(GoalKind kind) const noexcept;
  /// The percepts the behaviours saw, passed on when new; one reader.
  Latest<PerceptSet>& percepts_out() noexcept { return percepts_out_; }
  /// The behaviours' state, written every 10 cycles; one reader.
  Latest<BehaviourReport>& behaviour_report() noexcept { return report_; }
  /// Saccade maps a behaviour learned (BehaviourHost::learned_saccades),
  /// the newest; one reader (the manager, which stores it).
  Latest<SaccadeMap>& learned_saccades() noexcept { return saccades_out_; }

  /// Counts of targets the safety limiter changed (position, velocity).
  std::uint64_t position_clamps() const noexcept { return position_clamps_.load(); }
  std::uint64_t velocity_clamps() const noexcept { return velocity_clamps_.load(); }

 private:
  class SlotHost;
  struct Slot {
    ManagedComponent* mc = nullptr;
    std::unique_ptr<SlotHost> host;  // behaviours
    Hardware* hw = nullptr;
    Behaviour* beh = nullptr;
    std::size_t first = 0, count = 0;  // joints (hardware)
    std::uint32_t every = 1;
    std::vector<std::size_t> dependents;  // direct
    std::atomic<bool> enabled{false};
    std::atomic<int> fault{0};  // FaultReason, set by RT, cleared by take_faults
    std::atomic<std::size_t> cause{0};
    bool seeded = false;  // RT-private: enabled and re-seeded
    bool live = false;    // RT-private: a behaviour updated since it was enabled
    bool reflex = false;  // runs last; suspends the others while busy
    GoalKind goal = GoalKind::stop;  // RT-private: the kind of the goal it last took
    OpenGoals open;                  // RT-private: accepted, not finally answered
    std::atomic<std::uint32_t> accepts{0};  // GoalKind bits, set at enable()
    BehaviourStatus status;                 // RT-private, this cycle's
  };
  struct NetworkPort {
    std::string name;
    int inputs = -1, outputs = -1;
    std::atomic<Trainer*> trainer{nullptr};
    const LearnedMap* current = nullptr;  // RT-private, this cycle's
  };

  class ReadTask;
  class GoalTask;
  class BehaviourTask;
  class WriteTask;

  ControlLoop() = default;
  void read(const CycleContext& ctx) noexcept;
  void arbitrate(const CycleContext& ctx) noexcept;
  void update(std::size_t slot, const CycleContext& ctx) noexcept;
  void write(const CycleContext& ctx) noexcept;
  void rt_disable(std::size_t slot, FaultReason reason) noexcept;
  /// Ends the goal of a behaviour leaving the RT path (cancel(why)) and
  /// clears its status (RT thread).
  void end_goal(std::size_t slot, const char* why) noexcept;
  void serve(const Goal& g, bool estop) noexcept;
  /// Ends the goal with `c.ticket` (RT thread, from the cancel queue).
  void cancel_ticket(const Cancel& c) noexcept;
  /// Answers, failed, the goals the slot's behaviour left open when it is
  /// idle, or `leaving` the RT path: with `why` (the reason it was
  /// cancelled with), else saying it gave no answer. RT thread.
  void settle(std::size_t slot, const char* why = nullptr, bool leaving = false) noexcept;
  void cancel_all(const char* why) noexcept;
  /// The loop's own answer to a goal, from `source` (a behaviour's name, or
  /// the loop's when no behaviour decided).
  void answer(std::string_view source, const Goal& goal, EventKind kind, std::string_view text,
              std::string_view more = {}, std::string_view more2 = {},
              std::string_view more3 = {}) noexcept;
  /// Stamps `event` from `source` and queues it for the bridge (RT thread).
  bool push_event(std::string_view source, Event& event) noexcept;
  // The host services, for SlotHost.
  int find_network(std::string_view name) const;
  bool network_shape(int network, int& inputs, int& outputs) const;
  const LearnedMap* map(int network) const noexcept;
  bool submit(int network, std::span<const double> x, std::span<const double> y) noexcept;
  void gripper(bool close) noexcept;
  bool gripper_closed() const noexcept;
  bool request(const Goal& goal) noexcept;
  /// Whether a goal with this ticket waits to be served (handed on).
  bool handed_on(const GoalTicket& ticket) const noexcept;
  void cancel_others(const char* why) noexcept;
  void report(const CycleContext& ctx) noexcept;
  /// Whether an enabled reflex is busy (RT thread).
  bool reflex_engaged() const noexcept;

  std::unique_ptr<JointLayout> layout_;
  std::vector<std::unique_ptr<Slot>> slots_;
  std::vector<std::size_t> hardware_slots_, behaviour_slots_;
  std::vector<std::unique_ptr<RtTask>> tasks_;
  std::vector<std::size_t> cascade_;  // RT scratch for rt_disable, sized at build

  // Joint buffers, sized at build.
  std::vector<JointState> state_;
  std::vector<double> target_;   // what behaviours ask for
  std::vector<double> command_;  // what the limiter lets through
  std::vector<double> min_, max_, max_velocity_;

  std::atomic<bool> estop_{false};
  // Blindness: the manager writes the reason while blind_ is false, then
  // sets it (release); the RT thread reads it after seeing blind_ (acquire).
  std::atomic<bool> blind_{false};
  std::atomic<int> blind_buffer_{0};
  char blind_why_[2][160] = {};
  bool blind_seen_ = false;  // RT
  const char* blind_why() const noexcept { return blind_why_[blind_buffer_.load(std::memory_order_relaxed)]; }
  std::unique_ptr<HeadHistory> head_;  // with head_pan_ and head_tilt_, the joints' indices
  std::size_t head_pan_ = 0, head_tilt_ = 0;
  JointSnapshot snapshot_;  // RT scratch
  Latest<JointSnapshot> joints_;
  std::atomic<std::uint64_t> position_clamps_{0}, velocity_clamps_{0};

  // Host services.
  std::vector<std::unique_ptr<NetworkPort>> networks_;
  std::atomic<Latest<PerceptSet>*> percepts_source_{nullptr};
  std::atomic<const StereoModel*> stereo_model_{nullptr};
  PerceptSet percepts_;
  TouchState touch_;
  Latest<ObstacleSet> obstacles_in_;
  ObstacleSet obstacles_;
  std::int64_t last_now_ns_ = 0;  // RT: the cycle's time, for events
  bool reflex_engaged_ = false, estop_seen_ = false;
  std::mutex goal_push_mutex_;
  SpscQueue<Goal, 64> goals_;
  SpscQueue<Cancel, 16> cancels_;
  static constexpr int kRequests = 4;  // goals behaviours hand on (RT-private)
  std::array<Goal, kRequests> requests_{};
  int request_count_ = 0;
  GoalTicket last_final_;  // RT: the newest final event's ticket
  SpscQueue<Event, 512> events_;
  std::atomic<std::uint64_t> events_lost_{0};
  BehaviourReport report_scratch_;
  Latest<BehaviourReport> report_;
  Latest<PerceptSet> percepts_out_;
  Latest<SaccadeMap> saccades_out_;
};

}  // namespace handeye
