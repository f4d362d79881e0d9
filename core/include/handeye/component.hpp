// The interfaces a plugin implements.
//
// Lifecycle (every kind): unconfigured -> on_configure -> inactive ->
// on_activate -> active -> on_deactivate -> inactive -> on_cleanup ->
// unconfigured; finalized at shutdown; error after a failed RT call or a
// callback that timed out. Lifecycle callbacks run on a host worker thread,
// never on the RT thread, one at a time per component, under a timeout; they
// may allocate and block. They must not throw (the host catches anything that
// escapes and treats it as an error, but a plugin should return a Result).
//
// RT-path calls (Hardware::read/write, Behaviour::reseed/update) run on the RT
// thread only while the component is active: they must not allocate, lock,
// make system calls or throw. Everything they touch is prepared in
// on_configure/on_activate.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "handeye/behaviour.hpp"
#include "handeye/learner.hpp"
#include "handeye/params.hpp"
#include "handeye/percepts.hpp"
#include "handeye/result.hpp"

namespace handeye {

/// What one RT cycle tells the components it calls.
struct CycleContext {
  std::int64_t now_ns = 0;     ///< CLOCK_MONOTONIC at the start of this cycle
  std::int64_t period_ns = 0;  ///< period of the calling task (base period x every)
  std::uint64_t cycle = 0;     ///< executive cycle counter, from 0
};

/// What a joint moves, so behaviours find the arm and the head whatever the
/// device calls its joints.
enum class JointRole : int { arm = 0, head_pan = 1, head_tilt = 2, other = 3 };

/// A joint a hardware component provides. SI: radians (or metres for a
/// prismatic joint) and per second.
struct JointInfo {
  std::string name;
  double min_position = 0.0;
  double max_position = 0.0;
  double max_velocity = 0.0;  ///< > 0; the safety limiter holds targets to it
  JointRole role = JointRole::other;
};

/// Measured state of one joint, SI.
struct JointState {
  double position = 0.0;
  double velocity = 0.0;
};

/// The host's joint table: every hardware component's joints, in
/// configuration order. Built before activation; fixed while active.
class JointLayout {
 public:
  explicit JointLayout(std::vector<JointInfo> joints) : joints_(std::move(joints)) {}
  std::span<const JointInfo> joints() const noexcept { return joints_; }
  std::size_t size() const noexcept { return joints_.size(); }
  std::optional<std::size_t> index_of(std::string_view name) const noexcept {
    for (std::size_t i = 0; i < joints_.size(); ++i) {
      if (joints_[i].name == name) return i;
    }
    return std::nullopt;
  }

 private:
  std::vector<JointInfo> joints_;
};

class Hardware;
class Behaviour;
class TouchSensor;
class Gripper;
class StereoCamera;
struct StereoModel;
struct StereoFrame;
struct SaccadeMap;
class Vision;
class Learner;

/// Base of every plugin component. Typed access goes through the as_*()
/// accessors rather than dynamic_cast, which is unreliable across shared
/// objects loaded with RTLD_LOCAL.
class Component {
 public:
  virtual ~Component() = default;
  Component() = default;
  Component(const Component&) = delete;
  Component& operator=(const Component&) = delete;

  /// Reads parameters and prepares every buffer the RT path will use.
  /// Call params.finish() last so that unknown keys are reported.
  virtual Result on_configure(Params& params) = 0;
  /// Checks parameters as on_configure would, without touching any device
  /// (`handeyed --check-config`); reports through `params` and returns
  /// params.finish(). The default checks nothing and says so (success).
  virtual Result check_params(Params& params) {
    (void)params;
    return Result::success();
  }
  virtual Result on_activate() { return Result::success(); }
  virtual Result on_deactivate() { return Result::success(); }
  virtual Result on_cleanup() { return Result::success(); }

