// The RT control path: hardware read -> behaviours -> safety limiter ->
// hardware write, as executive tasks.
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
// Thread contract: build(), enable(), disable(), take_faults() and quiesce()
// on the manager thread; the tasks on the RT thread; estop() from any thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "executive.hpp"
#include "expected.hpp"
#include "handeye/channel.hpp"
#include "handeye/component.hpp"
#include "lifecycle.hpp"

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

class ControlLoop {
 public:
  /// Builds the joint layout from the configured hardware components and
  /// the slots for hardware and behaviours, in configuration order.
  /// Dependencies: a component's depends_on names; a behaviour with none
  /// given depends on every hardware component.
  static Expected<std::unique_ptr<ControlLoop>> build(
      const std::vector<ManagedComponent*>& hardware,
      const std::vector<ManagedComponent*>& behaviours);

  /// Joint table of the hardware given to build(); behaviours bind to it.
  const JointLayout& layout() const noexcept { return *layout_; }

  /// Registers the RT tasks with the executive (read, each behaviour at its
  /// `every`, write).
  void attach(Executive& executive);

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

  /// Counts of targets the safety limiter changed (position, velocity).
  std::uint64_t position_clamps() const noexcept { return position_clamps_.load(); }
  std::uint64_t velocity_clamps() const noexcept { return velocity_clamps_.load(); }

 private:
  struct Slot {
    ManagedComponent* mc = nullptr;
    Hardware* hw = nullptr;
    Behaviour* beh = nullptr;
    std::size_t first = 0, count = 0;  // joints (hardware)
    std::uint32_t every = 1;
    std::vector<std::size_t> dependents;  // direct
    std::atomic<bool> enabled{false};
    std::atomic<int> fault{0};  // FaultReason, set by RT, cleared by take_faults
    std::atomic<std::size_t> cause{0};
    bool seeded = false;  // RT-private: enabled and re-seeded
  };

  class ReadTask;
  class BehaviourTask;
  class WriteTask;

  ControlLoop() = default;
  void read(const CycleContext& ctx) noexcept;
  void update(std::size_t slot, const CycleContext& ctx) noexcept;
  void write(const CycleContext& ctx) noexcept;
  void rt_disable(std::size_t slot, FaultReason reason) noexcept;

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
  JointSnapshot snapshot_;  // RT scratch
  Latest<JointSnapshot> joints_;
  std::atomic<std::uint64_t> position_clamps_{0}, velocity_clamps_{0};
};

}  // namespace handeye
