// explore: thesis B's first state (3.2), for `explore`, `confirm` and
// `reject` goals. The head scans the table by turning left and right
// (minimum-jerk sweeps between the ends of scan_pan at scan_tilt). A
// salience that is not the hand pauses the scan. The innate saccade brings
// it into the central area, where the stereo pair gives its 3-D position
// (it is seen in both images). Explore then asks for confirmation: a
// progress event on the explore goal with the object's position.
//   confirm: the explore goal is done, and the confirm goal is handed on as
//     a reach to the object (to reach_offset_m from it; the reach behaviour
//     fixates, then reaches). The confirm's client gets the reach's replies.
//   reject: the object is remembered and never stopped at again, and the
//     scan goes on.
// The hand is the salience nearest to where the reverse network puts it
// (without a model every salience is a candidate). The explore goal fails
// when `sweeps` sweeps find nothing, or when no answer comes within
// confirm_timeout_s.
//
// params:
//   reverse: NAME          the network that says where the hand is (reverse)
//   scan_pan: [lo, hi]     rad (default: 80% of the head's pan range)
//   scan_tilt: T           rad (default: the head's tilt when the goal starts)
//   sweep_s: 4.0           one sweep from one end to the other
//   sweeps: 3
//   saccade_s: 0.3, settle_s: 0.1
//   hand_radius_px: 80, hand_radius_m: 0.04
//                          the hand: the salience nearest to its prediction,
//                          within these (coordination.hpp's find_hand)
//   reach_offset_m: [0, -0.05, 0.08]
//                          the handed-on reach goes this far from the object
//                          (root frame): thesis B's pre-grasp waypoint,
//                          beside and above it, which keeps the hand off the
//                          object and the table, and the two apart in the image
//   reject_radius_px: 40   a salience this near a rejected object is that object
//   confirm_timeout_s: 60
//   reach_tolerance_m: 0   the handed-on reach's tolerance (0: reach's own)
#include <array>
#include <cmath>

#include "coordination.hpp"
#include "handeye/plugin.hpp"

namespace handeye::coordination {
namespace {

enum class Phase { idle, starting, scanning, saccading, settling, asking };

// Each phase's name, in the enum's order (its status says it).
constexpr std::array<const char*, 6> kPhaseNames{
    "idle", "to the scan's start", "scanning", "saccade to a candidate", "looking",
    "waiting for confirm or reject"};
const char* phase_name(Phase p) { return coordination::phase_name(p, kPhaseNames); }

class Explore final : public Behaviour {
 public:
  static constexpr int kRejected = 16;

  Result on_configure(Params& p) override {
    reverse_name_ = p.string("reverse", "reverse");
    scan_given_ = p.has("scan_pan");
    const auto range = p.numbers("scan_pan", {0, 0}, -10, 10);
    if (scan_given_ && (range.size() != 2 || !(range[0] < range[1])))
      p.fail("scan_pan", "needs [lo, hi] with lo < hi");
    if (range.size() == 2) {
      scan_lo_ = range[0];
      scan_hi_ = range[1];
    }
    tilt_given_ = p.has("scan_tilt");
    scan_tilt_ = p.number("scan_tilt", 0, -10, 10);
    sweep_s_ = p.number("sweep_s", 4.0, 0.1, 600);
    sweeps_ = static_cast<int>(p.integer("sweeps", 3, 1, 1000));
    saccade_s_ = p.number("saccade_s", 0.3, 0.02, 10);
    settle_s_ = p.number("settle_s", 0.1, 0, 10);
    hand_radius_px_ = p.number("hand_radius_px", 80, 1, 10000);
    hand_radius_m_ = p.number("hand_radius_m", 0.04, 1e-3, 1);
    const auto offset = p.numbers("reach_offset_m", {0, -0.05, 0.08}, -1, 1);
    if (offset.size() != 3) p.fail("reach_offset_m", "needs [x, y, z]");
    for (std::size_t i = 0; i < 3 && i < offset.size(); ++i) reach_offset_[i] = offset[i];
    reject_radius_px_ = p.number("reject_radius_px", 40, 1, 10000);
    confirm_timeout_s_ = p.number("confirm_timeout_s", 60, 0.1, 86400);
    reach_tolerance_ = p.number("reach_tolerance_m", 0, 0, 1);
    return p.finish();
  }
  Result bind(const JointLayout& layout) override {
    if (Result r = joints_.bind(layout); !r) return r;
    if (!scan_given_) {
      const double mid = 0.5 * (joints_.pan_min + joints_.pan_max);
      const double half = 0.4 * (joints_.pan_max - joints_.pan_min);
      scan_lo_ = mid - half;
      scan_hi_ = mid + half;
    }
    if (scan_lo_ < joints_.pan_min || scan_hi_ > joints_.pan_max)
      return Result::failure("scan_pan is beyond the head's pan range");
    return Result::success();
  }
  Result attach(BehaviourHost& host) override {
    host_ = &host;
    reverse_ = -1;
    if (!reverse_name_.empty()) {
      if (Result r = reverse_network_of(host, reverse_name_, reverse_); !r) return r;
    }
    return stereo_model_of(host, model_);
  }
  bool accepts(GoalKind k) const noexcept override {
    return k == GoalKind::explore || k == GoalKind::confirm || k == GoalKind::reject;
  }

