// stop_to_fixate: paper A's Stop-to-Fixate (Fig. 12), a reflex. When the
// hand touches something while the arm moves, the arm is stopped in that
// cycle (every arm joint's target becomes where it is); the reverse network
// says where the hand is in visual space, and the gaze saccades to it, so
// that what the eye could not see comes into the central area. Then an
// obstacle event goes out (the contact point, root frame, when the sensor
// gives it; else the hand as the reverse network puts it; for a stall, the
// stalled link's segment, from the arm's description), and per
// after_contact: abort (what was running gives up its goal), resume (it
// goes on, reseeded from where the arm is), or wait (everything holds until
// a stop goal).
//
// A link has no touch sensor: the robot notices it from the joints alone.
// An arm joint commanded (within its limits) more than stall_rad away from
// where it is, that has not moved stall_rad / 3 for stall_s (and as many
// cycles: a late cycle gave it no time to move), is stalled: a
// link met something. The reflex takes a stall as it takes a touch (a stall
// event, then the same stop, saccade and obstacle event). Which link, the
// joints can tell only in part: J3 moves the forearm alone, so a stalled J3
// says the forearm (the hand would have been felt); J1 or J2 stalled with
// J3 not pushing says the upper arm or the forearm.
//
// As a reflex it runs after every other behaviour, so its targets win in
// the cycle of contact, and it suspends them while engaged.
//
// params:
//   reverse: NAME        (default reverse)
//   saccade_s: 0.3
//   after_contact: abort | resume | wait   (default abort)
//   moving_rad_s: 0.02   an arm joint faster than this is moving
//   hold_s: 0.3          fixation held after the saccade, before letting go
//   stall_rad: 0.03      a joint this far short of its command is pushing
//   stall_s: 0.15        pushing this long without moving stall_rad / 3: stalled
//   arm.{shoulder_height: 0.25, upper_arm: 0.20, forearm: 0.18,
//        link_radius: 0.012, hand_radius: 0.02}   m: where a stalled link is
#include <algorithm>
#include <array>
#include <cmath>

#include "coordination.hpp"
#include "handeye/plugin.hpp"

namespace handeye::coordination {
namespace {

enum class Phase { watching, fixating, holding, waiting };
enum class After { abort, resume, wait };

// Each phase's name, in the enum's order (its status says it).
constexpr std::array<const char*, 4> kPhaseNames{"watching", "fixating", "holding", "waiting"};
const char* phase_name(Phase p) { return coordination::phase_name(p, kPhaseNames); }

class StopToFixate final : public Behaviour {
 public:
  Result on_configure(Params& p) override {
    reverse_name_ = p.string("reverse", "reverse");
    saccade_s_ = p.number("saccade_s", 0.3, 0.02, 10);
    moving_ = p.number("moving_rad_s", 0.02, 0, 100);
    hold_s_ = p.number("hold_s", 0.3, 0, 60);
    stall_rad_ = p.number("stall_rad", 0.03, 0.001, 1);
    stall_ns_ = static_cast<std::int64_t>(p.number("stall_s", 0.15, 0.01, 10) * 1e9);
    arm_ = arm_of(p);
    const std::string after = p.string("after_contact", "abort");
    if (after == "abort")
      after_ = After::abort;
    else if (after == "resume")
      after_ = After::resume;
    else if (after == "wait")
      after_ = After::wait;
    else
      p.fail("after_contact", "'" + after + "' is not abort, resume or wait");
    return p.finish();
  }
  Result bind(const JointLayout& layout) override { return joints_.bind(layout); }
  Result attach(BehaviourHost& host) override {
    host_ = &host;
    if (Result r = reverse_network_of(host, reverse_name_, reverse_); !r) return r;
    if (Result r = stereo_model_of(host, model_); !r) return r;
    return Result::success();
  }
  bool reflex() const noexcept override { return true; }
  BehaviourStatus status() const noexcept override {
    return {phase_ != Phase::watching, phase_name(phase_), phase_ == Phase::watching ? 0.0 : 0.5};
  }
  void cancel(const char* why) noexcept override {
    (void)why;
    phase_ = Phase::watching;  // a stop goal ends the wait
  }
  void reseed(std::span<const JointState>) noexcept override {}

