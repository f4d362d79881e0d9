// gaze: the head on its own (paper A's eye, Fig. 4), for `look X Y Z` and
// `track` goals.
//   look: fixate a point of the root frame. The head kinematics give the
//     pan and tilt that bring it to the left image's centre, reached by a
//     minimum-jerk move in saccade_s. Done on arrival. A point beyond the
//     head's range: the head goes to its limit, and the goal fails saying
//     how far from the centre the point is there.
//   track: the innate saccade and fixation holding. The largest salience is
//     followed frame by frame. In an inner or outer cell the cell's saccade
//     brings it in; in the central area its 3-D position is fixated again
//     whenever its centroid is more than deadband_px from the image centre.
//     A progress event every progress_s says where it is. The goal ends when
//     its timeout passes (0: on stop, which ends it as done). It fails when
//     nothing salient has been seen for lost_s.
// The arm is left where it is: its targets are never written.
//
// params:
//   saccade_s: 0.3      duration of a saccade (minimum-jerk)
//   deadband_px: 6      central-area error that is left alone while tracking
//   progress_s: 1.0     period of the tracking progress events
//   lost_s: 3.0         tracking fails after this long with nothing salient
//   timeout_s: 10       a look's limit (a track's is the goal's)
#include <cmath>
#include <cstring>

#include "coordination.hpp"
#include "handeye/plugin.hpp"

namespace handeye::coordination {
namespace {

enum class Phase { idle, looking, tracking, saccading };

const char* phase_name(Phase p) {
  switch (p) {
    case Phase::idle: return "idle";
    case Phase::looking: return "fixating";
    case Phase::tracking: return "tracking";
    case Phase::saccading: return "saccade";
  }
  return "?";
}

class Gaze final : public Behaviour {
 public:
  Result on_configure(Params& p) override {
    saccade_s_ = p.number("saccade_s", 0.3, 0.02, 10);
    deadband_px_ = p.number("deadband_px", 6, 0, 1000);
    progress_s_ = p.number("progress_s", 1.0, 0.05, 60);
    lost_s_ = p.number("lost_s", 3.0, 0.1, 600);
    timeout_s_ = p.number("timeout_s", 10, 0.1, 3600);
    return p.finish();
  }
  Result bind(const JointLayout& layout) override { return joints_.bind(layout); }
  Result attach(BehaviourHost& host) override {
    host_ = &host;
    return stereo_model_of(host, model_);
  }
  bool accepts(GoalKind k) const noexcept override {
    return k == GoalKind::look || k == GoalKind::track;
  }
  const char* on_goal(const Goal& g) noexcept override {
    if (phase_ != Phase::idle) return "the gaze is busy (stop it first)";
    kind_ = g.kind;
    ticket_ = g.ticket;
    target_root_ = Eigen::Vector3d(g.target[0], g.target[1], g.target[2]);
    timeout_goal_ = g.kind == GoalKind::look ? (g.timeout_s > 0 ? g.timeout_s : timeout_s_)
                                             : g.timeout_s;  // track: 0 is until stop
    goal_start_ns_ = -1;
    start_ = true;
    fixations_ = 0;
    phase_ = g.kind == GoalKind::look ? Phase::looking : Phase::tracking;
    return nullptr;
  }
  void cancel(const char* why) noexcept override {
    if (phase_ == Phase::idle) return;
    // Tracking has no end of its own: stop is its normal end.
    const bool normal = kind_ == GoalKind::track && std::strcmp(why, kStoppedReason) == 0;
    finish(normal ? EventKind::goal_done : EventKind::goal_failed, why);
  }
  BehaviourStatus status() const noexcept override {
    return {phase_ != Phase::idle, phase_name(phase_), progress_};
  }
  void reseed(std::span<const JointState>) noexcept override {
    if (phase_ == Phase::saccading) phase_ = Phase::tracking;
    if (phase_ == Phase::looking) start_ = true;
  }

