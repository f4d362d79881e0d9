// babble: paper A's motor babbling (Fig. 5), for `babble N` goals.
//   1. move the arm to random joint targets within its limits
//      (minimum-jerk, move_s) and find the salience once it has settled;
//   2. ask the reverse network where the hand should be and compare
//      (eq. 8, on the first view where the image's edge does not cut the
//      salience): xi = |S_t - S^_t|, in metres of gaze space. Below
//      xi_threshold_m the salience is the hand as the robot knows it, and
//      it is ignored (self-recognition);
//   3. otherwise saccade to it (the eye's innate saccade map, up to
//      max_saccades times) until it is in the central area;
//   4. read its 3-D position from the central area;
//   5. store the sample: forward (x y z pan tilt -> j1 j2 j3, gaze space)
//      and reverse (j1 j2 j3 -> x y z, visual space: the eye's frame with
//      the head at home, coordination.hpp), which their trainers keep on
//      disk and learn from at once (online, beyond the paper's offline
//      training).
//      After saccades, more samples pair each head the hand was seen from
//      on the way (before the first saccade and after each one that did not
//      bring it in) with the same point carried back through the head's
//      motion: samples taken only at fixation put every hand at the image
//      centre, and the reverse network would never learn where a hand
//      off-centre is (which eq. 8 and Stop-to-Fixate ask of it). A goal
//      with fixations_only stores the sample at fixation alone, as paper
//      A does.
// Repeat for N movements. The paper's threshold is 20 in its visual units,
// millimetres of depth-camera space; here gaze space is in metres, so
// 0.020 m.
//
// Where the salience is outside the central area, eq. 8 is taken in the
// image: the pixel distance between the salience and the projection of
// S^_t, scaled to metres at S^_t's depth.
//
// params:
//   forward: NAME, reverse: NAME   the networks (default forward, reverse)
//   move_s: 1.0         duration of each arm movement
//   saccade_s: 0.3      duration of each saccade
//   settle_s: 0.2       wait after a movement before looking
//   xi_threshold_m: 0.02
//   max_saccades: 4
//   margin: 0.1         fraction of each joint's range kept clear of its limits
//   head_home: [pan, tilt]   where the head looks when the hand is lost (rad)
//   seed: 1             the movements' generator (a goal's seed, when not 0,
//                       restarts it there)
#include <array>
#include <cmath>
#include <vector>

#include "coordination.hpp"
#include "handeye/plugin.hpp"

namespace handeye::coordination {
namespace {

enum class Phase { idle, moving, settling, looking, saccading, homing };

// Each phase's name, in the enum's order (its status says it).
constexpr std::array<const char*, 6> kPhaseNames{
    "idle", "moving", "settling", "looking", "saccading", "finding the hand"};
const char* phase_name(Phase p) { return coordination::phase_name(p, kPhaseNames); }

class Babble final : public Behaviour {
 public:
  Result on_configure(Params& p) override {
    forward_name_ = p.string("forward", "forward");
    reverse_name_ = p.string("reverse", "reverse");
    move_s_ = p.number("move_s", 1.0, 0.05, 60);
    saccade_s_ = p.number("saccade_s", 0.3, 0.02, 10);
    settle_s_ = p.number("settle_s", 0.2, 0, 10);
    xi_ = p.number("xi_threshold_m", 0.02, 0, 10);
    max_saccades_ = static_cast<int>(p.integer("max_saccades", 4, 1, 20));
    margin_ = p.number("margin", 0.1, 0, 0.45);
    const auto home = p.numbers("head_home", {0.0, 0.0}, -10, 10);
    if (home.size() != 2) p.fail("head_home", "needs [pan, tilt]");
    if (home.size() == 2) head_home_ = {home[0], home[1]};
    seed_ = static_cast<std::uint64_t>(p.integer("seed", 1, 0));
    return p.finish();
  }
  Result bind(const JointLayout& layout) override { return joints_.bind(layout); }
  Result attach(BehaviourHost& host) override {
    host_ = &host;
    if (Result r = network_of(host, "forward", forward_name_, forward_); !r) return r;
    if (Result r = reverse_network_of(host, reverse_name_, reverse_); !r) return r;
    if (Result r = stereo_model_of(host, model_); !r) return r;
    rng_ = Rng(seed_);
    return Result::success();
  }
  bool accepts(GoalKind k) const noexcept override { return k == GoalKind::babble; }

