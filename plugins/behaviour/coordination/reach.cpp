// reach: thesis B's reaching with paper A's networks, for `reach X Y Z`,
// `reach --object` and `home` goals.
//   1. fixate: the gaze brings the target to the image centre (head
//      kinematics, minimum-jerk, saccade_s);
//   2. open loop: the forward network maps (the target in gaze space, pan,
//      tilt) to arm joints, reached by a minimum-jerk motion in joint space
//      (move_s);
//   3. closed loop: the hand is seen (the salience nearest to where the
//      reverse network puts it, 3-D from the central area); the visual
//      error (target - hand, gaze space) is mapped to a joint correction
//      through the reverse network's Jacobian (damped least squares, gain,
//      at most max_step_rad per joint), moved in correct_s; repeated until
//      the error is within the tolerance or the goal times out. A step that
//      makes the error worse is taken back: the next one starts from the
//      best pose seen, half as long.
// The goal's reply says the final and the open-loop error (value: the
// final error in metres; position: the hand, root frame).
//
// What the arm cannot reach (reachability.hpp): before it moves, the pose
// within the joint limits whose hand the reverse network puts nearest the
// target is found; when that is more than unreachable_m, plus the reverse
// network's confidence bound there, from the target with a joint at its
// limit, the goal fails at once, saying by how much and
// where the nearest reachable point is. Nearer the edge than that (where
// the networks' errors are as large as the gap), the reach is tried as
// always (the forward network's joints, clamped); when two corrections in a row are
// cut short by a joint's limit and gain nothing, or the corrections run out
// with the last one cut short, the reply says the same from what the eye
// measured. A `workspace` goal surveys a grid over the
// joint limits through the reverse network (workspace_grid steps a joint,
// no motion) and replies the extent of the hand's positions.
//
// Around what the arm has met (the obstacle map, detour.hpp): the open-loop
// motion is a joint-space path that keeps clearance_m from every estimate
// for the links and the hand (the arm's description: arm.*), straight when
// that is free, else through one via point; minimum-jerk on each segment.
// After a contact (Stop-to-Fixate with after_contact: resume), the map's new
// estimate is waited for and the path planned again from where the arm is,
// leaving the estimate at once; past max_contacts the goal fails saying so.
//
// params:
//   forward: NAME, reverse: NAME   (default forward, reverse)
//   move_s: 2.0, saccade_s: 0.4, correct_s: 0.4, settle_s: 0.25
//   tolerance_m: 0.005 (when the goal gives none), timeout_s: 20
//   gain: 0.8, damping: 0.01, max_step_rad: 0.15, max_corrections: 12
//   home: [j1, j2, j3]   rad (default: the middle of each joint's range)
//   hand: ball           what the closed loop sees of the hand: ball, the
//                        salience nearest the reverse network's prediction
//                        (paper A's orange ball); flow, the eye's hand
//                        tracker (thesis B's optical flow: the eye needs
//                        track_hand and a 3-D image), the hand's centre
//                        found at the end of the moving arm's outline
//                        (flow_hand.hpp) for a gripper with nothing salient;
//                        where it sees none, the arm moves a little (0.04
//                        rad a joint, then back) and it looks again, twice
//   hand_tip_m: 0.012    flow: the radius of the hand's round end
//   hand_radius_px: 80   how far from the reverse network's prediction a
//   hand_radius_m: 0.04  salience may be to count as the hand: in the image
//                        without a 3-D position, in 3-D with one
//   learn_while_reaching: false   each time the eye sees the hand in 3-D
//                        (after the open loop and after each correction),
//                        (the hand, the head) -> the joints goes to the
//                        forward network and the joints -> the hand (in
//                        visual space) to the reverse one, as babbling's
//                        samples do.
//                        An online learner learns them at once; an offline
//                        one stores them for its next training.
//   unreachable_m: 0.01  fail at once where the nearest reachable point is
//                        farther than this plus the reverse network's
//                        confidence bound there (0: never at once)
//   workspace_grid: 16   the workspace survey's steps a joint
//   workspace_confidence_m: 0.02   a pose counts in the survey where the
//                        reverse network's confidence bound is within this
//   detour: true         plan around the obstacle map's estimates
//   clearance_m: 0.01, max_contacts: 3, plan_candidates: 1000
//   arm.{shoulder_height: 0.25, upper_arm: 0.20, forearm: 0.18,
//        link_radius: 0.012, hand_radius: 0.02}   m: paper A's arm
#include <array>
#include <cmath>

#include "coordination.hpp"
#include "detour.hpp"
#include "flow_hand.hpp"
#include "handeye/plugin.hpp"
#include "reachability.hpp"