  const char* on_goal(const Goal& g) noexcept override {
    switch (g.kind) {
      case GoalKind::explore:
        if (phase_ != Phase::idle) return "already exploring";
        ticket_ = g.ticket;
        timeout_goal_ = g.timeout_s;
        rejected_count_ = 0;
        sweep_ = 0;
        looks_ = 0;
        goal_start_ns_ = -1;
        phase_ = Phase::starting;
        start_ = true;
        return nullptr;
      case GoalKind::confirm: {
        if (phase_ != Phase::asking) return "nothing to confirm (explore has found no object)";
        Goal reach;
        reach.kind = GoalKind::reach;
        reach.ticket = g.ticket;
        for (int i = 0; i < 3; ++i) reach.target[i] = object_(i) + reach_offset_[static_cast<std::size_t>(i)];
        reach.tolerance = g.tolerance > 0 ? g.tolerance : reach_tolerance_;
        reach.timeout_s = g.timeout_s;
        if (!host_->request(reach)) return "too many goals waiting; try again";
        finish(EventKind::goal_done, "confirmed; the object is handed to reach");
        return nullptr;
      }
      case GoalKind::reject:
        if (phase_ != Phase::asking) return "nothing to reject (explore has found no object)";
        if (rejected_count_ < kRejected) rejected_[static_cast<std::size_t>(rejected_count_++)] = object_;
        reject_ticket_ = g.ticket;
        reject_pending_ = true;  // answered from update(), after the host's accepted
        resume_scan();
        return nullptr;
      default: return "not an explore goal";
    }
  }
  void cancel(const char* why) noexcept override {
    if (phase_ == Phase::idle) return;
    finish(EventKind::goal_failed, why);
  }
  BehaviourStatus status() const noexcept override {
    return {phase_ != Phase::idle, phase_name(phase_), progress_};
  }
  void reseed(std::span<const JointState>) noexcept override {
    if (phase_ != Phase::idle && phase_ != Phase::asking) resume_scan();
  }

  ReturnType update(const CycleContext& ctx, std::span<const JointState> state,
                    std::span<double> target) noexcept override {
    now_ = ctx.now_ns;
    if (reject_pending_) {
      reject_pending_ = false;
      emit(*host_, EventKind::goal_done, reject_ticket_, "reject: the object is ignored; scanning on");
    }
    if (phase_ == Phase::idle) return ReturnType::ok;
    if (goal_start_ns_ < 0) {
      goal_start_ns_ = now_;
      if (!tilt_given_) scan_tilt_ = state[joints_.tilt].position;
    }
    if (timeout_goal_ > 0 && seconds(now_ - goal_start_ns_) > timeout_goal_) {
      finish(EventKind::goal_failed, "timed out");
      return ReturnType::ok;
    }
    const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
    switch (phase_) {
      case Phase::starting:
        if (start_) {
          const double to = closer_end(state[joints_.pan].position);
          joints_.move_head(motion_, state, to, scan_tilt_, saccade_s_ + 0.25 * sweep_s_);
          start_ = false;
        }
        if (joints_.step_head(motion_, dt, target)) {
          // Sweep to the other end.
          const double to = target[joints_.pan] < 0.5 * (scan_lo_ + scan_hi_) ? scan_hi_ : scan_lo_;
          joints_.move_head(motion_, state, to, scan_tilt_, sweep_s_);
          enter(Phase::scanning);
        }
        break;
      case Phase::scanning: {
        const bool arrived = joints_.step_head(motion_, dt, target);
        progress_ = (sweep_ + motion_.progress()) / sweeps_;
        if (look_for_object(state)) break;
        if (arrived) {
          if (++sweep_ >= sweeps_) {
            finish(EventKind::goal_failed, "nothing found in the sweeps");
            break;
          }
          const double to = target[joints_.pan] < 0.5 * (scan_lo_ + scan_hi_) ? scan_hi_ : scan_lo_;
          joints_.move_head(motion_, state, to, scan_tilt_, sweep_s_);
          enter(Phase::scanning);
        }
        break;
      }
      case Phase::saccading:
        if (joints_.step_head(motion_, dt, target)) enter(Phase::settling);
        break;
      case Phase::settling:
        if (seconds(now_ - phase_start_ns_) < settle_s_) break;
        look_for_object(state);
        break;
      case Phase::asking:
        if (seconds(now_ - phase_start_ns_) > confirm_timeout_s_)
          finish(EventKind::goal_failed, "no confirm or reject came");
        break;
      case Phase::idle: break;
    }
    return ReturnType::ok;
  }

 private:
  static double seconds(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-9; }
  void enter(Phase p) noexcept {
    phase_ = p;
    phase_start_ns_ = now_;
  }
  double closer_end(double pan) const noexcept {
    return std::abs(pan - scan_lo_) <= std::abs(pan - scan_hi_) ? scan_lo_ : scan_hi_;
  }
  void resume_scan() noexcept {
    looks_ = 0;
    start_ = true;
    phase_ = Phase::starting;
  }

