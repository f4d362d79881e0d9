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
//   calibrate_saccades: the learned saccade map (saccade_learning.hpp). The
//     largest salience is brought into the central area as for track, and
//     must then stay still:
//     the head moves by known steps over a calibrate_grid x calibrate_grid
//     grid that spans the outer ring, and back, and the eye's report of the
//     point in each view (after calibrate_settle_s) is kept. The views give
//     the camera mount's rotation, and that geometry every cell's saccade.
//     Fails when fewer than 6 views saw the point, or when the views do not
//     fit one still point within calibrate_max_rms_px (it moved). Done:
//     the map goes to the host (which stores it and gives it to the eye),
//     and the reply says how well it fits and how far the mount was off.
// The arm is left where it is: its targets are never written.
//
// params:
//   saccade_s: 0.3      duration of a saccade (minimum-jerk)
//   deadband_px: 6      central-area error that is left alone while tracking
//   progress_s: 1.0     period of the tracking progress events
//   lost_s: 3.0         tracking fails after this long with nothing salient
//   timeout_s: 10       a look's limit (a track's is the goal's)
//   calibrate_grid: 5   views per side of the calibration's grid (3..6)
//   calibrate_settle_s: 0.1   wait after each step before a frame counts
//   calibrate_max_rms_px: 4   the views' largest RMS residual (px)
//   calibrate_timeout_s: 90   a calibration's limit
#include <array>
#include <cmath>
#include <cstring>

#include "coordination.hpp"
#include "handeye/plugin.hpp"
#include "handeye/saccades.hpp"
#include "saccade_learning.hpp"

namespace handeye::coordination {
namespace {

enum class Phase { idle, looking, tracking, saccading, stepping, viewing, fitting, mapping };

// Each phase's name, in the enum's order (its status says it).
constexpr std::array<const char*, 8> kPhaseNames{
    "idle", "fixating", "tracking", "saccade", "calibration step", "calibration view",
    "calibration fit", "calibration map"};
const char* phase_name(Phase p) { return coordination::phase_name(p, kPhaseNames); }

constexpr int kMaxGrid = 6;

class Gaze final : public Behaviour {
 public:
  Result on_configure(Params& p) override {
    saccade_s_ = p.number("saccade_s", 0.3, 0.02, 10);
    deadband_px_ = p.number("deadband_px", 6, 0, 1000);
    progress_s_ = p.number("progress_s", 1.0, 0.05, 60);
    lost_s_ = p.number("lost_s", 3.0, 0.1, 600);
    timeout_s_ = p.number("timeout_s", 10, 0.1, 3600);
    grid_ = static_cast<int>(p.integer("calibrate_grid", 5, 3, kMaxGrid));
    settle_s_ = p.number("calibrate_settle_s", 0.1, 0, 5);
    max_rms_px_ = p.number("calibrate_max_rms_px", 4, 0.01, 100);
    calibrate_timeout_s_ = p.number("calibrate_timeout_s", 90, 1, 3600);
    return p.finish();
  }
  Result bind(const JointLayout& layout) override { return joints_.bind(layout); }
  Result attach(BehaviourHost& host) override {
    host_ = &host;
    return stereo_model_of(host, model_);
  }
  bool accepts(GoalKind k) const noexcept override {
    return k == GoalKind::look || k == GoalKind::track || k == GoalKind::calibrate_saccades;
  }
  const char* on_goal(const Goal& g) noexcept override {
    if (phase_ != Phase::idle) return "the gaze is busy (stop it first)";
    kind_ = g.kind;
    ticket_ = g.ticket;
    target_root_ = Eigen::Vector3d(g.target[0], g.target[1], g.target[2]);
    if (g.kind == GoalKind::look)
      timeout_goal_ = g.timeout_s > 0 ? g.timeout_s : timeout_s_;
    else if (g.kind == GoalKind::calibrate_saccades)
      timeout_goal_ = g.timeout_s > 0 ? g.timeout_s : calibrate_timeout_s_;
    else
      timeout_goal_ = g.timeout_s;  // track: 0 is until stop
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
    // A calibration's views are only worth anything in one stretch.
    if (phase_ == Phase::stepping || phase_ == Phase::viewing) {
      finish(EventKind::goal_failed, "interrupted while measuring");
    }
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
      } else if (kind_ == GoalKind::calibrate_saccades) {
        finish(EventKind::goal_failed, "timed out before the map was measured");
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
        if (track(state) && kind_ == GoalKind::calibrate_saccades) begin_views(state);
        break;
      case Phase::stepping:
        if (joints_.step_head(motion_, dt, target)) {
          settled_ns_ = now_;
          phase_ = Phase::viewing;
        }
        break;
      case Phase::viewing:
        view(state);
        break;
      case Phase::fitting:
        // One Gauss-Newton step per cycle.
        if (!fit_.step() || fit_.steps() >= 50) {
          const double rms = fit_.rms_px();
          if (!(rms <= max_rms_px_)) {
            Event e = goal_event(EventKind::goal_failed, ticket_, kind_,
                                 "the views do not fit one still point (rms ", target_root_.data());
            append_number(e, rms, 1);
            e.add_text(" px): did it move?");
            finish(e);
            break;
          }
          map_ = SaccadeMap{};
          map_.width = model_.intrinsics.width;
          map_.height = model_.intrinsics.height;
          learned_ = fit_.model();
          cell_ = 0;
          phase_ = Phase::mapping;
        }
        break;
      case Phase::mapping:
        // One cell per cycle.
        if (!map_cell(learned_, fit_.pan0(), fit_.tilt0(), fit_.depth(), cell_, map_)) {
          finish(EventKind::goal_failed, "a cell's saccade cannot be reached by the head");
          break;
        }
        if (++cell_ == 2 * SaccadeMap::kCells) publish();
        break;
      case Phase::idle: break;
    }
    return ReturnType::ok;
  }