  const char* on_goal(const Goal& g) noexcept override {
    if (phase_ != Phase::idle) return "already babbling";
    if (g.count == 0) return "no movements asked for";
    ticket_ = g.ticket;
    total_ = g.count;
    fixations_only_ = g.fixations_only;
    if (g.seed != 0) rng_ = Rng(g.seed);
    timeout_ns_ = g.timeout_s > 0 ? static_cast<std::int64_t>(g.timeout_s * 1e9) : 0;
    started_ns_ = -1;  // set at the first update (the executive's clock)
    done_ = stored_ = fixations_ = seen_ = recognised_ = 0;
    out_of_view_ = unfixated_ = beyond_head_ = 0;
    next_movement_ = true;
    phase_ = Phase::moving;
    return nullptr;
  }
  void cancel(const char* why) noexcept override {
    if (phase_ == Phase::idle) return;
    finish(EventKind::goal_failed, why);
  }
  BehaviourStatus status() const noexcept override {
    return {phase_ != Phase::idle, phase_name(phase_),
            total_ > 0 ? static_cast<double>(done_) / static_cast<double>(total_) : 0.0};
  }
  void reseed(std::span<const JointState> measured) noexcept override {
    // After a reflex let go (or a reactivation): this movement is given up
    // and the next one starts from where the arm is.
    (void)measured;
    if (phase_ != Phase::idle) {
      phase_ = Phase::moving;
      next_movement_ = true;
      arm_motion_.stop();
      head_motion_.stop();
    }
  }

  ReturnType update(const CycleContext& ctx, std::span<const JointState> state,
                    std::span<double> target) noexcept override {
    const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
    now_ = ctx.now_ns;
    if (phase_ == Phase::idle) return ReturnType::ok;
    if (started_ns_ < 0) started_ns_ = now_;
    if (timeout_ns_ > 0 && now_ - started_ns_ > timeout_ns_) {
      // The goal's timeout_s: what was stored so far stays stored.
      finish(EventKind::goal_failed, "timed out");
      return ReturnType::ok;
    }
    const PerceptSet& seen = host_->percepts();
    switch (phase_) {
      case Phase::moving: {
        if (next_movement_) {
          if (done_ >= total_) {
            finish(EventKind::goal_done, "babbling done");
            return ReturnType::ok;
          }
          double from[kArm] = {0, 0, 0}, to[kArm] = {0, 0, 0};
          for (int i = 0; i < kArm; ++i) {
            const auto k = static_cast<std::size_t>(i);
            from[i] = state[joints_.arm[k]].position;
            const double lo = joints_.arm_min[k], hi = joints_.arm_max[k];
            const double m = margin_ * (hi - lo);
            to[i] = rng_.uniform(lo + m, hi - m);
          }
          arm_motion_.start(from, to, kArm, move_s_);
          next_movement_ = false;
        }
        double q[kArm] = {0, 0, 0};
        const bool arrived = arm_motion_.step(dt, q);
        joints_.set_arm(target, q);
        if (arrived) enter(Phase::settling);
        break;
      }
      case Phase::settling:
        if (elapsed() >= settle_s_) {
          saccades_ = views_ = 0;
          homed_ = judged_ = false;
          enter(Phase::looking);
        }
        break;
      case Phase::looking:
        // A frame captured after the arm and head stopped.
        if (seen.sequence == 0 || seen.stamp_ns <= phase_start_ns_) break;
        look(seen, state, target);
        break;
      case Phase::saccading:
      case Phase::homing:
        if (joints_.step_head(head_motion_, dt, target)) enter(Phase::looking);
        break;
      case Phase::idle: break;
    }
    return ReturnType::ok;
  }

 private:
  void enter(Phase p) noexcept {
    phase_ = p;
    phase_start_ns_ = now_;
  }
  double elapsed() const noexcept { return static_cast<double>(now_ - phase_start_ns_) * 1e-9; }

  void move_head(std::span<const JointState> state, double pan, double tilt, Phase p) noexcept {
    joints_.move_head(head_motion_, state, pan, tilt, saccade_s_);
    enter(p);
  }

