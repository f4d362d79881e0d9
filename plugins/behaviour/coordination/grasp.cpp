// grasp: thesis B's third state, a pre-programmed hand sequence (3.3: "a
// hardcoded sequence of joint movements"), for `grasp` and `release` goals.
//   grasp: open the gripper (open_s), approach (the arm joints move by
//     `approach` from where they are, minimum-jerk in move_s), close and
//     wait until the gripper says it is closed (at most close_timeout_s),
//     then lift (the joints move on by `lift`). Done when lifted; failed
//     when the gripper does not close.
//   release: open the gripper, wait open_s, done.
// The offsets are joint-space, relative to the commanded pose the goal
// starts from: after a reach, the hand is at the object.
//
// params:
//   approach: [dj1, dj2, dj3]   rad (default [0, 0, 0]: the reach ends at the object)
//   lift: [dj1, dj2, dj3]       rad (default [0, 0.2, 0]: J2 raises the upper arm)
//   move_s: 1.0, open_s: 0.5, close_timeout_s: 2.0
#include <array>
#include <cmath>

#include "coordination.hpp"
#include "handeye/plugin.hpp"

namespace handeye::coordination {
namespace {

enum class Phase { idle, opening, approaching, closing, lifting, releasing };

// Each phase's name, in the enum's order (its status says it).
constexpr std::array<const char*, 6> kPhaseNames{
    "idle", "opening", "approaching", "closing", "lifting", "releasing"};
const char* phase_name(Phase p) { return coordination::phase_name(p, kPhaseNames); }

class Grasp final : public Behaviour {
 public:
  Result on_configure(Params& p) override {
    const auto approach = p.numbers("approach", {0, 0, 0}, -3, 3);
    const auto lift = p.numbers("lift", {0, 0.2, 0}, -3, 3);
    if (approach.size() != 3) p.fail("approach", "needs [dj1, dj2, dj3]");
    if (lift.size() != 3) p.fail("lift", "needs [dj1, dj2, dj3]");
    for (std::size_t i = 0; i < 3; ++i) {
      if (i < approach.size()) approach_[i] = approach[i];
      if (i < lift.size()) lift_[i] = lift[i];
    }
    move_s_ = p.number("move_s", 1.0, 0.05, 60);
    open_s_ = p.number("open_s", 0.5, 0, 60);
    close_timeout_s_ = p.number("close_timeout_s", 2.0, 0.01, 60);
    return p.finish();
  }
  Result bind(const JointLayout& layout) override { return joints_.bind(layout); }
  Result attach(BehaviourHost& host) override {
    host_ = &host;
    return Result::success();
  }
  bool accepts(GoalKind k) const noexcept override {
    return k == GoalKind::grasp || k == GoalKind::release;
  }
  const char* on_goal(const Goal& g) noexcept override {
    if (phase_ != Phase::idle) return "already grasping or releasing";
    kind_ = g.kind;
    ticket_ = g.ticket;
    start_ = true;
    phase_ = g.kind == GoalKind::grasp ? Phase::opening : Phase::releasing;
    phase_start_ns_ = -1;
    return nullptr;
  }
  void cancel(const char* why) noexcept override {
    if (phase_ == Phase::idle) return;
    finish(EventKind::goal_failed, why);
  }
  BehaviourStatus status() const noexcept override {
    return {phase_ != Phase::idle, phase_name(phase_), progress_};
  }
  void reseed(std::span<const JointState>) noexcept override {
    // Resumed after a reflex: the moves start again from where the arm is.
    if (phase_ == Phase::approaching || phase_ == Phase::lifting) start_ = true;
  }

  ReturnType update(const CycleContext& ctx, std::span<const JointState>,
                    std::span<double> target) noexcept override {
    if (phase_ == Phase::idle) return ReturnType::ok;
    now_ = ctx.now_ns;
    if (phase_start_ns_ < 0) phase_start_ns_ = now_;
    const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
    const double in_phase = static_cast<double>(now_ - phase_start_ns_) * 1e-9;
    switch (phase_) {
      case Phase::opening:
      case Phase::releasing:
        if (start_) {
          host_->gripper(false);
          start_ = false;
        }
        progress_ = phase_ == Phase::opening ? 0.1 : std::min(1.0, in_phase / std::max(open_s_, 1e-3));
        if (in_phase >= open_s_) {
          if (phase_ == Phase::releasing) {
            finish(EventKind::goal_done, "released");
          } else {
            // The offsets are from the commanded pose (the targets persist),
            // so that nothing jumps by the servos' own error.
            for (int i = 0; i < kArm; ++i) from_[i] = target[joints_.arm[static_cast<std::size_t>(i)]];
            enter(Phase::approaching);
          }
        }
        break;
      case Phase::approaching:
      case Phase::lifting: {
        if (start_) {
          double from[kArm] = {0, 0, 0}, to[kArm] = {0, 0, 0};
          for (int i = 0; i < kArm; ++i) from[i] = target[joints_.arm[static_cast<std::size_t>(i)]];
          const double* by = phase_ == Phase::approaching ? approach_.data() : lift_.data();
          for (int i = 0; i < kArm; ++i) to[i] = from_[i] + by[i];
          joints_.clamp_arm(to);
          motion_.start(from, to, kArm, move_s_);
          start_ = false;
        }
        double q[kArm] = {0, 0, 0};
        const bool arrived = motion_.step(dt, q);
        joints_.set_arm(target, q);
        progress_ = phase_ == Phase::approaching ? 0.1 + 0.3 * motion_.progress()
                                                 : 0.6 + 0.4 * motion_.progress();
        if (arrived) {
          if (phase_ == Phase::lifting) {
            finish(EventKind::goal_done, "grasped and lifted");
          } else {
            for (int i = 0; i < kArm; ++i) from_[i] = q[i];
            enter(Phase::closing);
          }
        }
        break;
      }
      case Phase::closing:
        if (start_) {
          host_->gripper(true);
          start_ = false;
        }
        progress_ = 0.4 + 0.2 * std::min(1.0, in_phase / close_timeout_s_);
        if (host_->gripper_closed()) {
          enter(Phase::lifting);
        } else if (in_phase > close_timeout_s_) {
          finish(EventKind::goal_failed, "the gripper did not close in time");
        }
        break;
      case Phase::idle: break;
    }
    return ReturnType::ok;
  }

 private:
  void enter(Phase p) noexcept {
    phase_ = p;
    phase_start_ns_ = now_;
    start_ = true;
  }
  void finish(EventKind kind, const char* why) noexcept {
    Event e = goal_event(kind, ticket_, kind_, why);
    (void)host_->emit(e);
    phase_ = Phase::idle;
    progress_ = 0;
    motion_.stop();
  }

  std::array<double, kArm> approach_{}, lift_{};
  double move_s_ = 1, open_s_ = 0.5, close_timeout_s_ = 2;
  ArmHead joints_;
  BehaviourHost* host_ = nullptr;
  Phase phase_ = Phase::idle;
  GoalKind kind_ = GoalKind::grasp;
  GoalTicket ticket_;
  bool start_ = false;
  double progress_ = 0;
  double from_[kArm] = {0, 0, 0};  // the pose the current offset is from
  std::int64_t now_ = 0, phase_start_ns_ = -1;
  MinJerk motion_;
};

}  // namespace
}  // namespace handeye::coordination

HANDEYE_PLUGIN(behaviour, handeye::coordination::Grasp, "grasp", "0.1.0")