 private:
  static double seconds(std::int64_t ns) noexcept { return static_cast<double>(ns) * 1e-9; }

  /// True when the newest frame's largest salience is fixated: in the
  /// central area, its 3-D centre within the deadband of the image centre
  /// (a calibration: anywhere in the central area).
  bool track(std::span<const JointState> state) noexcept {
    const PerceptSet& seen = host_->percepts();
    // Only frames captured after the head stopped: the percepts' saccades
    // are from the head they were seen with.
    if (seen.sequence == 0 || seen.stamp_ns <= settled_ns_ || seen.sequence == last_sequence_)
      return false;
    last_sequence_ = seen.sequence;
    if (seen.count <= 0) {
      if (seconds(now_ - last_seen_ns_) > lost_s_)
        finish(EventKind::goal_failed, "nothing salient in view");
      return false;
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
      if (!s.has_position) return false;
      const CameraIntrinsics& k = model_.intrinsics;
      double u = 0, v = 0;
      const Eigen::Vector3d gaze(s.position[0], s.position[1], s.position[2]);
      if (!project(k, gaze, u, v)) return false;
      // A calibration needs the point in the central area (for its 3-D
      // position), not on the image centre: its first view is where it is.
      if (kind_ == GoalKind::calibrate_saccades || std::hypot(u - k.cx, v - k.cy) <= deadband_px_) {
        fixated_ = s;
        fixated_pan_ = seen.head_pan;
        fixated_tilt_ = seen.head_tilt;
        return true;
      }
      const Eigen::Vector3d root(s.position_root[0], s.position_root[1], s.position_root[2]);
      double p = pan, q = tilt;
      if (!fixation(model_, root, seen.head_pan, seen.head_tilt, p, q)) return false;
      pan = p;
      tilt = q;
    }
    joints_.move_head(motion_, state, pan, tilt, saccade_s_);
    ++fixations_;
    phase_ = Phase::saccading;
    return false;
  }

  // ---- calibrate_saccades ----------------------------------------------------

  /// The point is fixated: plan the grid of head steps about it.
  void begin_views(std::span<const JointState> state) noexcept {
    const Eigen::Vector3d point(fixated_.position[0], fixated_.position[1], fixated_.position[2]);
    fit_.start(model_, fixated_pan_, fixated_tilt_, point);
    (void)fit_.add({fixated_pan_, fixated_tilt_, fixated_.u, fixated_.v});
    colour_ = fixated_.colour;
    point_root_ = left_camera_in_root(model_, fixated_pan_, fixated_tilt_) * point;
    // The grid spans the outer ring's centres (the angle they are seen at).
    const CameraIntrinsics& k = model_.intrinsics;
    const RetinaConstants rc;
    const double span_pan = std::atan(rc.distance(3, k.width) / k.fx);
    const double span_tilt = std::atan(rc.distance(3, k.width) / k.fy);
    planned_ = 0;
    for (int row = 0; row < grid_; ++row) {
      for (int c = 0; c < grid_; ++c) {
        const int col = row % 2 == 0 ? c : grid_ - 1 - c;  // back and forth
        const double a = 2.0 * col / (grid_ - 1) - 1.0, b = 2.0 * row / (grid_ - 1) - 1.0;
        plan_[static_cast<std::size_t>(planned_++)] = {fixated_pan_ + a * span_pan,
                                                       fixated_tilt_ + b * span_tilt};
      }
    }
    plan_[static_cast<std::size_t>(planned_++)] = {fixated_pan_, fixated_tilt_};  // and back
    next_ = 0;
    next_step(state);
  }