namespace handeye::coordination {
namespace {

enum class Phase { idle, locating, fixating, checking, planning, moving, settling, observing, correcting, homing, looking, surveying };

// Each phase's name, in the enum's order (its status says it).
constexpr std::array<const char*, 12> kPhaseNames{
    "idle", "locating", "fixating", "checking reach", "planning a detour", "open loop", "settling",
    "observing", "closed loop", "homing", "finding the hand", "surveying"};
const char* phase_name(Phase p) { return coordination::phase_name(p, kPhaseNames); }

class Reach final : public Behaviour {
 public:
  Result on_configure(Params& p) override {
    forward_name_ = p.string("forward", "forward");
    reverse_name_ = p.string("reverse", "reverse");
    move_s_ = p.number("move_s", 2.0, 0.05, 60);
    saccade_s_ = p.number("saccade_s", 0.4, 0.02, 10);
    correct_s_ = p.number("correct_s", 0.4, 0.02, 10);
    settle_s_ = p.number("settle_s", 0.25, 0, 10);
    tolerance_ = p.number("tolerance_m", 0.005, 1e-4, 1);
    timeout_s_ = p.number("timeout_s", 20, 0.1, 3600);
    gain_ = p.number("gain", 0.8, 0.01, 2);
    damping_ = p.number("damping", 0.01, 0, 10);
    max_step_ = p.number("max_step_rad", 0.15, 1e-3, 3);
    max_corrections_ = static_cast<int>(p.integer("max_corrections", 12, 0, 1000));
    hand_radius_px_ = p.number("hand_radius_px", 80, 1, 10000);
    hand_radius_m_ = p.number("hand_radius_m", 0.04, 1e-3, 1);
    const std::string hand = p.string("hand", "ball");
    if (hand != "ball" && hand != "flow") p.fail("hand", "'" + hand + "' is not ball or flow");
    flow_ = hand == "flow";
    hand_tip_m_ = p.number("hand_tip_m", 0.012, 0, 0.2);
    learn_ = p.boolean("learn_while_reaching", false);
    unreachable_m_ = p.number("unreachable_m", 0.01, 0, 1);
    survey_steps_ = static_cast<int>(p.integer("workspace_grid", 16, 2, 64));
    survey_confidence_m_ = p.number("workspace_confidence_m", 0.02, 1e-4, 10);
    detour_ = p.boolean("detour", true);
    plan_.clearance_m = p.number("clearance_m", 0.01, 0, 1);
    plan_.candidates = static_cast<int>(p.integer("plan_candidates", 1000, 1, 100000));
    max_contacts_ = static_cast<int>(p.integer("max_contacts", 3, 0, 100));
    arm_ = arm_of(p);
    home_given_ = p.has("home");
    const auto home = p.numbers("home", {0, 0, 0}, -10, 10);
    if (home.size() != 3) p.fail("home", "needs [j1, j2, j3]");
    for (std::size_t i = 0; i < 3 && i < home.size(); ++i) home_[i] = home[i];
    return p.finish();
  }
  Result bind(const JointLayout& layout) override {
    if (Result r = joints_.bind(layout); !r) return r;
    if (!home_given_) {
      for (int i = 0; i < kArm; ++i) {
        const auto k = static_cast<std::size_t>(i);
        home_[k] = 0.5 * (joints_.arm_min[k] + joints_.arm_max[k]);
      }
    }
    return Result::success();
  }
  Result attach(BehaviourHost& host) override {
    host_ = &host;
    if (Result r = network_of(host, "forward", forward_name_, forward_); !r) return r;
    if (Result r = reverse_network_of(host, reverse_name_, reverse_); !r) return r;
    if (Result r = stereo_model_of(host, model_); !r) return r;
    return Result::success();
  }
  bool accepts(GoalKind k) const noexcept override {
    return k == GoalKind::reach || k == GoalKind::reach_object || k == GoalKind::home ||
           k == GoalKind::workspace;
  }