  ReturnType update(const CycleContext& ctx, std::span<const JointState> state,
                    std::span<double> target) noexcept override {
    now_ = ctx.now_ns;
    if (phase_ == Phase::idle) return ReturnType::ok;
    if (goal_start_ns_ < 0) {
      goal_start_ns_ = now_;
      last_seen_ns_ = now_;
      last_progress_ns_ = now_;
      settled_ns_ = now_;
    }
    const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
    const double t = seconds(now_ - goal_start_ns_);
    if (timeout_goal_ > 0 && t > timeout_goal_) {
      if (kind_ == GoalKind::track) {
        finish(EventKind::goal_done, "tracked for the time asked");
      } else {
        finish(EventKind::goal_failed, "timed out");
      }
      return ReturnType::ok;
    }
    if (timeout_goal_ > 0) progress_ = std::min(1.0, t / timeout_goal_);
    switch (phase_) {
      case Phase::looking:
        if (start_) {
          const double pan = state[joints_.pan].position, tilt = state[joints_.tilt].position;
          double p = pan, q = tilt;
          if (!fixation(model_, target_root_, pan, tilt, p, q)) {
            finish(EventKind::goal_failed, "the point cannot be fixated");
            return ReturnType::ok;
          }
          // Beyond the head's range it goes as far as it can, and says so.
          beyond_ = !joints_.head_reaches(p, q);
          joints_.move_head(motion_, state, p, q, saccade_s_);
          start_ = false;
        }
        if (joints_.step_head(motion_, dt, target)) {
          if (!beyond_) {
            finish(EventKind::goal_done, "fixated");
            break;
          }
          const CameraIntrinsics& k = model_.intrinsics;
          double u = 0, v = 0;
          const bool seen = project(
              k, to_gaze(model_, target[joints_.pan], target[joints_.tilt], target_root_), u, v);
          Event e = goal_event(EventKind::goal_failed, ticket_, kind_,
                               "beyond the head's pan/tilt range; at the limit it is ",
                               target_root_.data());
          if (seen) {
            append_number(e, std::hypot(u - k.cx, v - k.cy), 0);
            e.add_text(" px from the image centre");
          } else {
            e.add_text("behind the camera");
          }
          finish(e);
        }
        break;
      case Phase::saccading:
        if (joints_.step_head(motion_, dt, target)) {
          settled_ns_ = now_;
          phase_ = Phase::tracking;
        }
        break;
      case Phase::tracking:
        track(state);
        break;
      case Phase::idle: break;
    }
    return ReturnType::ok;
  }

 private:
  static double seconds(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-9; }

  void track(std::span<const JointState> state) noexcept {
    const PerceptSet& seen = host_->percepts();
    // Only frames captured after the head stopped: the percepts' saccades
    // are from the head they were seen with.
    if (seen.sequence == 0 || seen.stamp_ns <= settled_ns_ || seen.sequence == last_sequence_)
      return;
    last_sequence_ = seen.sequence;
    if (seen.count <= 0) {
      if (seconds(now_ - last_seen_ns_) > lost_s_)
        finish(EventKind::goal_failed, "nothing salient in view");
      return;
    }
    last_seen_ns_ = now_;
    const Percept& s = seen.items[0];  // the largest
    if (seconds(now_ - last_progress_ns_) >= progress_s_) {
      last_progress_ns_ = now_;
      Event e = goal_event(EventKind::progress, ticket_, kind_,
                           s.area == RetinaArea::central ? "fixated" : "saccading", s.position_root);
      e.value = progress_;
      e.add_text(", ");
      append_number(e, fixations_, 0);
      e.add_text(" fixations");
      (void)host_->emit(e);
    }
    double pan = state[joints_.pan].position + s.saccade_pan;
    double tilt = state[joints_.tilt].position + s.saccade_tilt;
    if (s.area == RetinaArea::central) {
      // The deadband is on the 3-D centre's projection, which is what a
      // fixation brings to the image centre (a partly hidden ball's
      // centroid is not).
      if (!s.has_position) return;
      const CameraIntrinsics& k = model_.intrinsics;
      double u = 0, v = 0;
      const Eigen::Vector3d gaze(s.position[0], s.position[1], s.position[2]);
      if (!project(k, gaze, u, v) || std::hypot(u - k.cx, v - k.cy) <= deadband_px_) return;
      const Eigen::Vector3d root(s.position_root[0], s.position_root[1], s.position_root[2]);
      double p = pan, q = tilt;
      if (!fixation(model_, root, seen.head_pan, seen.head_tilt, p, q)) return;
      pan = p;
      tilt = q;
    }
    joints_.move_head(motion_, state, pan, tilt, saccade_s_);
    ++fixations_;
    phase_ = Phase::saccading;
  }

  void finish(EventKind kind, const char* why) noexcept {
    Event e = goal_event(kind, ticket_, kind_, why, target_root_.data());
    finish(e);
  }
  /// Sends the goal's last event and lets go.
  void finish(Event& e) noexcept {
    e.value = fixations_;
    (void)host_->emit(e);
    phase_ = Phase::idle;
    progress_ = 0;
    motion_.stop();
  }

  double saccade_s_ = 0.3, deadband_px_ = 6, progress_s_ = 1, lost_s_ = 3, timeout_s_ = 10;
  ArmHead joints_;
  BehaviourHost* host_ = nullptr;
  StereoModel model_;
  Phase phase_ = Phase::idle;
  GoalKind kind_ = GoalKind::look;
  GoalTicket ticket_;
  Eigen::Vector3d target_root_ = Eigen::Vector3d::Zero();
  double timeout_goal_ = 0, progress_ = 0;
  bool start_ = false, beyond_ = false;
  int fixations_ = 0;
  std::uint64_t last_sequence_ = 0;
  std::int64_t now_ = 0, goal_start_ns_ = -1, last_seen_ns_ = 0, last_progress_ns_ = 0,
               settled_ns_ = 0;
  MinJerk motion_;
};

}  // namespace
}  // namespace handeye::coordination

HANDEYE_PLUGIN(behaviour, handeye::coordination::Gaze, "gaze", "0.1.0")