  ReturnType update(const CycleContext& ctx, std::span<const JointState> state,
                    std::span<double> target) noexcept override {
    const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
    const TouchState& touch = host_->touch();
    if (!touch.contact) armed_ = true;
    const unsigned stalled = watch_stall(ctx, state, target);
    switch (phase_) {
      case Phase::watching: {
        if (stalled != 0 && !touch.contact) {
          engage_stall(ctx, state, stalled);
          break;
        }
        if (!touch.contact || !armed_) break;
        bool moving = false;
        for (std::size_t j : joints_.arm) {
          if (std::abs(state[j].velocity) > moving_ || std::abs(target[j] - state[j].position) > 0.01)
            moving = true;
        }
        if (!moving) break;
        engage(ctx, state, touch);
        break;
      }
      case Phase::fixating:
        if (joints_.step_head(head_motion_, dt, target)) {
          phase_ = Phase::holding;
          phase_start_ns_ = ctx.now_ns;
        }
        break;
      case Phase::holding:
        if (static_cast<double>(ctx.now_ns - phase_start_ns_) * 1e-9 >= hold_s_) {
          // Where it is, when known (the sensor's point, or the hand by the
          // reverse network): the obstacle map takes it. Unknown (no
          // model), the fault event has said so and there is no obstacle
          // to tell of.
          Event e;
          e.kind = obstacle_known_ ? EventKind::obstacle : EventKind::fault;
          for (int i = 0; i < 3; ++i) {
            e.position[i] = obstacle_[i];
            e.end[i] = obstacle_end_[i];
          }
          e.has_end = stall_;  // a stalled link's segment
          e.value = static_cast<double>(contact_ns_);
          if (!obstacle_known_)
            e.set_text("stop_to_fixate: the arm met something where nothing is known (no reverse model): not in the obstacle map");
          else
            e.set_text(stall_ ? "obstacle: the arm stalled on what the eye did not see (along the link); fixated at the hand"
                              : "obstacle: the hand touched what the eye did not see; fixated at the hand");
          (void)host_->emit(e);
          if (after_ == After::abort) {
            host_->cancel_others(stall_ ? "stopped: the arm stalled on an obstacle (stop_to_fixate)"
                                        : "stopped: the hand touched an obstacle (stop_to_fixate)");
            phase_ = Phase::watching;
          } else if (after_ == After::resume) {
            phase_ = Phase::watching;
          } else {
            phase_ = Phase::waiting;
          }
        }
        break;
      case Phase::waiting: break;
    }
    if (phase_ != Phase::watching) {
      joints_.set_arm(target, hold_);
    }
    return ReturnType::ok;
  }

 private:
  /// The reflex: the arm stops this cycle, the gaze goes to the hand. Its
  /// first event: `first` (a stall) or else a touch event.
  void engage(const CycleContext& ctx, std::span<const JointState> state, const TouchState& touch,
              Event* first = nullptr) noexcept {
    armed_ = false;
    contact_ns_ = ctx.now_ns;
    obstacle_known_ = false;
    joints_.arm_now(state, hold_);  // stop here, this cycle
    const double pan = state[joints_.pan].position, tilt = state[joints_.tilt].position;
    Event t;
    t.kind = EventKind::touch;
    if (touch.point_known) {
      for (int i = 0; i < 3; ++i) t.position[i] = touch.point[i];
    }
    t.set_text("touch: the arm stopped");
    Event& out = first != nullptr ? *first : t;
    // Where the hand is, in visual space, by the reverse network.
    Eigen::Vector3d hand_gaze;
    double to_pan = pan, to_tilt = tilt;
    const bool predicted = predict_hand(host_->map(reverse_), model_, hold_, pan, tilt, hand_gaze);
    const Eigen::Vector3d hand_root =
        predicted ? to_root(model_, pan, tilt, hand_gaze) : Eigen::Vector3d::Zero();
    if (first != nullptr) {
      for (int i = 0; i < 3; ++i) out.position[i] = hand_root(i);
    }
    (void)host_->emit(out);
    if (predicted) {
      for (int i = 0; i < 3; ++i) obstacle_[i] = hand_root(i);
      obstacle_known_ = true;
      double p = pan, q = tilt;
      if (fixation(model_, hand_root, pan, tilt, p, q)) {
        to_pan = p;
        to_tilt = q;
      }
    } else {
      Event f;
      f.kind = EventKind::fault;
      f.set_text("stop_to_fixate: the reverse network has no model: the gaze cannot find the hand");
      (void)host_->emit(f);
    }
    if (touch.point_known) {
      for (int i = 0; i < 3; ++i) obstacle_[i] = touch.point[i];
      obstacle_known_ = true;
    }
    stall_ = false;
    joints_.move_head(head_motion_, state, to_pan, to_tilt, saccade_s_);  // clamped to the limits
    phase_ = Phase::fixating;
  }