  void next() noexcept {
    ++done_;
    Event e;
    e.kind = EventKind::progress;
    e.ticket = ticket_;
    e.value = static_cast<double>(done_) / static_cast<double>(total_);
    e.set_text("");
    add_count(e, "babble: ", done_);
    add_count(e, "/", total_);
    add_count(e, " movements, ", stored_);
    add_count(e, " samples, ", recognised_);
    e.add_text(" recognised as the hand");
    if (last_xi_ < 1e9) {
      // This movement's eq. 8: how far the salience was from where the
      // reverse network put the hand.
      e.add_text(" (xi ");
      append_number(e, last_xi_ * 1e3, 1);
      e.add_text(" mm ");
      e.add_text(xi_in_);
      e.add_text(")");
    }
    (void)host_->emit(e);
    last_xi_ = 1e9;
    next_movement_ = true;
    enter(Phase::moving);
  }

  void look(const PerceptSet& seen, std::span<const JointState> state,
            std::span<double> target) noexcept {
    (void)target;
    const double pan = seen.head_pan, tilt = seen.head_tilt;
    if (seen.count == 0) {
      // Step 1 found nothing: the hand is out of view. Look from the home
      // pose once; else give this movement up.
      if (!homed_) {
        homed_ = true;
        move_head(state, head_home_[0], head_home_[1], Phase::homing);
      } else {
        ++out_of_view_;
        next();
      }
      return;
    }
    double arm[kArm] = {0, 0, 0};
    joints_.arm_now(state, arm);
    const Percept& s = seen.items[0];
    // Step 2, once per movement, on the first view that shows the salience
    // whole: is it the hand? One the image's edge cuts has no position to
    // compare (its image position is off by up to its size): it is judged
    // after the saccade towards it.
    if (!judged_ && !(s.clipped && !s.has_position && saccades_ < max_saccades_)) {
      judged_ = true;
      ++seen_;
      Eigen::Vector3d predicted;
      if (predict_hand(host_->map(reverse_), model_, arm, pan, tilt, predicted)) {
        double xi = 1e9;
        if (s.has_position) {
          xi = (Eigen::Vector3d(s.position[0], s.position[1], s.position[2]) - predicted).norm();
          xi_in_ = "in 3-D";
        } else if (double u = 0, v = 0; project(model_.intrinsics, predicted, u, v)) {
          xi = std::hypot(u - s.u, v - s.v) * predicted.z() / model_.intrinsics.fx;
          xi_in_ = "in the image";
        }
        last_xi_ = xi;
        if (xi < xi_) {
          ++recognised_;
          next();
          return;
        }
      }
    }
    if (!s.has_position || s.area != RetinaArea::central) {
      // Step 3: saccade to it.
      const double to_pan = state[joints_.pan].position + s.saccade_pan;
      const double to_tilt = state[joints_.tilt].position + s.saccade_tilt;
      if (saccades_ >= max_saccades_) {
        ++unfixated_;
        if (!joints_.head_reaches(to_pan, to_tilt)) ++beyond_head_;
        next();
        return;
      }
      ++saccades_;
      remember_view(pan, tilt);
      move_head(state, to_pan, to_tilt, Phase::saccading);
      return;
    }
    // Steps 4 and 5: the central area's 3-D position, and the sample.
    const double fx[5] = {s.position[0], s.position[1], s.position[2], pan, tilt};
    const Eigen::Vector3d visual =
        gaze_to_visual(model_, pan, tilt, Eigen::Vector3d(s.position[0], s.position[1], s.position[2]));
    const bool a = host_->submit(forward_, fx, std::span<const double>(arm, kArm));
    const bool b = host_->submit(reverse_, std::span<const double>(arm, kArm),
                                 std::span<const double>(visual.data(), 3));
    if (a && b) {
      // The same hand as it was seen on the way: its position carried back
      // through the head's motion to each head it was seen from, so that
      // the forward network also learns the hand away from the image
      // centre (the eye knows its own head, as its innate saccade map
      // does). Visual space does not move with the head, so the reverse
      // network's companion repeats its sample; it is stored all the same,
      // so that both networks' stores keep one count and one split.
      const Eigen::Vector3d root(s.position_root[0], s.position_root[1], s.position_root[2]);
      for (int k = 0; k < (fixations_only_ ? 0 : views_); ++k) {
        const auto& [vp, vt] = view_head_[static_cast<std::size_t>(k)];
        if (same_head(view_head_[static_cast<std::size_t>(k)], pan, tilt)) continue;
        const Eigen::Vector3d before = to_gaze(model_, vp, vt, root);
        const double bf[5] = {before.x(), before.y(), before.z(), vp, vt};
        if (host_->submit(forward_, bf, std::span<const double>(arm, kArm)) &&
            host_->submit(reverse_, std::span<const double>(arm, kArm),
                          std::span<const double>(visual.data(), 3)))
          ++stored_;
      }
      ++stored_;
      ++fixations_;
      Event e;
      e.kind = EventKind::sample;
      e.value = static_cast<double>(stored_);
      for (int i = 0; i < 3; ++i) e.position[i] = s.position_root[i];
      e.set_text("babble: sample stored");
      (void)host_->emit(e);
    }
    next();
  }