  const char* on_goal(const Goal& g) noexcept override {
    if (phase_ != Phase::idle) return "already reaching";
    if (g.kind == GoalKind::workspace && host_->map(reverse_) == nullptr)
      return "the reverse network has no model yet (babble and train first)";
    if (g.kind != GoalKind::home && g.kind != GoalKind::workspace && host_->map(forward_) == nullptr)
      return "the forward network has no model yet (babble and train first)";
    ticket_ = g.ticket;
    kind_ = g.kind;
    tolerance_goal_ = g.tolerance > 0 ? g.tolerance : tolerance_;
    timeout_goal_ = g.timeout_s > 0 ? g.timeout_s : timeout_s_;
    corrections_ = 0;
    best_error_ = -1;
    step_scale_ = 1;
    locate_tries_ = 0;
    open_loop_error_ = -1;
    last_error_ = -1;
    hand_root_ = Eigen::Vector3d::Zero();
    look_tries_ = 0;
    contacts_ = 0;
    learned_ = 0;
    limited_joint_ = -1;
    held_ = 0;
    detoured_ = false;
    start_ = true;
    goal_start_ns_ = -1;
    target_root_ = Eigen::Vector3d(g.target[0], g.target[1], g.target[2]);
    phase_ = g.kind == GoalKind::workspace      ? Phase::surveying
             : g.kind == GoalKind::home         ? Phase::homing
             : g.kind == GoalKind::reach_object ? Phase::locating
                                                : Phase::fixating;
    return nullptr;
  }
  void cancel(const char* why) noexcept override {
    if (phase_ == Phase::idle) return;
    finish(EventKind::goal_failed, why, -1);
  }
  BehaviourStatus status() const noexcept override {
    return {phase_ != Phase::idle, phase_name(phase_), progress_};
  }
  void reseed(std::span<const JointState>) noexcept override {
    // Resumed after a reflex (a contact): plan again from where the joints
    // are, once the map has the contact.
    if (phase_ == Phase::moving || phase_ == Phase::correcting || phase_ == Phase::settling ||
        phase_ == Phase::observing || phase_ == Phase::looking || phase_ == Phase::planning) {
      ++contacts_;
      contact_revision_ = host_->obstacles().revision;
      contact_ns_ = now_;
      phase_ = Phase::fixating;
      start_ = true;
    } else if (phase_ != Phase::idle) {
      start_ = true;
    }
  }