  /// Each arm joint's push (bit i: arm joint i stalled this cycle). While
  /// engaged, the windows restart: a stall is looked for once the arm
  /// moves again.
  unsigned watch_stall(const CycleContext& ctx, std::span<const JointState> state,
                       std::span<const double> target) noexcept {
    unsigned stalled = 0;
    for (int i = 0; i < kArm; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const std::size_t j = joints_.arm[k];
      const double commanded = std::clamp(target[j], joints_.arm_min[k], joints_.arm_max[k]);
      const double at = state[j].position;
      Push& p = push_[k];
      const bool pushing = phase_ == Phase::watching && std::abs(commanded - at) > stall_rad_;
      if (!pushing || !p.on || std::abs(at - p.from) >= stall_rad_ / 3) {
        p.on = pushing;
        p.since_ns = ctx.now_ns;
        p.cycles = 0;
        p.from = at;
        p.gap = commanded - at;
        continue;
      }
      p.gap = commanded - at;
      // stall_s, and as many cycles: a late cycle (the clock jumped) has
      // not given the joint its time to move.
      ++p.cycles;
      if (ctx.now_ns - p.since_ns >= stall_ns_ &&
          static_cast<std::int64_t>(p.cycles) * std::max<std::int64_t>(1, ctx.period_ns) >= stall_ns_)
        stalled |= 1u << i;
    }
    return stalled;
  }

  void engage_stall(const CycleContext& ctx, std::span<const JointState> state,
                    unsigned stalled) noexcept {
    Event s;
    s.kind = EventKind::stall;
    const bool forearm = (stalled & (1u << (kArm - 1))) != 0;
    s.set_text(forearm ? "stall: the forearm (the distal joint held)"
                       : "stall: the upper arm or the forearm (a proximal joint held)");
    for (int i = 0; i < kArm; ++i) {
      if ((stalled & (1u << i)) == 0) continue;
      s.add_text("; J");
      append_number(s, i + 1, 0);
      s.add_text(" ");
      append_number(s, push_[static_cast<std::size_t>(i)].gap, 3);
      s.add_text(" rad short");
    }
    TouchState none;
    engage(ctx, state, none, &s);
    stall_ = true;
    // The obstacle: the stalled link's outer two thirds at the stall (its
    // inner third turns about the shoulder or the elbow and meets little),
    // moved by the link's radius the way it was pushing (a joint stalled
    // `gap` short of its command).
    double to[kArm];
    for (int i = 0; i < kArm; ++i) to[i] = hold_[i] + push_[static_cast<std::size_t>(i)].gap * (((stalled >> i) & 1u) != 0 ? 1.0 : 0.0);
    const ArmPoints at = arm_points(arm_, hold_[0], hold_[1], hold_[2]);
    const ArmPoints go = arm_points(arm_, to[0], to[1], to[2]);
    const Eigen::Vector3d& base = forearm ? at.elbow : at.shoulder;
    const Eigen::Vector3d& tip = forearm ? at.hand : at.elbow;
    const Eigen::Vector3d& tip_go = forearm ? go.hand : go.elbow;
    const Eigen::Vector3d push = tip_go - tip;
    const Eigen::Vector3d shift =
        push.norm() > 1e-9 ? Eigen::Vector3d(push.normalized() * arm_.link_radius) : Eigen::Vector3d::Zero();
    const Eigen::Vector3d from = base + (tip - base) / 3.0 + shift, end = tip + shift;
    for (int i = 0; i < 3; ++i) {
      obstacle_[i] = from(i);
      obstacle_end_[i] = end(i);
    }
    obstacle_known_ = true;
    for (Push& p : push_) p.on = false;
  }

  std::string reverse_name_;
  double saccade_s_ = 0.3, moving_ = 0.02, hold_s_ = 0.3, stall_rad_ = 0.03;
  std::int64_t stall_ns_ = 150'000'000;
  // An arm joint's push: since when it has been short of its command
  // without moving, from where, and by how much now.
  struct Push {
    bool on = false;
    std::int64_t since_ns = 0;
    std::uint32_t cycles = 0;
    double from = 0, gap = 0;
  };
  std::array<Push, kArm> push_{};
  bool stall_ = false;  // the engagement is a stall's
  bool obstacle_known_ = false;  // where it is
  After after_ = After::abort;
  ArmHead joints_;
  BehaviourHost* host_ = nullptr;
  StereoModel model_;
  int reverse_ = -1;
  Phase phase_ = Phase::watching;
  bool armed_ = true;
  double hold_[kArm] = {0, 0, 0};
  double obstacle_[3] = {0, 0, 0};
  double obstacle_end_[3] = {0, 0, 0};  // with stall_: the stalled link's segment from obstacle_
  ArmModel arm_;
  std::int64_t contact_ns_ = 0, phase_start_ns_ = 0;
  MinJerk head_motion_;
};

}  // namespace
}  // namespace handeye::coordination

HANDEYE_PLUGIN(behaviour, handeye::coordination::StopToFixate, "stop_to_fixate", "0.1.0")