  static bool same_head(const std::array<double, 2>& head, double pan, double tilt) noexcept {
    return std::abs(head[0] - pan) < kSameHead && std::abs(head[1] - tilt) < kSameHead;
  }
  /// A head the salience was seen from before fixation; a head that did
  /// not move since (a saccade stopped at a limit) is not kept twice.
  void remember_view(double pan, double tilt) noexcept {
    for (int k = 0; k < views_; ++k)
      if (same_head(view_head_[static_cast<std::size_t>(k)], pan, tilt)) return;
    if (views_ < kMaxViews) view_head_[static_cast<std::size_t>(views_++)] = {pan, tilt};
  }

  void finish(EventKind kind, const char* why) noexcept {
    Event e;
    e.kind = kind;
    e.ticket = ticket_;
    e.value = seen_ > 0 ? static_cast<double>(recognised_) / static_cast<double>(seen_) : 0.0;
    e.set_text("babble: ");
    e.add_text(why);
    add_count(e, ": ", done_);
    add_count(e, " movements, ", stored_);
    add_count(e, " samples stored from ", fixations_);
    add_count(e, " fixations, hand seen ", seen_);
    add_count(e, " times, recognised ", recognised_);
    // The movements that gave nothing else: lost (the hand out of view
    // even from the home pose), or unfixated (not in the central area after
    // max_saccades; so many with the next saccade beyond the head's range).
    add_count(e, "; lost ", out_of_view_);
    add_count(e, ", unfixated ", unfixated_);
    add_count(e, " (", beyond_head_);
    e.add_text(" at a head limit)");
    (void)host_->emit(e);
    phase_ = Phase::idle;
    arm_motion_.stop();
    head_motion_.stop();
  }

  std::string forward_name_, reverse_name_;
  double move_s_ = 1, saccade_s_ = 0.3, settle_s_ = 0.2, xi_ = 0.02, margin_ = 0.1;
  int max_saccades_ = 4;
  std::array<double, 2> head_home_{0, 0};
  std::uint64_t seed_ = 1;
  bool fixations_only_ = false;  // this goal stores the sample at fixation alone
  std::int64_t timeout_ns_ = 0, started_ns_ = -1;  // the goal's timeout_s (0: none)
  ArmHead joints_;
  BehaviourHost* host_ = nullptr;
  StereoModel model_;
  int forward_ = -1, reverse_ = -1;
  Rng rng_;
  Phase phase_ = Phase::idle;
  GoalTicket ticket_;
  std::uint32_t total_ = 0, done_ = 0, stored_ = 0, fixations_ = 0, seen_ = 0, recognised_ = 0;
  std::uint32_t out_of_view_ = 0, unfixated_ = 0, beyond_head_ = 0;
  static constexpr int kMaxViews = 21;        // max_saccades' limit + 1
  static constexpr double kSameHead = 1e-3;  // rad
  int saccades_ = 0, views_ = 0;
  bool judged_ = false;  // step 2 taken for this movement
  double last_xi_ = 1e9;  // this movement's eq. 8 distance (m), 1e9 before it is taken
  const char* xi_in_ = "";
  std::array<std::array<double, 2>, kMaxViews> view_head_{};
  bool next_movement_ = false, homed_ = false;
  std::int64_t now_ = 0, phase_start_ns_ = 0;
  MinJerk arm_motion_, head_motion_;
};

}  // namespace
}  // namespace handeye::coordination

HANDEYE_PLUGIN(behaviour, handeye::coordination::Babble, "babble", "0.1.0")