  virtual Hardware* as_hardware() noexcept { return nullptr; }
  virtual Behaviour* as_behaviour() noexcept { return nullptr; }
  virtual Vision* as_vision() noexcept { return nullptr; }
  virtual Learner* as_learner() noexcept { return nullptr; }
};

/// A device (or the simulator) that provides joints. Device units stay inside
/// the component: read() and write() speak SI.
class Hardware : public Component {
 public:
  Hardware* as_hardware() noexcept final { return this; }

  /// The joints it provides; valid from on_configure until on_cleanup.
  /// Lifecycle thread.
  virtual std::span<const JointInfo> joints() const noexcept = 0;

  /// RT thread: fills `state` (one entry per joint, in joints() order).
  virtual ReturnType read(const CycleContext& ctx, std::span<JointState> state) noexcept = 0;

  /// RT thread: sends position targets (one per joint), already held to the
  /// joint limits and velocity limits by the host's safety limiter.
  virtual ReturnType write(const CycleContext& ctx, std::span<const double> target) noexcept = 0;

  /// The other devices this component provides, or nullptr (see devices.hpp).
  /// Any thread, RT-safe: each returns a pointer fixed by on_configure and
  /// valid until on_cleanup (the host asks on its lifecycle thread and on
  /// the RT thread); what may be done with a device is said per function
  /// there (touch and gripper: RT thread; camera frames: vision thread).
  virtual TouchSensor* touch_sensor() noexcept { return nullptr; }
  virtual Gripper* gripper() noexcept { return nullptr; }
  virtual StereoCamera* stereo_camera() noexcept { return nullptr; }

  /// Lifecycle thread, after read() or write() returned error (the RT path
  /// no longer calls it): what went wrong, in words, naming the device
  /// ("/dev/ttyUSB0: no answer to 3 position queries"); empty if it does
  /// not say. The host logs it, puts it in the event and the status.
  virtual std::string fault() const { return {}; }
  /// Lifecycle thread: seconds after an error before the host tries to
  /// recover it by itself (doubling on each failure, up to 8x); 0: only on
  /// SIGHUP or a command.
  virtual double reconnect_after_s() const noexcept { return 0; }
  /// What a device driver counts, for the executive statistics.
  struct Counters {
    std::uint64_t clamps = 0;       ///< targets outside the device's range, never sent
    std::uint64_t exchanges = 0;    ///< device cycles completed
    std::uint64_t timeouts = 0;     ///< replies that did not come in time
    std::uint64_t bad_replies = 0;  ///< malformed or short replies
  };
  /// Any thread (relaxed counters): zero for a component that counts nothing.
  virtual Counters counters() const noexcept { return {}; }
};

/// Decides joint targets from the measured state each cycle it runs.
class Behaviour : public Component {
 public:
  Behaviour* as_behaviour() noexcept final { return this; }

  /// Lifecycle thread, after on_configure: resolve the joints it uses.
  virtual Result bind(const JointLayout& layout) = 0;

  /// RT thread, first cycle after every activation, before update(): the
  /// measured state, so that internal commands start where the joints are
  /// (no jump on re-activation).
  virtual void reseed(std::span<const JointState> measured) noexcept = 0;

  /// RT thread: write targets for the joints it owns; others are left alone
  /// (they hold their previous target).
  virtual ReturnType update(const CycleContext& ctx, std::span<const JointState> state,
                            std::span<double> target) noexcept = 0;

  // Goals and the host's services (behaviour.hpp). The defaults suit a
  // behaviour that takes no goals, like hold.