  /// Which percept is the hand (where the reverse network puts it), or -1.
  int hand_in(const PerceptSet& seen, std::span<const JointState> state) const noexcept {
    if (reverse_ < 0) return -1;
    double arm[kArm] = {0, 0, 0};
    joints_.arm_now(state, arm);
    Eigen::Vector3d g;
    if (!predict_hand(host_->map(reverse_), model_, arm, seen.head_pan, seen.head_tilt, g)) return -1;
    return find_hand(seen, model_, g, hand_radius_px_, hand_radius_m_);
  }
  /// Whether percept `s` is an object rejected before (its projection).
  bool is_rejected(const PerceptSet& seen, const Percept& s) const noexcept {
    for (int i = 0; i < rejected_count_; ++i) {
      const Eigen::Vector3d g =
          to_gaze(model_, seen.head_pan, seen.head_tilt, rejected_[static_cast<std::size_t>(i)]);
      double u = 0, v = 0;
      if (project(model_.intrinsics, g, u, v) && std::hypot(s.u - u, s.v - v) <= reject_radius_px_)
        return true;
    }
    return false;
  }

  /// Looks at the newest frame for a candidate: true when it stopped the
  /// scan for one (a saccade to it, or the question).
  bool look_for_object(std::span<const JointState> state) noexcept {
    const PerceptSet& seen = host_->percepts();
    if (seen.sequence == 0 || seen.stamp_ns <= phase_start_ns_ || seen.sequence == last_sequence_)
      return false;
    last_sequence_ = seen.sequence;
    const Percept* found = nullptr;
    const int hand = hand_in(seen, state);
    for (int i = 0; i < seen.count && i < PerceptSet::kMax; ++i) {
      const Percept& s = seen.items[static_cast<std::size_t>(i)];
      if (i == hand || is_rejected(seen, s)) continue;
      found = &s;
      break;
    }
    if (found == nullptr) {
      if (phase_ == Phase::settling) resume_scan();  // it went out of view
      return false;
    }
    if (found->area == RetinaArea::central && found->has_position) {
      // Seen in both images: its 3-D position, and the question.
      object_ = Eigen::Vector3d(found->position_root[0], found->position_root[1],
                                found->position_root[2]);
      Event e = goal_event(EventKind::progress, ticket_, GoalKind::explore, "an object at (",
                           object_.data());
      e.value = progress_;
      for (int i = 0; i < 3; ++i) {
        append_number(e, object_(i), 3);
        e.add_text(i < 2 ? ", " : ") m; confirm or reject");
      }
      (void)host_->emit(e);
      motion_.stop();
      enter(Phase::asking);
      return true;
    }
    if (++looks_ > 3) {
      // It never comes into the central area: scan on. Without a 3-D
      // position it cannot be remembered, so a later sweep may stop at it
      // again (until the goal's timeout).
      resume_scan();
      return true;
    }
    // The saccade is from the head the frame was seen with (it may have
    // moved on since, while scanning).
    joints_.move_head(motion_, state, seen.head_pan + found->saccade_pan,
                      seen.head_tilt + found->saccade_tilt, saccade_s_);
    enter(Phase::saccading);
    return true;
  }

  void finish(EventKind kind, const char* why) noexcept {
    Event e = goal_event(kind, ticket_, GoalKind::explore, why, object_.data());
    (void)host_->emit(e);
    phase_ = Phase::idle;
    progress_ = 0;
    motion_.stop();
  }

  std::string reverse_name_;
  bool scan_given_ = false, tilt_given_ = false;
  double scan_lo_ = 0, scan_hi_ = 0, scan_tilt_ = 0, sweep_s_ = 4, saccade_s_ = 0.3,
         settle_s_ = 0.1, hand_radius_px_ = 80, hand_radius_m_ = 0.04, reject_radius_px_ = 40, confirm_timeout_s_ = 60,
         reach_tolerance_ = 0;
  int sweeps_ = 3;
  std::array<double, 3> reach_offset_{0, -0.05, 0.08};
  ArmHead joints_;
  BehaviourHost* host_ = nullptr;
  StereoModel model_;
  int reverse_ = -1;
  Phase phase_ = Phase::idle;
  GoalTicket ticket_, reject_ticket_;
  bool reject_pending_ = false, start_ = false;
  double timeout_goal_ = 0, progress_ = 0;
  int sweep_ = 0, looks_ = 0, rejected_count_ = 0;
  std::array<Eigen::Vector3d, kRejected> rejected_{};
  Eigen::Vector3d object_ = Eigen::Vector3d::Zero();
  std::uint64_t last_sequence_ = 0;
  std::int64_t now_ = 0, phase_start_ns_ = 0, goal_start_ns_ = -1;
  MinJerk motion_;
};

}  // namespace
}  // namespace handeye::coordination

HANDEYE_PLUGIN(behaviour, handeye::coordination::Explore, "explore", "0.1.0")