  ReturnType update(const CycleContext& ctx, std::span<const JointState> state,
                    std::span<double> target) noexcept override {
    now_ = ctx.now_ns;
    if (phase_ == Phase::idle) return ReturnType::ok;
    if (goal_start_ns_ < 0) goal_start_ns_ = now_;
    const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
    if (static_cast<double>(now_ - goal_start_ns_) * 1e-9 > timeout_goal_) {
      finish(EventKind::goal_failed, "timed out", last_error_);
      return ReturnType::ok;
    }
    const PerceptSet& seen = host_->percepts();
    switch (phase_) {
      case Phase::homing: {
        if (start_) {
          double from[kArm] = {0, 0, 0};
          joints_.arm_now(state, from);
          arm_motion_.start(from, home_.data(), kArm, move_s_);
          start_ = false;
        }
        double q[kArm] = {0, 0, 0};
        const bool arrived = arm_motion_.step(dt, q);
        joints_.set_arm(target, q);
        progress_ = arm_motion_.progress();
        if (arrived) finish(EventKind::goal_done, "home", 0);
        break;
      }
      case Phase::locating:
        if (head_motion_.active()) {  // saccading to the object
          if (joints_.step_head(head_motion_, dt, target)) phase_start_ns_ = now_;
          break;
        }
        if (seen.sequence == 0 || seen.stamp_ns <= phase_start_ns_) break;
        locate(seen, state);
        break;
      case Phase::fixating: {
        if (start_) {
          const double pan = state[joints_.pan].position, tilt = state[joints_.tilt].position;
          double p = pan, t = tilt;
          if (!fixation(model_, target_root_, pan, tilt, p, t)) {
            p = pan;
            t = tilt;
          }
          joints_.move_head(head_motion_, state, p, t, saccade_s_);
          start_ = false;
        }
        if (joints_.step_head(head_motion_, dt, target)) {
          const double pan = target[joints_.pan], tilt = target[joints_.tilt];
          double q[kArm] = {0, 0, 0};
          const Eigen::Vector3d gaze = to_gaze(model_, pan, tilt, target_root_);
          forward_covers_ = predict_arm(host_->map(forward_), gaze, pan, tilt, q);
          joints_.clamp_arm(q);
          for (int j = 0; j < kArm; ++j) goal_q_[j] = q[j];
          // Where the forward network says nothing, from the middle of the
          // joints' ranges.
          nearest_.start(joints_, forward_covers_ ? goal_q_ : home_.data(), gaze, pan, tilt);
          enter(Phase::checking);
        }
        break;
      }
      case Phase::checking:
        // A few predictions a cycle (reachability.hpp).
        if (!nearest_.step(host_->map(reverse_), model_, joints_, 3)) break;
        if (unreachable_m_ > 0 && nearest_.ok() && nearest_.limited(joints_) &&
            nearest_.gap() > std::max(unreachable_m_, tolerance_goal_) + nearest_.bound()) {
          unreachable(nearest_.hand_root(model_), nearest_.gap(), "", -1);
          break;
        }
        if (!forward_covers_) {
          finish(EventKind::goal_failed, "the forward network does not cover the target", -1);
          break;
        }
        enter(Phase::planning);
        plan_started_ = false;
        break;
      case Phase::surveying:
        if (start_) {
          survey_.start(survey_steps_, survey_confidence_m_);
          start_ = false;
        }
        // 4 poses a cycle: 4 predictions (handeye-bench reachability).
        progress_ = survey_.progress();
        if (survey_.step(host_->map(reverse_), joints_, model_, arm_.shoulder, 4)) report_workspace();
        break;
      case Phase::planning:
        plan_path(state);
        break;
      case Phase::moving:
      case Phase::correcting: {
        double q[kArm] = {0, 0, 0};
        const bool arrived = arm_motion_.step(dt, q);
        joints_.set_arm(target, q);
        if (phase_ == Phase::moving)
          progress_ = 0.5 * (path_i_ + arm_motion_.progress()) / std::max(1, path_n_);
        if (arrived && phase_ == Phase::moving && path_i_ + 1 < path_n_) {
          ++path_i_;
          start_segment();
        } else if (arrived) {
          enter(Phase::settling);
        }
        break;
      }
      case Phase::settling:
        if (elapsed() >= settle_s_) enter(Phase::observing);
        break;
      case Phase::looking:
        if (joints_.step_head(head_motion_, dt, target)) enter(Phase::observing);
        break;
      case Phase::observing:
        if (seen.sequence == 0 || seen.stamp_ns <= phase_start_ns_) break;
        observe(seen, state);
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
  /// The salience that is the hand: nearest to where the reverse network
  /// puts it. -1 when none is near enough.
  int find_hand(const PerceptSet& seen, const double* arm, Eigen::Vector3d& predicted,
                double* jacobian) const noexcept {
    if (!predict_hand(host_->map(reverse_), model_, arm, seen.head_pan, seen.head_tilt, predicted,
                      jacobian))
      return -1;
    return coordination::find_hand(seen, model_, predicted, hand_radius_px_, hand_radius_m_);
  }

  /// The open loop's path to goal_q_: straight, or through a via point
  /// around the obstacle map's estimates.
  void plan_path(std::span<const JointState> state) noexcept {
    const ObstacleSet& set = host_->obstacles();
    if (!plan_started_) {
      if (contacts_ > max_contacts_) {
        finish(EventKind::goal_failed, "gave up: more contacts on the way than max_contacts", -1);
        return;
      }
      // After a contact, its estimate first (it reaches the RT thread a
      // few cycles after the obstacle event; 1 s at most).
      if (detour_ && contacts_ > 0 && set.revision == contact_revision_ &&
          static_cast<double>(now_ - contact_ns_) * 1e-9 < 1.0)
        return;
      joints_.arm_now(state, path_[0]);  // where the arm is: the path's start
      path_n_ = 0;
      path_i_ = 0;
      const double* from = path_[0];
      if (!detour_ || set.count == 0) {
        push(goal_q_);
        start_segment();
        return;
      }
      const double goal_clear = arm_clearance(arm_, goal_q_, set);
      if (goal_clear < 0) {
        finish(EventKind::goal_failed, "the target is within an obstacle estimate (the arm met something there)", -1);
        return;
      }
      double lo[kArm], hi[kArm];
      for (int j = 0; j < kArm; ++j) {
        lo[j] = joints_.arm_min[static_cast<std::size_t>(j)];
        hi[j] = joints_.arm_max[static_cast<std::size_t>(j)];
      }
      // Where it met something: first straight back off it (a path that
      // starts along the surface touches it again at once), when it can.
      backoff_ = Backoff::not_needed;
      if (arm_clearance(arm_, from, set) < plan_.clearance_m) {
        double back[kArm];
        if (!backoff_pose(arm_, from, set, plan_.clearance_m + kBackoffMargin, lo, hi, back)) {
          backoff_ = Backoff::no_pose;
        } else if (!line_free_from(arm_, from, back, set, plan_.clearance_m, plan_.step_rad)) {
          backoff_ = Backoff::no_line;
        } else {
          backoff_ = Backoff::used;
          push(back);
          from = path_[path_n_];
          detoured_ = true;
        }
      }
      // From where it met something (no back-off), the path must leave at
      // once (line_free_from): a straight line on into it is not free.
      if (line_free_from(arm_, from, goal_q_, set, last_clearance(arm_, plan_.clearance_m, plan_.step_rad, goal_clear), plan_.step_rad)) {
        push(goal_q_);
        start_segment();
        return;
      }
      planner_.start(from, goal_q_, lo, hi, goal_clear,
                     static_cast<std::uint64_t>(ticket_.request_id) * 7919u + static_cast<std::uint64_t>(contacts_) + 1);
      plan_started_ = true;
    }
    if (!planner_.step(arm_, set, plan_)) return;
    if (!planner_.found()) {
      finish(EventKind::goal_failed, "no detour found around the known obstacles", -1, true);
      return;
    }
    detoured_ = true;
    push(planner_.via());
    push(goal_q_);
    start_segment();
  }
  void push(const double* q) noexcept {
    if (path_n_ + 1 >= kPathMax) return;
    ++path_n_;
    for (int j = 0; j < kArm; ++j) path_[path_n_][j] = q[j];
  }
  /// Minimum-jerk from path_[path_i_] to path_[path_i_ + 1], its time in
  /// proportion to its length (move_s for 1 rad; 0.3 s at least).
  void start_segment() noexcept {
    const double* a = path_[path_i_];
    const double* b = path_[path_i_ + 1];
    const double len = joint_distance(a, b);
    const double s = path_n_ == 1 && path_i_ == 0 ? move_s_ : std::max(0.3, move_s_ * std::min(1.0, len));
    arm_motion_.start(a, b, kArm, s);
    enter(Phase::moving);
  }

  void locate(const PerceptSet& seen, std::span<const JointState> state) noexcept {
    // The salient object: the largest salience that is not the hand.
    double arm[kArm] = {0, 0, 0};
    joints_.arm_now(state, arm);
    Eigen::Vector3d predicted;
    const int hand = find_hand(seen, arm, predicted, nullptr);
    int object = -1;
    for (int i = 0; i < seen.count && i < PerceptSet::kMax; ++i) {
      if (i != hand) {
        object = i;
        break;
      }
    }
    if (object < 0) {
      finish(EventKind::goal_failed, "nothing salient in view but the hand", -1);
      return;
    }
    const Percept& o = seen.items[static_cast<std::size_t>(object)];
    if (!o.has_position) {
      // Saccade to it for its 3-D position (the central area's).
      if (++locate_tries_ > 4) {
        finish(EventKind::goal_failed, "the object never came into the central area", -1);
        return;
      }
      // Look again once the head has moved there.
      joints_.move_head(head_motion_, state, state[joints_.pan].position + o.saccade_pan,
                        state[joints_.tilt].position + o.saccade_tilt, saccade_s_);
      return;
    }
    target_root_ = Eigen::Vector3d(o.position_root[0], o.position_root[1], o.position_root[2]);
    start_ = true;
    enter(Phase::fixating);
  }

  void observe(const PerceptSet& seen, std::span<const JointState> state) noexcept {
    double arm[kArm] = {0, 0, 0};
    joints_.arm_now(state, arm);
    Eigen::Vector3d predicted;
    double jac[9] = {};
    if (flow_) {
      // The hand tracker's outline of the moving arm: the hand's centre in
      // 3-D wherever it is in view (the frame's 3-D image), no saccade.
      if (!predict_hand(host_->map(reverse_), model_, arm, seen.head_pan, seen.head_tilt, predicted, jac)) {
        // No motion will help: there is nowhere to look for the hand.
        finish(EventKind::goal_failed, "the reverse network does not cover the arm's pose", last_error_);
        return;
      }
      Eigen::Vector3d at;
      if (!flow_hand(seen.hand, model_.intrinsics, predicted, hand_tip_m_, hand_radius_m_, at)) {
        if (look_tries_ < 2) {
          // Optical flow sees what moves: a small motion of the arm (0.04
          // rad a joint), a look again, and the same motion back.
          const double sign = look_tries_++ == 0 ? 1.0 : -1.0;
          double q[kArm] = {0, 0, 0};
          for (int i = 0; i < kArm; ++i) q[i] = arm[i] + sign * (i % 2 == 0 ? 0.04 : -0.04);
          joints_.clamp_arm(q);
          arm_motion_.start(arm, q, kArm, correct_s_);
          enter(Phase::correcting);
          return;
        }
        finish(EventKind::goal_failed,
               !seen.hand.found       ? "the hand tracker sees nothing moving as the arm"
               : seen.hand.outline < 3 ? "the hand tracker has no outline of the arm (no 3-D image there)"
                                       : "the hand tracker sees no hand where the reverse network puts it",
               last_error_);
        return;
      }
      correct(seen, arm, at, to_root(model_, seen.head_pan, seen.head_tilt, at), jac);
      return;
    }
    const int hand = find_hand(seen, arm, predicted, jac);
    if (hand >= 0 && !seen.items[static_cast<std::size_t>(hand)].has_position && look_tries_ < 2) {
      // The hand is in view but outside the central area: saccade to it for
      // its 3-D position (the target's is known in the root frame).
      ++look_tries_;
      const Percept& h = seen.items[static_cast<std::size_t>(hand)];
      joints_.move_head(head_motion_, state, state[joints_.pan].position + h.saccade_pan,
                        state[joints_.tilt].position + h.saccade_tilt, saccade_s_);
      enter(Phase::looking);
      return;
    }
    if (hand < 0 || !seen.items[static_cast<std::size_t>(hand)].has_position) {
      finish(EventKind::goal_failed,
             hand < 0 ? "the hand is not in view where the reverse network puts it"
                      : "the hand is not in the central area (no 3-D position)",
             last_error_);
      return;
    }
    const Percept& h = seen.items[static_cast<std::size_t>(hand)];
    correct(seen, arm, Eigen::Vector3d(h.position[0], h.position[1], h.position[2]),
            Eigen::Vector3d(h.position_root[0], h.position_root[1], h.position_root[2]), jac);
  }

  /// The hand seen at `hand_gaze` (gaze space; `hand_root`, the root
  /// frame's) with the arm at `arm`: done within the tolerance, else the
  /// next correction through the reverse network's Jacobian `jac`.
  void correct(const PerceptSet& seen, const double* arm, const Eigen::Vector3d& hand_gaze,
               const Eigen::Vector3d& hand_root, double* jac) noexcept {
    hand_root_ = hand_root;
    if (learn_) learn(arm, hand_gaze, seen.head_pan, seen.head_tilt);
    const Eigen::Vector3d target_gaze = to_gaze(model_, seen.head_pan, seen.head_tilt, target_root_);
    const Eigen::Vector3d e = target_gaze - hand_gaze;
    last_error_ = e.norm();
    if (open_loop_error_ < 0) open_loop_error_ = last_error_;
    progress_ = 0.5 + 0.5 * std::min(1.0, static_cast<double>(corrections_) /
                                               std::max(1, max_corrections_));
    if (last_error_ <= tolerance_goal_) {
      finish(EventKind::goal_done, "reached", last_error_);
      return;
    }
    // Corrections a joint's limit cuts short that gain nothing (less than
    // a tenth): twice in a row, and the limit is what holds the hand.
    const bool limited = limited_joint_ >= 0;
    held_ = limited && best_error_ >= 0 && last_error_ > 0.9 * best_error_ ? held_ + 1 : 0;
    if (corrections_ >= max_corrections_ || held_ >= 2) {
      if (limited && best_error_ >= 0) {
        // The best pose seen, its hand as the eye measured it.
        unreachable(target_root_ - best_error_root_, std::min(best_error_, last_error_),
                    held_ >= 2 ? "the corrections are held at a joint's limit"
                               : "not within tolerance after the corrections",
                    limited_joint_);
        return;
      }
      finish(EventKind::goal_failed, "not within tolerance after the corrections", last_error_);
      return;
    }
    // A correction that made the error worse was too long a step (the
    // learned Jacobian is off there): go back to the best pose seen and
    // take half the step from it.
    const double* base = arm;
    Eigen::Vector3d e_step = e;
    if (best_error_ >= 0 && last_error_ >= best_error_) {
      step_scale_ *= 0.5;
      base = best_arm_.data();
      const Eigen::Matrix3d to_gaze_rotation =
          left_camera_in_root(model_, seen.head_pan, seen.head_tilt).linear().transpose();
      e_step = to_gaze_rotation * best_error_root_;
      Eigen::Vector3d at_best;
      if (!predict_hand(host_->map(reverse_), model_, base, seen.head_pan, seen.head_tilt, at_best, jac)) {
        finish(EventKind::goal_failed, "the reverse network does not cover the best pose", best_error_);
        return;
      }
    } else {
      best_error_ = last_error_;
      best_error_root_ = target_root_ - hand_root_;
      for (int i = 0; i < kArm; ++i) best_arm_[static_cast<std::size_t>(i)] = arm[i];
    }
    // Damped least squares on d(hand in gaze space)/d(j1 j2 j3).
    Eigen::Matrix3d jacobian;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) jacobian(r, c) = jac[r + c * 3];
    const Eigen::Matrix3d normal =
        jacobian.transpose() * jacobian + damping_ * damping_ * Eigen::Matrix3d::Identity();
    Eigen::Vector3d dq = normal.ldlt().solve(jacobian.transpose() * e_step) * (gain_ * step_scale_);
    if (!dq.allFinite()) {
      finish(EventKind::goal_failed, "the reverse network's Jacobian is singular", last_error_);
      return;
    }
    const double biggest = dq.cwiseAbs().maxCoeff();
    if (biggest > max_step_) dq *= max_step_ / biggest;
    double q[kArm] = {0, 0, 0};
    for (int i = 0; i < kArm; ++i) q[i] = base[i] + dq(i);
    // A correction the joint limits cut short: the target may be beyond
    // them (said in the reply when the loop ends short of it).
    limited_joint_ = -1;
    for (int i = 0; i < kArm; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (q[i] < joints_.arm_min[k] || q[i] > joints_.arm_max[k]) limited_joint_ = i;
    }
    joints_.clamp_arm(q);
    arm_motion_.start(arm, q, kArm, correct_s_);
    ++corrections_;
    look_tries_ = 0;
    enter(Phase::correcting);
  }

  /// Where the eye saw the hand at these joints and this head: a sample
  /// for each network (both or neither: a full queue drops the pair).
  void learn(const double* arm, const Eigen::Vector3d& hand_gaze, double pan, double tilt) noexcept {
    const double fx[5] = {hand_gaze.x(), hand_gaze.y(), hand_gaze.z(), pan, tilt};
    const Eigen::Vector3d visual = gaze_to_visual(model_, pan, tilt, hand_gaze);
    if (host_->submit(forward_, fx, std::span<const double>(arm, kArm)) &&
        host_->submit(reverse_, std::span<const double>(arm, kArm),
                      std::span<const double>(visual.data(), 3)))
      ++learned_;
  }

  /// Fails the goal for a target beyond the joint limits: `gap` from the
  /// nearest reachable point `nearest` (root frame). `loop`: the closed
  /// loop's reason, with the joint its corrections were held at, or ""
  /// before any motion (the joints at their limits are nearest_'s).
  void unreachable(const Eigen::Vector3d& nearest, double gap, const char* loop, int joint) noexcept {
    Event e = goal_event(EventKind::goal_failed, ticket_, kind_,
                         loop[0] != '\0' ? loop : "the target is outside the arm's reach", hand_root_.data());
    e.value = loop[0] != '\0' ? last_error_ : -1;
    if (loop[0] != '\0') {
      e.add_text(": error ");
      append_number(e, last_error_ * 1000, 2);
      e.add_text(" mm, ");
      append_number(e, corrections_, 0);
      e.add_text(" corrections; outside the arm's reach");
    }
    e.add_text(": ");
    append_number(e, gap * 1000, 1);
    e.add_text(loop[0] != '\0' ? " mm from the nearest point reached (" : " mm from the nearest point the joints reach (");
    for (int i = 0; i < 3; ++i) {
      if (i > 0) e.add_text(", ");
      append_number(e, nearest(i), 3);
    }
    e.add_text(") m, ");
    bool first = true;
    for (int i = 0; i < kArm; ++i) {
      const int lim = joint >= 0 ? (i == joint ? 1 : 0) : nearest_.at_limit(joints_, i);
      if (lim == 0) continue;
      if (!first) e.add_text(" and ");
      first = false;
      e.add_text(joints_.arm_name[static_cast<std::size_t>(i)].data());
    }
    e.add_text(" at a limit");
    if (contacts_ > 0 || detoured_) {
      e.add_text(", ");
      append_number(e, contacts_, 0);
      e.add_text(contacts_ == 1 ? " contact" : " contacts");
    }
    (void)host_->emit(e);
    idle();
  }

  /// The workspace survey's reply: the hand's extent over the joint
  /// limits (root frame), its distance from the shoulder, and how many
  /// grid poses the reverse network covers (value: their fraction).
  void report_workspace() noexcept {
    const int n = survey_.poses(), covered = survey_.covered();
    if (covered == 0) {
      finish(EventKind::goal_failed, "the reverse network knows none of the joints' range (within workspace_confidence_m)", -1);
      return;
    }
    Event e = goal_event(EventKind::goal_done, ticket_, kind_, "");
    e.set_text("workspace: ");
    const char* axis[3] = {"x ", ", y ", ", z "};
    for (int i = 0; i < 3; ++i) {
      e.add_text(axis[i]);
      append_number(e, survey_.low()(i), 3);
      e.add_text("..");
      append_number(e, survey_.high()(i), 3);
    }
    e.add_text(" m (root frame), ");
    append_number(e, survey_.nearest(), 3);
    e.add_text("..");
    append_number(e, survey_.farthest(), 3);
    e.add_text(" m from the shoulder; the reverse network knows ");
    append_number(e, covered, 0);
    e.add_text(" of ");
    append_number(e, n, 0);
    e.add_text(" poses (");
    append_number(e, survey_.steps(), 0);
    e.add_text(" a joint over its limits)");
    e.value = static_cast<double>(covered) / n;
    (void)host_->emit(e);
    idle();
  }

  /// The goal has had its answer: no motion, no phase.
  void idle() noexcept {
    phase_ = Phase::idle;
    progress_ = 0;
    arm_motion_.stop();
    head_motion_.stop();
  }

  /// The goal's end; with `why_no_path`, what the detour search met.
  void finish(EventKind kind, const char* why, double error, bool why_no_path = false) noexcept {
    Event e = goal_event(kind, ticket_, kind_, why, hand_root_.data());
    e.value = error;
    if (error >= 0) {
      e.add_text(": error ");
      append_number(e, error * 1000, 2);
      e.add_text(" mm");
      if (open_loop_error_ >= 0) {
        e.add_text(", open loop ");
        append_number(e, open_loop_error_ * 1000, 2);
        e.add_text(" mm, ");
        append_number(e, corrections_, 0);
        e.add_text(" corrections");
      }
    }
    if (why_no_path) {
      // Why: where the candidates' paths met an estimate.
      e.add_text(" (of ");
      append_number(e, planner_.tried(), 0);
      e.add_text(" via points, ");
      append_number(e, planner_.blocked_first(), 0);
      e.add_text(" met one on the way from where the arm is, ");
      append_number(e, planner_.blocked_second(), 0);
      e.add_text(" on the way to the target; the target pose's clearance ");
      append_number(e, planner_.goal_clearance() * 1000, 1);
      e.add_text(backoff_ == Backoff::used        ? " mm; from a back-off)"
                 : backoff_ == Backoff::no_pose   ? " mm; no back-off: no free pose straight off it)"
                 : backoff_ == Backoff::no_line   ? " mm; no back-off: the way there does not leave at once)"
                                                  : " mm)");
    }
    if (contacts_ > 0 || detoured_) {
      e.add_text(", ");
      append_number(e, contacts_, 0);
      e.add_text(contacts_ == 1 ? " contact" : " contacts");
      if (detoured_) e.add_text(", detoured");
    }
    if (learned_ > 0) {
      e.add_text(", ");
      append_number(e, learned_, 0);
      e.add_text(learned_ == 1 ? " sample learned" : " samples learned");
    }
    (void)host_->emit(e);
    idle();
  }

  std::string forward_name_, reverse_name_;
  double move_s_ = 2, saccade_s_ = 0.4, correct_s_ = 0.4, settle_s_ = 0.25, tolerance_ = 0.005;
  double timeout_s_ = 20, gain_ = 0.8, damping_ = 0.01, max_step_ = 0.15, hand_radius_px_ = 80,
         hand_radius_m_ = 0.04;
  int max_corrections_ = 12;
  bool home_given_ = false;
  std::array<double, kArm> home_{};
  ArmHead joints_;
  BehaviourHost* host_ = nullptr;
  StereoModel model_;
  int forward_ = -1, reverse_ = -1;
  Phase phase_ = Phase::idle;
  GoalKind kind_ = GoalKind::reach;
  GoalTicket ticket_;
  double tolerance_goal_ = 0.005, timeout_goal_ = 20, progress_ = 0;
  double open_loop_error_ = -1, last_error_ = -1, best_error_ = -1, step_scale_ = 1;
  std::array<double, kArm> best_arm_{};
  Eigen::Vector3d best_error_root_ = Eigen::Vector3d::Zero();
  int corrections_ = 0, locate_tries_ = 0, look_tries_ = 0;
  // Detours: the arm's description, the planner, the path (start, a via
  // point, the goal), the contacts so far.
  bool detour_ = true, detoured_ = false, plan_started_ = false;
  bool learn_ = false, flow_ = false;
  double hand_tip_m_ = 0.012;
  int learned_ = 0;  // sample pairs this goal handed to the networks
  // What the arm cannot reach: the check before it moves, the workspace
  // survey, whether the last correction was cut short by a joint's limit.
  double unreachable_m_ = 0.01;
  int survey_steps_ = 16;
  double survey_confidence_m_ = 0.02;
  NearestReachable nearest_;
  WorkspaceSurvey survey_;
  bool forward_covers_ = false;
  int limited_joint_ = -1;  // the arm joint the last correction's limit cut short, -1 none
  int held_ = 0;
  ArmModel arm_;
  DetourPlanner::Options plan_;
  DetourPlanner planner_;
  int max_contacts_ = 3, contacts_ = 0;
  std::uint64_t contact_revision_ = 0;
  std::int64_t contact_ns_ = 0;
  enum class Backoff { not_needed, used, no_pose, no_line };
  Backoff backoff_ = Backoff::not_needed;  // the last plan's
  static constexpr int kPathMax = 5;
  /// How much more than clearance_m a back-off leaves (the next segment's
  /// start needs the clearance and its sampling margin).
  static constexpr double kBackoffMargin = 0.015;
  double path_[kPathMax][kArm] = {};
  int path_n_ = 0, path_i_ = 0;  // segments, and the one moving
  double goal_q_[kArm] = {};
  bool start_ = false;
  std::int64_t now_ = 0, phase_start_ns_ = 0, goal_start_ns_ = -1;
  Eigen::Vector3d target_root_ = Eigen::Vector3d::Zero(), hand_root_ = Eigen::Vector3d::Zero();
  MinJerk arm_motion_, head_motion_;
};

}  // namespace
}  // namespace handeye::coordination

HANDEYE_PLUGIN(behaviour, handeye::coordination::Reach, "reach", "0.1.0")