  /// Lifecycle thread, after bind(): the host's services, valid until
  /// on_cleanup. Resolve networks here.
  virtual Result attach(BehaviourHost& host) {
    (void)host;
    return Result::success();
  }
  /// Lifecycle thread: whether it carries out goals of this kind.
  virtual bool accepts(GoalKind kind) const noexcept {
    (void)kind;
    return false;
  }
  /// RT thread: a goal of a kind it accepts. Returns null when it takes the
  /// goal (and later emits goal_done or goal_failed with its ticket), else
  /// why not (a string literal); the host answers either way.
  virtual const char* on_goal(const Goal& goal) noexcept {
    (void)goal;
    return "not supported";
  }
  /// RT thread: give up the current goal (stop, e-stop, a reflex that
  /// aborts): emit goal_failed with `why` for it and go idle.
  virtual void cancel(const char* why) noexcept { (void)why; }
  /// RT thread: busy, phase and progress now.
  virtual BehaviourStatus status() const noexcept { return {}; }
  /// Lifecycle thread: a reflex runs after every other behaviour and
  /// suspends them while it is busy (engaged).
  virtual bool reflex() const noexcept { return false; }
};

/// A perception component (paper A's eye): the host runs it on its own
/// vision thread at the camera's rate, hands it each frame, and publishes
/// what it finds to the RT thread (Latest<PerceptSet>, channel.hpp).
class Vision : public Component {
 public:
  Vision* as_vision() noexcept final { return this; }
  /// Lifecycle thread, after on_configure: the camera whose frames it will
  /// get. Size every buffer here.
  virtual Result bind_camera(const StereoModel& model) = 0;
  /// Vision thread, while active: one frame to percepts. Must not throw and
  /// should not allocate after the first frame.
  virtual void process(const StereoFrame& frame, PerceptSet& out) noexcept = 0;
  /// Lifecycle thread, after bind_camera and while process() is not
  /// running: use `map` (a saccade map the robot learned, handeye/saccades.hpp)
  /// instead of the innate one. The default has no saccade map and says so.
  virtual Result use_saccade_map(const SaccadeMap& map) {
    (void)map;
    return Result::failure("has no saccade map");
  }
  /// Vision thread, after process() on the same frame, only while someone
  /// watches (the camera topic has a reader): the frame's left image with
  /// what process() saw drawn on it, encoded as JPEG of `quality` (1-100)
  /// into `jpeg` (its size the image's), and its size in px. False when it
  /// draws nothing (the default). May allocate; must not throw.
  virtual bool draw(const StereoFrame& frame, const PerceptSet& percepts, int quality,
                    std::vector<std::uint8_t>& jpeg, int& width, int& height) noexcept {
    (void)frame;
    (void)percepts;
    (void)quality;
    (void)jpeg;
    (void)width;
    (void)height;
    return false;
  }
};

/// A learning component: one map (paper A's forward or reverse network),
/// trained off the RT thread. Thread contract in learner.hpp: every member
/// below runs on the one trainer thread (or the lifecycle thread while the
/// trainer is stopped); what other threads read are snapshots.
class Learner : public Component {
 public:
  Learner* as_learner() noexcept final { return this; }
  /// Starts an empty model of this shape with the parameters read in
  /// on_configure. `range` is the training data's per-column range when it
  /// is known (offline training), else null; a parameter that needs it and
  /// does not get it is an error that names the parameter.
  virtual Result reset(const MapShape& shape, const DataRange* range) = 0;
  /// The shape of the current model (empty before reset/load).
  virtual MapShape shape() const = 0;
  /// One training sample (shape().n_in(), shape().n_out() values). A sample with a NaN
  /// or infinity is refused and changes nothing.
  virtual Result update(std::span<const double> x, std::span<const double> y) = 0;
  /// An immutable copy of the model as it is now (null before reset/load).
  virtual std::shared_ptr<const LearnedMap> snapshot() const = 0;
  virtual LearnerStats stats() const = 0;
  /// The parameters in use, one `key: value` per line (for `handeye-learn
  /// info` and status reports).
  virtual std::string describe() const = 0;
  /// Writes the model so that a crash never leaves a torn file (temp file,
  /// fsync, rename). On failure the file on disk is unchanged.
  virtual Result save(const std::string& path) const = 0;
  /// Replaces the model by the one in `path`, parameters and dimensions
  /// included. On failure (missing, truncated, corrupt or foreign file) the
  /// error names the file and what is wrong, and the old model stays.
  virtual Result load(const std::string& path) = 0;
};

}  // namespace handeye