  /// Starts the head towards the next planned view, or fits when done.
  void next_step(std::span<const JointState> state) noexcept {
    if (next_ >= planned_) {
      if (fit_.views() < 6) {
        Event e = goal_event(EventKind::goal_failed, ticket_, kind_, "the point was seen in only ",
                             target_root_.data());
        append_number(e, fit_.views(), 0);
        e.add_text(" views");
        finish(e);
        return;
      }
      phase_ = Phase::fitting;
      return;
    }
    const auto& to = plan_[static_cast<std::size_t>(next_)];
    joints_.move_head(motion_, state, to[0], to[1], saccade_s_);
    ++next_;
    phase_ = Phase::stepping;
  }

  /// Waits for a frame of the settled head and keeps where the point is.
  void view(std::span<const JointState> state) noexcept {
    const PerceptSet& seen = host_->percepts();
    const std::int64_t settle_ns = static_cast<std::int64_t>(settle_s_ * 1e9);
    if (seconds(now_ - settled_ns_) > lost_s_) {  // nothing came: the view is missed
      next_step(state);
      return;
    }
    if (seen.sequence == 0 || seen.stamp_ns <= settled_ns_ + settle_ns || seen.sequence == last_sequence_)
      return;
    last_sequence_ = seen.sequence;
    // The point is the percept of its colour nearest to where the model
    // says it is now (another salience of that colour may be in view).
    double pu = 0, pv = 0;
    const Eigen::Vector3d c = left_camera_in_root(model_, seen.head_pan, seen.head_tilt).inverse() * point_root_;
    const bool predicted = project(model_.intrinsics, c, pu, pv);
    int best = -1;
    double best_d = 0;
    for (int i = 0; i < seen.count; ++i) {
      const Percept& s = seen.items[static_cast<std::size_t>(i)];
      if (s.colour != colour_ || s.clipped) continue;
      const double d = predicted ? std::hypot(s.u - pu, s.v - pv) : static_cast<double>(i);
      if (best < 0 || d < best_d) {
        best = i;
        best_d = d;
      }
    }
    if (best >= 0) {
      const Percept& s = seen.items[static_cast<std::size_t>(best)];
      (void)fit_.add({seen.head_pan, seen.head_tilt, s.u, s.v});
    }
    progress_ = static_cast<double>(next_) / planned_;
    Event e = goal_event(EventKind::progress, ticket_, kind_, "view ", target_root_.data());
    append_number(e, next_, 0);
    e.add_text(" of ");
    append_number(e, planned_, 0);
    e.add_text(", seen in ");
    append_number(e, fit_.views() - 1, 0);
    e.value = progress_;
    (void)host_->emit(e);
    next_step(state);
  }

  /// Hands the map to the host and ends the goal.
  void publish() noexcept {
    const Eigen::Vector3d r = fit_.rotation();
    map_.pan0 = fit_.pan0();
    map_.tilt0 = fit_.tilt0();
    map_.depth = fit_.depth();
    map_.views = fit_.views();
    map_.rms_px = fit_.rms_px();
    for (int i = 0; i < 3; ++i) map_.mount_rotation[i] = r(i);
    if (!host_->learned_saccades(map_)) {
      finish(EventKind::goal_failed, "the host does not keep learned saccade maps");
      return;
    }
    Event e = goal_event(EventKind::goal_done, ticket_, kind_, "learned from ", target_root_.data());
    append_number(e, map_.views, 0);
    e.add_text(" of ");
    append_number(e, planned_ + 1, 0);
    e.add_text(" views: rms ");
    append_number(e, map_.rms_px, 2);
    e.add_text(" px; the camera's mount is off by ");
    append_number(e, r.norm() * 180.0 / M_PI, 2);
    e.add_text(" deg");
    finish(e);
  }

  void finish(EventKind kind, const char* why) noexcept {
    Event e = goal_event(kind, ticket_, kind_, why, target_root_.data());
    finish(e);
  }
  /// Sends the goal's last event and lets go.
  void finish(Event& e) noexcept {
    e.value = kind_ == GoalKind::calibrate_saccades ? fit_.views() : fixations_;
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
  // calibrate_saccades
  int grid_ = 5;
  double settle_s_ = 0.1, max_rms_px_ = 4, calibrate_timeout_s_ = 90;
  Percept fixated_{};
  double fixated_pan_ = 0, fixated_tilt_ = 0;
  std::int32_t colour_ = 0;
  Eigen::Vector3d point_root_ = Eigen::Vector3d::Zero();  // where the model puts the point
  std::array<std::array<double, 2>, kMaxGrid * kMaxGrid + 1> plan_{};
  int planned_ = 0, next_ = 0, cell_ = 0;
  MountFit fit_;
  StereoModel learned_;
  SaccadeMap map_;
};

}  // namespace
}  // namespace handeye::coordination

HANDEYE_PLUGIN(behaviour, handeye::coordination::Gaze, "gaze", "0.1.0")
