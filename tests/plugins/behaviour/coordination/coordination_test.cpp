// The hand-eye behaviours' state machines (babble, reach, stop_to_fixate,
// gaze, explore, grasp),
// each plugin on its own against a fake host: the simulated platform's
// geometry as ground truth, ideal servos, percepts made from it, and
// networks that are either exact or deliberately off.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "handeye/saccades.hpp"
#include "handeye/stereo_geometry.hpp"
#include "coordination.hpp"
#include "detour.hpp"
#include "flow_hand.hpp"
#include "kinematics.hpp"
#include "retina.hpp"
#include "saccade_learning.hpp"
#include "sim_robot.hpp"
#include "support/plugin_component.hpp"
#include "support/saccade_count.hpp"

namespace handeye {
namespace {

const sim::SimConfig kSim = sim::default_config();

Eigen::Vector3d hand_of(const double* q) {
  return sim::arm_forward_kinematics(kSim.arm, q[0], q[1], q[2]).hand;
}

// The reverse network, exact: the hand in visual space (the left camera's
// frame with the head at home) for (j1 j2 j3).
class ExactReverse final : public LearnedMap {
 public:
  const MapShape& shape() const noexcept override { return shape_; }
  bool has_jacobian() const noexcept override { return true; }
  bool predict(const double* x, double* y, double* conf, double* jac) const noexcept override {
    eval(x, y);
    if (conf != nullptr) conf[0] = conf[1] = conf[2] = 0.001;
    if (jac != nullptr) {
      for (int c = 0; c < 3; ++c) {
        double xp[3], yp[3], ym[3];
        std::memcpy(xp, x, sizeof xp);
        xp[c] += 1e-6;
        eval(xp, yp);
        xp[c] -= 2e-6;
        eval(xp, ym);
        for (int r = 0; r < 3; ++r) jac[r + c * 3] = (yp[r] - ym[r]) / 2e-6;
      }
    }
    return true;
  }
  LearnerStats stats() const override { return {}; }

 private:
  static void eval(const double* x, double* y) noexcept {
    const Eigen::Vector3d g = left_camera_in_root(kSim.stereo, 0, 0).inverse() * hand_of(x);
    y[0] = g.x();
    y[1] = g.y();
    y[2] = g.z();
  }
  MapShape shape_{{"j1", "j2", "j3"}, {"x", "y", "z"}};
};

// The exact reverse network, altered: its predictions shifted by `bias`
// (visual space), its Jacobian scaled by `jacobian_scale` (corrections
// through it too long by 1/scale where scale < 1), and, with `bound` > 0,
// unsure of the hand by `bound` (m) on every axis.
struct Alterations {
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();
  double jacobian_scale = 1.0;
  double bound = 0.0;
};
class AlteredReverse final : public LearnedMap {
 public:
  explicit AlteredReverse(Alterations a) : a_(std::move(a)) {}
  const MapShape& shape() const noexcept override { return exact_.shape(); }
  bool has_jacobian() const noexcept override { return true; }
  bool predict(const double* x, double* y, double* conf, double* jac) const noexcept override {
    const bool ok = exact_.predict(x, y, conf, jac);
    for (int i = 0; i < 3; ++i) y[i] += a_.bias(i);
    if (jac != nullptr)
      for (int i = 0; i < 9; ++i) jac[i] *= a_.jacobian_scale;
    if (conf != nullptr && a_.bound > 0) conf[0] = conf[1] = conf[2] = a_.bound;
    return ok;
  }
  LearnerStats stats() const override { return {}; }

 private:
  ExactReverse exact_;
  Alterations a_;
};

// The forward network: inverse kinematics, plus an offset per joint (a
// network that is off by that much). `within_limits`: the solution kept
// within the platform's joint limits (a network trained on poses within
// them answers a target beyond them near the edge, not with a folded arm).
class Forward final : public LearnedMap {
 public:
  explicit Forward(double offset, bool within_limits = false) : offset_(offset), within_(within_limits) {}
  const MapShape& shape() const noexcept override { return shape_; }
  bool has_jacobian() const noexcept override { return false; }
  bool predict(const double* x, double* y, double*, double*) const noexcept override {
    const Eigen::Vector3d root =
        left_camera_in_root(kSim.stereo, x[3], x[4]) * Eigen::Vector3d(x[0], x[1], x[2]);
    double q[3] = {0.0, 0.6, -1.2};
    for (int it = 0; it < 100; ++it) {
      const Eigen::Vector3d e = root - hand_of(q);
      Eigen::Matrix3d J;
      for (int j = 0; j < 3; ++j) {
        double d[3] = {q[0], q[1], q[2]};
        d[j] += 1e-7;
        J.col(j) = (hand_of(d) - hand_of(q)) / 1e-7;
      }
      const Eigen::Vector3d dq = (J.transpose() * J + 1e-6 * Eigen::Matrix3d::Identity())
                                     .ldlt()
                                     .solve(J.transpose() * e);
      for (int j = 0; j < 3; ++j) q[j] += dq(j);
      if (within_)
        for (int j = 0; j < 3; ++j)
          q[j] = std::clamp(q[j], kSim.calibration[static_cast<std::size_t>(j)].min_rad(),
                            kSim.calibration[static_cast<std::size_t>(j)].max_rad());
    }
    for (int j = 0; j < 3; ++j) y[j] = q[j] + offset_;
    return true;
  }
  LearnerStats stats() const override { return {}; }

 private:
  double offset_;
  bool within_;
  MapShape shape_{{"x", "y", "z", "pan", "tilt"}, {"j1", "j2", "j3"}};
};

struct Submitted {
  int network;
  std::vector<double> x, y;
};

class FakeHost final : public BehaviourHost {
 public:
  int find_network(std::string_view name) const override {
    return name == "forward" ? 0 : name == "reverse" ? 1 : -1;
  }
  const StereoModel* stereo_model() const override { return model != nullptr ? model : &kSim.stereo; }
  bool network_shape(int n, int& inputs, int& outputs) const override {
    if (n != 1 || reverse_inputs < 0) return false;
    inputs = reverse_inputs;
    outputs = 3;
    return true;
  }
  const PerceptSet& percepts() const noexcept override { return percepts_; }
  const TouchState& touch() const noexcept override { return touch_; }
  const ObstacleSet& obstacles() const noexcept override { return obstacles_; }
  const LearnedMap* map(int n) const noexcept override { return n == 0 ? forward : n == 1 ? reverse : nullptr; }
  bool submit(int n, std::span<const double> x, std::span<const double> y) noexcept override {
    submitted.push_back({n, {x.begin(), x.end()}, {y.begin(), y.end()}});
    return true;
  }
  bool emit(Event& e) noexcept override {
    events.push_back(e);
    return true;
  }
  void gripper(bool close) noexcept override { gripper_commands.push_back(close); }
  bool gripper_closed() const noexcept override {
    return gripper_works && !gripper_commands.empty() && gripper_commands.back();
  }
  bool request(const Goal& g) noexcept override {
    requested.push_back(g);
    return true;
  }
  void cancel_others(const char* why) noexcept override { cancelled.push_back(why); }
  bool learned_saccades(const SaccadeMap& m) noexcept override {
    maps.push_back(m);
    return true;
  }

  const LearnedMap* forward = nullptr;
  const LearnedMap* reverse = nullptr;
  const StereoModel* model = nullptr;  // what behaviours are told (null: the truth)
  int reverse_inputs = -1;             // the reverse network's configured inputs (-1: not said)
  std::vector<SaccadeMap> maps;
  PerceptSet percepts_;
  TouchState touch_;
  ObstacleSet obstacles_;
  void add_obstacle(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
    ObstacleSet::Capsule& c = obstacles_.items[obstacles_.count++];
    for (int i = 0; i < 3; ++i) {
      c.a[i] = a(i);
      c.b[i] = b(i);
    }
    c.radius = radius;
    ++obstacles_.revision;
  }
  std::vector<Submitted> submitted;
  std::vector<Event> events;
  std::vector<std::string> cancelled;
  std::vector<bool> gripper_commands;
  bool gripper_works = true;
  std::vector<Goal> requested;
  int count(EventKind k) const {
    int n = 0;
    for (const Event& e : events) n += e.kind == k ? 1 : 0;
    return n;
  }
  const Event* last(EventKind k) const {
    for (auto it = events.rbegin(); it != events.rend(); ++it)
      if (it->kind == k) return &*it;
    return nullptr;
  }
};

JointLayout platform_layout() {
  std::vector<JointInfo> j;
  const char* names[5] = {"J1", "J2", "J3", "pan", "tilt"};
  const JointRole roles[5] = {JointRole::arm, JointRole::arm, JointRole::arm, JointRole::head_pan,
                              JointRole::head_tilt};
  for (int i = 0; i < 5; ++i) {
    const auto& c = kSim.calibration[static_cast<std::size_t>(i)];
    j.push_back({names[i], c.min_rad(), c.max_rad(), 3.0, roles[i]});
  }
  return JointLayout(std::move(j));
}

// The outline the hand tracker gives of a forearm from `elbow` to `hand`
// (root frame) of radius r, round at the hand, seen with the head at (pan,
// tilt): its silhouette's points in 3-D, in order, and their pixels.
HandView forearm_outline(const Eigen::Vector3d& elbow, const Eigen::Vector3d& hand, double r, double pan,
                         double tilt) {
  const Eigen::Isometry3d to_gaze = left_camera_in_root(kSim.stereo, pan, tilt).inverse();
  const Eigen::Vector3d e = to_gaze * elbow, h = to_gaze * hand;
  const Eigen::Vector3d a = (h - e).normalized();
  const Eigen::Vector3d side = a.cross(h.normalized()).normalized();       // across the view, across the arm
  const Eigen::Vector3d along = h.normalized().cross(side).normalized();   // across the view, along the arm
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 6; ++i) pts.push_back(e + (h - e) * (i / 6.0) + r * side);
  for (int i = 1; i < 16; ++i) {
    const double t = M_PI * i / 16;
    pts.push_back(h + r * (std::cos(t) * side + std::sin(t) * (along.dot(a) >= 0 ? along : -along)));
  }
  for (int i = 6; i >= 0; --i) pts.push_back(e + (h - e) * (i / 6.0) - r * side);
  HandView v;
  v.found = true;
  v.features = 20;
  for (const Eigen::Vector3d& p : pts) {
    double u = 0, w = 0;
    project(kSim.stereo.intrinsics, p, u, w);
    v.vertex[static_cast<std::size_t>(v.outline++)] = {static_cast<float>(u), static_cast<float>(w),
                                                       static_cast<float>(p.x()), static_cast<float>(p.y()),
                                                       static_cast<float>(p.z()), 0.0f};
  }
  return v;
}

// The world around one behaviour: ideal servos (the joints are where they
// were commanded), and every 50 ms a frame's percepts: the hand's ball, in
// the central area (with 3-D) within 60 px of the centre, else in an inner
// cell whose saccade is the head motion that fixates it.
struct Rig {
  ComponentPtr component;
  Behaviour* b = nullptr;
  FakeHost host;
  JointLayout layout = platform_layout();
  std::vector<JointState> state = std::vector<JointState>(5);
  std::vector<double> target = std::vector<double>(5);
  std::int64_t now = 0;
  std::uint64_t cycle = 0;
  bool see_hand = true;
  double saccade_gain = 1.0;  // the inner cells' saccade against the exact one
  // Within clip_px of the image's edge a percept is clipped, and its image
  // position is clip_bias_px off towards the image's centre (the visible
  // part's centroid).
  double clip_px = 0, clip_bias_px = 0;
  std::array<bool, 5> stuck{};  // a joint that does not follow its target (a link held)

  explicit Rig(const std::string& plugin, const std::vector<std::pair<std::string, std::string>>& params = {}) {
    component = test::make_component(plugin);
    b = component->as_behaviour();
    Params p("p");
    for (const auto& [k, v] : params) p.add_scalar(k, v, "test");
    EXPECT_TRUE(component->on_configure(p).ok());
    EXPECT_TRUE(b->bind(layout).ok());
    const double start[5] = {0.0, 0.6, -1.4, 0.0, 0.75};
    for (int i = 0; i < 5; ++i) state[static_cast<std::size_t>(i)].position = target[static_cast<std::size_t>(i)] = start[i];
  }
  Result attach() { return b->attach(host); }

  std::vector<Eigen::Vector3d> objects;  // more salient balls in the world (root frame)
  bool outline_hand = false;  // the hand tracker's outline of the forearm in each frame


  void frame() {
    PerceptSet& p = host.percepts_;
    p.sequence += 1;
    p.stamp_ns = now;
    p.head_pan = state[3].position;
    p.head_tilt = state[4].position;
    p.count = 0;
    if (see_hand) {
      const double q[3] = {state[0].position, state[1].position, state[2].position};
      add_percept(hand_of(q));
    }
    for (const Eigen::Vector3d& o : objects) add_percept(o);
    p.hand = {};
    if (outline_hand) {
      const sim::ArmPose pose =
          sim::arm_forward_kinematics(kSim.arm, state[0].position, state[1].position, state[2].position);
      p.hand = forearm_outline(pose.elbow, pose.hand, kSim.arm.touch_radius, p.head_pan, p.head_tilt);
    }
  }
  void add_percept(const Eigen::Vector3d& root) {
    PerceptSet& p = host.percepts_;
    if (p.count >= PerceptSet::kMax) return;
    const Eigen::Vector3d g = left_camera_in_root(kSim.stereo, p.head_pan, p.head_tilt).inverse() * root;
    double u = 0, v = 0;
    const CameraIntrinsics& k = kSim.stereo.intrinsics;
    if (!project(k, g, u, v) || u < 0 || v < 0 || u >= k.width || v >= k.height) return;
    Percept& s = p.items[static_cast<std::size_t>(p.count)];
    s = Percept{};
    s.u = u;
    s.v = v;
    if (std::min({u, v, k.width - u, k.height - v}) < clip_px) {
      s.clipped = true;
      const double d = std::hypot(k.cx - u, k.cy - v);
      s.u += clip_bias_px * (k.cx - u) / d;
      s.v += clip_bias_px * (k.cy - v) / d;
    }
    s.size_px = 20;
    if (std::hypot(u - k.cx, v - k.cy) < 60) {
      s.area = RetinaArea::central;
      s.has_position = true;
      // The eye places it in the root frame with the model it was given.
      const Eigen::Vector3d seen_root =
          host.model != nullptr ? left_camera_in_root(*host.model, p.head_pan, p.head_tilt) * g : root;
      for (int i = 0; i < 3; ++i) {
        s.position[i] = g(i);
        s.position_root[i] = seen_root(i);
      }
    } else {
      s.area = RetinaArea::inner;
      s.cell = 0;
      double pan = 0, tilt = 0;
      if (fixation(kSim.stereo, root, p.head_pan, p.head_tilt, pan, tilt)) {
        s.saccade_pan = saccade_gain * (pan - p.head_pan);
        s.saccade_tilt = saccade_gain * (tilt - p.head_tilt);
      }
    }
    p.count += 1;
  }

  // One 1 ms cycle: the behaviour, then the servos.
  ReturnType step() {
    if (cycle % 50 == 0) frame();
    const CycleContext ctx{now, 1'000'000, cycle};
    const ReturnType rc = b->update(ctx, state, target);
    for (std::size_t j = 0; j < 5; ++j) {
      const JointInfo& info = layout.joints()[j];
      const double to = stuck[j] ? state[j].position
                                 : std::clamp(target[j], info.min_position, info.max_position);
      state[j].velocity = (to - state[j].position) / 1e-3;
      state[j].position = to;
    }
    now += 1'000'000;
    ++cycle;
    return rc;
  }
  /// Runs until `done` or `seconds` of cycles.
  void run(double seconds, const std::function<bool()>& done) {
    for (int i = 0; i < static_cast<int>(seconds * 1000) && !done(); ++i) ASSERT_EQ(step(), ReturnType::ok);
  }
  Eigen::Vector3d hand() const {
    const double q[3] = {state[0].position, state[1].position, state[2].position};
    return hand_of(q);
  }
};

Goal reach_goal(const Eigen::Vector3d& p, double tolerance = 0.003) {
  Goal g;
  g.kind = GoalKind::reach;
  std::strcpy(g.ticket.client, "test");
  g.ticket.request_id = 7;
  for (int i = 0; i < 3; ++i) g.target[i] = p(i);
  g.tolerance = tolerance;
  g.timeout_s = 30;
  return g;
}

Eigen::Vector3d reachable_target() {
  const double q[3] = {0.15, 0.35, -1.1};
  return hand_of(q);
}

// ---- reach -------------------------------------------------------------------

TEST(Reach, OpenLoopWithAnExactForwardNetworkIsWithinTolerance) {
  Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}});
  ExactReverse rev;
  Forward fwd(0.0);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  ASSERT_TRUE(r.b->accepts(GoalKind::reach) && r.b->accepts(GoalKind::home));
  ASSERT_FALSE(r.b->accepts(GoalKind::babble));
  const Eigen::Vector3d t = reachable_target();
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  EXPECT_TRUE(r.b->status().busy);
  EXPECT_NE(r.b->on_goal(reach_goal(t)), nullptr) << "a second goal while reaching is refused";
  r.run(10, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_EQ(done->ticket.request_id, 7u);
  EXPECT_LT((r.hand() - t).norm(), 0.003);
  EXPECT_NE(std::string(done->text).find("open loop"), std::string::npos) << done->text;
}

TEST(Reach, ClosedLoopCorrectsAForwardNetworkThatIsOff) {
  Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}, {"correct_s", "0.2"}});
  ExactReverse rev;
  Forward fwd(0.05);  // every joint 0.05 rad off: centimetres at the hand
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  const Eigen::Vector3d t = reachable_target();
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  r.run(20, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_LT((r.hand() - t).norm(), 0.003) << done->text;
  const std::string text = done->text;
  const double open_loop_mm = std::atof(text.c_str() + text.find("open loop ") + 10);
  EXPECT_GT(open_loop_mm, 5.0) << "the open loop alone is off: " << text;
  EXPECT_EQ(text.find(" 0 corrections"), std::string::npos) << text;
}

TEST(Reach, LearningWhileReachingHandsEachViewOfTheHandToBothNetworks) {
  for (const bool learn : {false, true}) {
    Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}, {"correct_s", "0.2"},
                    {"learn_while_reaching", learn ? "true" : "false"}});
    ExactReverse rev;
    Forward fwd(0.05);
    r.host.forward = &fwd;
    r.host.reverse = &rev;
    ASSERT_TRUE(r.attach().ok());
    const Eigen::Vector3d t = reachable_target();
    ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
    r.run(20, [&] { return !r.b->status().busy; });
    const Event* done = r.host.last(EventKind::goal_done);
    ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
    const std::string text = done->text;
    if (!learn) {
      EXPECT_TRUE(r.host.submitted.empty()) << "learn_while_reaching is off by default";
      EXPECT_EQ(text.find("learned"), std::string::npos) << text;
      continue;
    }
    // One pair per view of the hand: after the open loop and each correction.
    const int corrections = std::atoi(text.c_str() + text.find(" mm, ", text.find("open loop")) + 5);
    ASSERT_GT(corrections, 0) << text;
    ASSERT_EQ(r.host.submitted.size(), 2u * static_cast<std::size_t>(corrections + 1)) << text;
    EXPECT_NE(text.find(std::to_string(corrections + 1) + " samples learned"), std::string::npos) << text;
    for (std::size_t i = 0; i < r.host.submitted.size(); i += 2) {
      const Submitted& f = r.host.submitted[i];
      const Submitted& v = r.host.submitted[i + 1];
      ASSERT_EQ(f.network, 0);
      ASSERT_EQ(v.network, 1);
      ASSERT_EQ(f.x.size(), 5u);
      ASSERT_EQ(v.x.size(), 3u);
      // forward: (hand in gaze space, pan, tilt) -> joints; reverse:
      // joints -> hand in visual space, the same point.
      for (int k = 0; k < 3; ++k) EXPECT_EQ(f.y[static_cast<std::size_t>(k)], v.x[static_cast<std::size_t>(k)]);
      const Eigen::Vector3d gaze(f.x[0], f.x[1], f.x[2]);
      const Eigen::Vector3d visual_of_gaze =
          left_camera_in_root(kSim.stereo, 0, 0).inverse() * left_camera_in_root(kSim.stereo, f.x[3], f.x[4]) * gaze;
      // The hand was where the eye saw it, at those joints.
      const double q[3] = {v.x[0], v.x[1], v.x[2]};
      const Eigen::Vector3d seen(v.y[0], v.y[1], v.y[2]);
      const Eigen::Vector3d truth = left_camera_in_root(kSim.stereo, 0, 0).inverse() * hand_of(q);
      EXPECT_LT((seen - visual_of_gaze).norm(), 1e-12) << "sample " << i / 2;
      EXPECT_LT((seen - truth).norm(), 1e-9) << "sample " << i / 2;
    }
  }
}

TEST(FlowHand, TheHandsCentreIsAtTheForearmOutlinesRoundEnd) {
  const double q[3] = {0.15, 0.35, -1.1};
  const sim::ArmPose pose = sim::arm_forward_kinematics(kSim.arm, q[0], q[1], q[2]);
  for (const double pan : {-0.2, 0.0, 0.25}) {
    const double tilt = 0.8;
    const HandView v = forearm_outline(pose.elbow, pose.hand, 0.012, pan, tilt);
    const Eigen::Vector3d truth = left_camera_in_root(kSim.stereo, pan, tilt).inverse() * pose.hand;
    Eigen::Vector3d at;
    // The reverse network 15 mm off, towards the elbow or beside the hand.
    const Eigen::Vector3d towards_elbow =
        (left_camera_in_root(kSim.stereo, pan, tilt).inverse() * pose.elbow - truth).normalized();
    for (const Eigen::Vector3d& off : {Eigen::Vector3d(0.01, -0.01, 0.005), Eigen::Vector3d(0.015 * towards_elbow)}) {
      ASSERT_TRUE(coordination::flow_hand(v, kSim.stereo.intrinsics, truth + off, 0.012, 0.04, at)) << pan;
      EXPECT_LT((at - truth).norm(), 2e-3) << "pan " << pan << ": " << (at - truth).transpose();
    }
    // Nothing within radius_m of the prediction: no hand.
    EXPECT_FALSE(coordination::flow_hand(v, kSim.stereo.intrinsics, truth + Eigen::Vector3d(0.1, 0, 0), 0.012, 0.04, at));
  }
  HandView none;
  Eigen::Vector3d at;
  EXPECT_FALSE(coordination::flow_hand(none, kSim.stereo.intrinsics, Eigen::Vector3d(0, 0, 0.5), 0.012, 0.04, at));
}

TEST(Reach, WithHandFlowTheLoopClosesOnTheTrackersOutlineAndMovesToSeeIt) {
  Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}, {"correct_s", "0.2"}, {"hand", "flow"}});
  ExactReverse rev;
  Forward fwd(0.05);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  r.see_hand = false;  // nothing salient: the ball is not in the gripper
  r.outline_hand = true;
  ASSERT_TRUE(r.attach().ok());
  const Eigen::Vector3d t = reachable_target();
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  r.run(20, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_LT((r.hand() - t).norm(), 0.003) << done->text;
  EXPECT_EQ(std::string(done->text).find(" 0 corrections"), std::string::npos) << done->text;
  // Without the tracker's outline: two small motions to be seen, then it
  // fails saying why.
  Rig blind("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}, {"correct_s", "0.2"}, {"hand", "flow"}});
  blind.host.forward = &fwd;
  blind.host.reverse = &rev;
  blind.see_hand = false;
  ASSERT_TRUE(blind.attach().ok());
  ASSERT_EQ(blind.b->on_goal(reach_goal(t)), nullptr);
  std::vector<std::array<double, 3>> rests;  // where the arm settles before each look
  std::string phase;
  blind.run(20, [&] {
    const std::string now = blind.b->status().phase;
    if (now == "settling" && phase != "settling")
      rests.push_back({blind.state[0].position, blind.state[1].position, blind.state[2].position});
    phase = now;
    return !blind.b->status().busy;
  });
  const Event* failed = blind.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr);
  EXPECT_NE(std::string(failed->text).find("the hand tracker sees nothing moving"), std::string::npos) << failed->text;
  ASSERT_EQ(rests.size(), 3u) << "the open loop and two small motions";
  for (std::size_t i = 1; i < rests.size(); ++i)
    for (int j = 0; j < 3; ++j)
      EXPECT_NEAR(std::abs(rests[i][static_cast<std::size_t>(j)] - rests[i - 1][static_cast<std::size_t>(j)]), 0.04,
                  1e-6) << "0.04 rad a joint, and back";
  // Without a reverse model there is nowhere to look: it fails at once,
  // with no motion to be seen.
  Rig uncovered("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}, {"correct_s", "0.2"}, {"hand", "flow"}});
  uncovered.host.forward = &fwd;
  uncovered.see_hand = false;
  uncovered.outline_hand = true;
  ASSERT_TRUE(uncovered.attach().ok());
  ASSERT_EQ(uncovered.b->on_goal(reach_goal(t)), nullptr);
  int settles = 0;
  phase.clear();
  uncovered.run(20, [&] {
    const std::string now = uncovered.b->status().phase;
    if (now == "settling" && phase != "settling") ++settles;
    phase = now;
    return !uncovered.b->status().busy;
  });
  const Event* uncovered_failed = uncovered.host.last(EventKind::goal_failed);
  ASSERT_NE(uncovered_failed, nullptr);
  EXPECT_NE(std::string(uncovered_failed->text).find("the reverse network does not cover the arm's pose"),
            std::string::npos)
      << uncovered_failed->text;
  EXPECT_EQ(settles, 1) << "the open loop alone";
  // A bad hand is refused by name.
  Rig bad("reach", {});
  Params p("p");
  p.add_scalar("hand", "glove", "test");
  const Result res = bad.component->on_configure(p);
  EXPECT_FALSE(res.ok());
  EXPECT_NE(res.message().find("'glove' is not ball or flow"), std::string::npos) << res.message();
}

TEST(Reach, ACorrectionThatMakesItWorseIsTakenBackAndHalved) {
  // The learned Jacobian a third of the true one: every correction is three
  // times too long, and without the step control the error grows.
  Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}, {"correct_s", "0.2"}, {"gain", "1.0"}});
  AlteredReverse rev({.jacobian_scale = 0.3});
  Forward fwd(0.05);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  const Eigen::Vector3d t = reachable_target();
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  r.run(30, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_LT((r.hand() - t).norm(), 0.003) << done->text;
}

TEST(Reach, TellsTheHandFromAnObjectBehindItIn3D) {
  // The reverse network puts the hand 12 mm to the side of where it is,
  // and a ball lies 8 cm deeper on just that line of sight. In the image
  // the ball is where the hand is predicted and the hand 20 px away; in 3-D
  // the hand is 12 mm from the prediction and the ball 8 cm.
  Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}, {"correct_s", "0.2"}});
  const Eigen::Vector3d bias(0.012, 0, 0);
  AlteredReverse rev({.bias = bias});
  Forward fwd(0.05);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  const Eigen::Vector3d t = reachable_target();
  // The head as reach's fixation leaves it, and the ball on the line of
  // sight through the biased prediction of a hand at the target.
  double pan = 0, tilt = 0;
  ASSERT_TRUE(fixation(kSim.stereo, t, r.state[3].position, r.state[4].position, pan, tilt));
  const Eigen::Isometry3d camera = left_camera_in_root(kSim.stereo, pan, tilt);
  const Eigen::Vector3d seen = camera.inverse() * t + bias;
  const Eigen::Vector3d ball = camera * (seen * ((seen.z() + 0.08) / seen.z()));
  r.objects = {ball};
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  r.run(20, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_LT((r.hand() - t).norm(), 0.003) << done->text;
}

// ---- detours -------------------------------------------------------------------

using coordination::arm_clearance;
using coordination::backoff_pose;
using coordination::DetourPlanner;
using coordination::line_free;
using coordination::line_free_from;
using coordination::segment_distance;

TEST(Detour, SegmentDistancesInClosedForm) {
  using V = Eigen::Vector3d;
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(1, 0, 0), V(0, 1, 0), V(1, 1, 0)), 1.0, 1e-12) << "parallel";
  EXPECT_NEAR(segment_distance(V(-1, 0, 0), V(1, 0, 0), V(0, -1, 0.5), V(0, 1, 0.5)), 0.5, 1e-12) << "crossing";
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(1, 0, 0), V(3, 4, 0), V(3, 5, 0)), std::hypot(2.0, 4.0), 1e-12)
      << "end to end";
  EXPECT_NEAR(segment_distance(V(0, 0, 0), V(0, 0, 0), V(-1, 2, 0), V(1, 2, 0)), 2.0, 1e-12) << "a point";
  EXPECT_NEAR(segment_distance(V(1, 1, 1), V(1, 1, 1), V(1, 1, 3), V(1, 1, 3)), 2.0, 1e-12) << "two points";
}

TEST(Detour, ClearanceCountsTheLinksAndTheHand) {
  ArmModel m;
  const double q[3] = {0.0, 0.6, -1.4};
  const ArmPoints p = arm_points(m, q[0], q[1], q[2]);
  EXPECT_LT((p.hand - hand_of(q)).norm(), 1e-12) << "the robot's model is the sim's arm";
  ObstacleSet set;
  EXPECT_GT(arm_clearance(m, q, set), 1e6) << "nothing known";
  set.count = 1;
  auto at = [&](const Eigen::Vector3d& c, double r) {
    for (int i = 0; i < 3; ++i) set.items[0].a[i] = set.items[0].b[i] = c(i);
    set.items[0].radius = r;
  };
  // 0.1 m beside the hand (across the arm's plane): the hand's sphere is
  // nearest (the forearm's capsule is thinner).
  at(p.hand + Eigen::Vector3d(0, 0.1, 0), 0.03);
  EXPECT_NEAR(arm_clearance(m, q, set), 0.1 - m.hand_radius - 0.03, 1e-12);
  // A sphere on the upper arm's middle: the link, which has no sensor, meets it.
  at(0.5 * (p.shoulder + p.elbow) + Eigen::Vector3d(0, 0.02, 0), 0.01);
  EXPECT_NEAR(arm_clearance(m, q, set), 0.02 - 0.01 - m.link_radius, 1e-12);
}

TEST(Detour, FromWithinTheClearanceALineMustLeaveAtOnce) {
  ArmModel m;
  const double q[3] = {0.0, 0.6, -1.4}, away[3] = {0.0, 0.6, -1.9}, into[3] = {0.0, 0.6, -0.9};
  // Touching: the estimate's centre 2 cm behind the hand, against the way
  // to `away` (J3 folding the forearm in, 9 cm of the hand's travel).
  const Eigen::Vector3d d = (hand_of(away) - hand_of(q)).normalized();
  const Eigen::Vector3d c = hand_of(q) - 0.02 * d;
  ObstacleSet set;
  set.count = 1;
  for (int i = 0; i < 3; ++i) set.items[0].a[i] = set.items[0].b[i] = c(i);
  set.items[0].radius = 0.03;
  ASSERT_LT(arm_clearance(m, q, set), 0);
  EXPECT_FALSE(line_free_from(m, q, into, set, 0.02, 0.02)) << "on into it";
  EXPECT_FALSE(line_free(m, q, away, set, 0.02, 0.02)) << "line_free refuses any start within it";
  EXPECT_TRUE(line_free_from(m, q, away, set, 0.02, 0.02)) << "away from it";
}

TEST(Detour, TheArmsInverseGivesBackItsPoses) {
  ArmModel m;
  for (const auto& q : {std::array<double, 3>{0.0, 0.6, -1.4}, std::array<double, 3>{-0.3, 0.2, -0.6},
                        std::array<double, 3>{0.25, 1.1, -2.0}, std::array<double, 3>{0.1, -0.2, 0.7}}) {
    double back[3];
    ASSERT_TRUE(arm_inverse(m, arm_points(m, q[0], q[1], q[2]).hand, q.data(), back));
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(back[j], q[static_cast<std::size_t>(j)], 1e-9) << j;
  }
  double q[3];
  const double like[3] = {0, 0.5, -1};
  EXPECT_FALSE(arm_inverse(m, m.shoulder + Eigen::Vector3d(0.5, 0, 0), like, q)) << "beyond its reach";
}

TEST(Detour, ABackOffLeavesStraightAwayFromWhatTheHandMet) {
  ArmModel m;
  const double q[3] = {0.0, 0.6, -1.4};
  const Eigen::Vector3d hand = hand_of(q);
  const Eigen::Vector3d c = hand - Eigen::Vector3d(0, 0, 0.02);  // a touch under the hand
  ObstacleSet set;
  set.count = 1;
  for (int i = 0; i < 3; ++i) set.items[0].a[i] = set.items[0].b[i] = c(i);
  set.items[0].radius = 0.03;
  const double lo[3] = {-1, -1, -2.5}, hi[3] = {1, 1.5, 0.5};
  double back[3];
  ASSERT_TRUE(backoff_pose(m, q, set, 0.025, lo, hi, back));
  const Eigen::Vector3d moved = hand_of(back) - hand;
  EXPECT_NEAR(moved.normalized().z(), 1.0, 1e-9) << "straight up, off the surface";
  EXPECT_NEAR((hand_of(back) - c).norm(), 0.03 + m.hand_radius + 0.025, 1e-9);
  EXPECT_NEAR(arm_clearance(m, back, set), 0.025, 1e-9);
  EXPECT_TRUE(line_free_from(m, q, back, set, 0.01, 0.01)) << "the line to it leaves at once";
  EXPECT_LT(back[2], 0.0) << "the elbow on the side it was";
  // Straight up needs J2 at 0.78 rad: beyond a limit of 0.65, a direction
  // off it, within 60° of it.
  const double lo2[3] = {-1, 0.55, -2.5}, hi2[3] = {1, 0.65, 0.5};
  ASSERT_TRUE(backoff_pose(m, q, set, 0.025, lo2, hi2, back)) << "J2 up to 0.65 rad";
  EXPECT_GE(back[1], lo2[1]);
  EXPECT_LE(back[1], hi2[1]);
  const Eigen::Vector3d off = hand_of(back) - hand;
  EXPECT_GE(off.normalized().z(), 0.5 - 1e-9) << "within 60° of straight up";
  EXPECT_LT(off.normalized().z(), 0.95) << "not straight up";
  EXPECT_NEAR(arm_clearance(m, back, set), 0.025, 1e-9);
  // J2 and J3 held: J1 alone swings the hand level, along the surface.
  const double lo3[3] = {-1, q[1] - 0.001, q[2] - 0.001}, hi3[3] = {1, q[1] + 0.001, q[2] + 0.001};
  EXPECT_FALSE(backoff_pose(m, q, set, 0.025, lo3, hi3, back)) << "J2 and J3 held";
  // Nothing known: nothing to back off from.
  ObstacleSet none;
  EXPECT_FALSE(backoff_pose(m, q, none, 0.025, lo, hi, back));
}

TEST(Detour, FromATouchALineMustBackAwayNotSlideAlong) {
  ArmModel m;
  // The hand on a surface below it: the estimate's centre 2 cm under it.
  const double q[3] = {0.0, 0.6, -1.4};
  const Eigen::Vector3d c = hand_of(q) - Eigen::Vector3d(0, 0, 0.02);
  ObstacleSet set;
  set.count = 1;
  for (int i = 0; i < 3; ++i) set.items[0].a[i] = set.items[0].b[i] = c(i);
  set.items[0].radius = 0.03;
  ASSERT_LT(arm_clearance(m, q, set), 0);
  // J1 swings the hand across the arm's plane, level: along the surface.
  // Its clearance never shrinks (it grows to second order only), which
  // would have let it go; it touches again at once in the world.
  const double side[3] = {0.5, 0.6, -1.4};
  double last = arm_clearance(m, q, set);
  bool grows = true;
  for (int i = 1; i <= 50; ++i) {
    const double step[3] = {0.5 * i / 50.0, 0.6, -1.4};
    const double cl = arm_clearance(m, step, set);
    grows = grows && cl >= last - 1e-12;
    last = cl;
  }
  ASSERT_TRUE(grows);
  EXPECT_FALSE(line_free_from(m, q, side, set, 0.02, 0.02)) << "sliding along it";
  // Lifting the hand (J2 up) backs it away from the surface.
  const double up[3] = {0.0, 0.9, -1.4};
  ASSERT_GT(hand_of(up).z(), hand_of(q).z() + 0.04);
  EXPECT_TRUE(line_free_from(m, q, up, set, 0.02, 0.02)) << "lifted off it";
}

// A long move (the hand 17 cm), and a point on its straight line (35% of
// the way) where a small ball leaves both ends clear.
constexpr double kFrom[3] = {-0.15, 0.9, -1.9}, kTo[3] = {0.15, 0.2, -0.6}, kMiddle[3] = {-0.045, 0.655, -1.445};

TEST(Detour, APlanGoesAroundWhatTheStraightLineMeets) {
  ArmModel m;
  const double* q0 = kFrom;
  const double* q1 = kTo;
  ObstacleSet set;
  set.count = 1;
  const Eigen::Vector3d c = hand_of(kMiddle);
  for (int i = 0; i < 3; ++i) set.items[0].a[i] = set.items[0].b[i] = c(i);
  set.items[0].radius = 0.015;
  ASSERT_GT(arm_clearance(m, q0, set), 0.025);
  ASSERT_GT(arm_clearance(m, q1, set), 0.025);
  EXPECT_FALSE(line_free(m, q0, q1, set, 0.02, 0.02));
  const JointLayout layout = platform_layout();
  double lo[3], hi[3];
  for (int j = 0; j < 3; ++j) {
    lo[j] = layout.joints()[static_cast<std::size_t>(j)].min_position;
    hi[j] = layout.joints()[static_cast<std::size_t>(j)].max_position;
  }
  DetourPlanner planner;
  DetourPlanner::Options o;
  planner.start(q0, q1, lo, hi, arm_clearance(m, q1, set), 42);
  int cycles = 0;
  while (!planner.step(m, set, o)) ++cycles;
  EXPECT_EQ(cycles + 1, o.candidates / o.per_cycle) << "a few candidates a cycle";
  ASSERT_TRUE(planner.found());
  // The clearance holds everywhere on both segments, not only at the
  // planner's samples.
  auto least = [&](const double* a, const double* b) {
    double lowest = 1e9;
    for (int i = 0; i <= 2000; ++i) {
      double q[3];
      for (int j = 0; j < 3; ++j) q[j] = a[j] + (i / 2000.0) * (b[j] - a[j]);
      lowest = std::min(lowest, arm_clearance(m, q, set));
    }
    return lowest;
  };
  EXPECT_GE(least(q0, planner.via()), 0.02);
  EXPECT_GE(least(planner.via(), q1), 0.02);
  for (int j = 0; j < 3; ++j) {
    EXPECT_GE(planner.via()[j], lo[j]);
    EXPECT_LE(planner.via()[j], hi[j]);
  }
  // The same seed, the same plan.
  DetourPlanner again;
  again.start(q0, q1, lo, hi, arm_clearance(m, q1, set), 42);
  while (!again.step(m, set, o)) {
  }
  for (int j = 0; j < 3; ++j) EXPECT_EQ(again.via()[j], planner.via()[j]);
}

TEST(Reach, GoesAroundAKnownObstacleKeepingItsClearance) {
  Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}, {"clearance_m", "0.02"}});
  ExactReverse rev;
  Forward fwd(0.0);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  r.host.add_obstacle(hand_of(kMiddle), hand_of(kMiddle), 0.015);
  ASSERT_TRUE(r.attach().ok());
  for (std::size_t j = 0; j < 3; ++j) r.state[j].position = r.target[j] = kFrom[j];
  const Eigen::Vector3d t = hand_of(kTo);
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  const ArmModel m;
  double least = 1e9;
  for (int i = 0; i < 10000 && r.b->status().busy; ++i) {
    ASSERT_EQ(r.step(), ReturnType::ok);
    const double q[3] = {r.state[0].position, r.state[1].position, r.state[2].position};
    least = std::min(least, arm_clearance(m, q, r.host.obstacles_));
  }
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "no event" : r.host.events.back().text);
  EXPECT_LT((r.hand() - t).norm(), 0.003);
  EXPECT_GE(least, 0.02 - 1e-3) << "the clearance held all the way";
  EXPECT_NE(std::string(done->text).find("0 contacts, detoured"), std::string::npos) << done->text;
}

TEST(Reach, AfterAContactItWaitsForTheMapAndPlansAroundFromWhereItIs) {
  Rig r("reach", {{"move_s", "1.0"}, {"saccade_s", "0.2"}, {"max_contacts", "1"}, {"clearance_m", "0.02"}});
  ExactReverse rev;
  Forward fwd(0.0);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  for (std::size_t j = 0; j < 3; ++j) r.state[j].position = r.target[j] = kFrom[j];
  const Eigen::Vector3d t = hand_of(kTo);
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  // Halfway through the open loop, the hand meets something (Stop-to-Fixate
  // holds the arm, then lets it go on: reseed).
  r.run(10, [&] { return std::string(r.b->status().phase) == "open loop" && r.b->status().progress > 0.25; });
  // The contact point: on the way, where the hand's sphere meets it.
  const Eigen::Vector3d contact = r.hand() + 0.02 * (t - r.hand()).normalized();
  r.b->reseed(r.state);
  // The map's estimate comes some cycles later.
  r.run(0.1, [] { return false; });
  EXPECT_EQ(std::string(r.b->status().phase), "fixating");
  r.host.add_obstacle(contact, contact, 0.02);
  const ArmModel m;
  bool left = false;  // the estimate's clearance, from within it
  for (int i = 0; i < 10000 && r.b->status().busy; ++i) {
    ASSERT_EQ(r.step(), ReturnType::ok);
    const double q[3] = {r.state[0].position, r.state[1].position, r.state[2].position};
    if (arm_clearance(m, q, r.host.obstacles_) >= 0.02) left = true;
  }
  EXPECT_TRUE(left);
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_LT((r.hand() - t).norm(), 0.003);
  EXPECT_NE(std::string(done->text).find("1 contact, detoured"), std::string::npos) << done->text;
  // A second contact is past max_contacts 1: the goal fails saying so.
  ASSERT_EQ(r.b->on_goal(reach_goal(reachable_target() + Eigen::Vector3d(0, 0.03, 0))), nullptr);
  for (int n = 0; n < 2; ++n) {
    r.run(10, [&] { return std::string(r.b->status().phase) == "open loop"; });
    r.b->reseed(r.state);
  }
  r.run(10, [&] { return !r.b->status().busy; });
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << r.host.events.back().text;
  EXPECT_NE(std::string(failed->text).find("more contacts on the way than max_contacts"), std::string::npos)
      << failed->text;
}

TEST(Reach, RefusesWithoutAForwardModelAndFailsOnCancel) {
  Rig r("reach");
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  const char* why = r.b->on_goal(reach_goal(reachable_target()));
  ASSERT_NE(why, nullptr);
  EXPECT_NE(std::string(why).find("no model"), std::string::npos);
  Forward fwd(0.0);
  r.host.forward = &fwd;
  ASSERT_EQ(r.b->on_goal(reach_goal(reachable_target())), nullptr);
  r.run(0.1, [] { return false; });
  r.b->cancel("e-stop");
  EXPECT_FALSE(r.b->status().busy);
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << r.host.events.back().text;
  EXPECT_NE(std::string(failed->text).find("e-stop"), std::string::npos);
}

// ---- what the arm cannot reach ---------------------------------------------------

// The truth: within the platform's joint limits, the pose whose hand is
// nearest `p` (a 40-step grid, then coordinate descent on ever finer steps).
struct Nearest {
  Eigen::Vector3d hand;
  double gap;
};
Nearest nearest_reachable(const Eigen::Vector3d& p) {
  const JointLayout layout = platform_layout();
  double lo[3], hi[3];
  for (int j = 0; j < 3; ++j) {
    lo[j] = layout.joints()[static_cast<std::size_t>(j)].min_position;
    hi[j] = layout.joints()[static_cast<std::size_t>(j)].max_position;
  }
  double best[3] = {lo[0], lo[1], lo[2]};
  double best_d = 1e300;
  const int n = 40;
  for (int a = 0; a <= n; ++a)
    for (int b = 0; b <= n; ++b)
      for (int c = 0; c <= n; ++c) {
        const double q[3] = {lo[0] + (hi[0] - lo[0]) * a / n, lo[1] + (hi[1] - lo[1]) * b / n,
                             lo[2] + (hi[2] - lo[2]) * c / n};
        const double d = (hand_of(q) - p).norm();
        if (d < best_d) {
          best_d = d;
          std::copy_n(q, 3, best);
        }
      }
  for (double h = 0.05; h > 1e-6; h *= 0.5)
    for (int pass = 0; pass < 20; ++pass)
      for (int j = 0; j < 3; ++j)
        for (const double s : {-h, h}) {
          double q[3] = {best[0], best[1], best[2]};
          q[j] = std::clamp(q[j] + s, lo[j], hi[j]);
          const double d = (hand_of(q) - p).norm();
          if (d < best_d) {
            best_d = d;
            std::copy_n(q, 3, best);
          }
        }
  return {hand_of(best), best_d};
}

// "<what> (x, y, z) m" in a reply: the point after `what`.
Eigen::Vector3d point_after(const std::string& text, const std::string& what) {
  const std::size_t at = text.find(what);
  if (at == std::string::npos) return Eigen::Vector3d::Constant(1e9);
  Eigen::Vector3d p;
  const char* c = text.c_str() + at + what.size();
  for (int i = 0; i < 3; ++i) {
    char* end = nullptr;
    p(i) = std::strtod(c, &end);
    c = end + (i < 2 ? 2 : 0);  // ", "
  }
  return p;
}
double number_before(const std::string& text, const std::string& what) {
  const std::size_t at = text.find(what);
  if (at == std::string::npos) return -1;
  std::size_t from = text.rfind(' ', at - 1);
  return std::atof(text.c_str() + (from == std::string::npos ? 0 : from + 1));
}

// Two points the user tried: 26 and 35 mm beyond what the joint
// limits allow.
const Eigen::Vector3d kBeyond[2] = {{0.30, -0.06, 0.04}, {0.32, -0.10, 0.05}};

TEST(Reach, ATargetBeyondTheJointLimitsFailsAtOnceSayingHowFarAndWhereTheNearestPointIs) {
  for (const Eigen::Vector3d& t : kBeyond) {
    const Nearest truth = nearest_reachable(t);
    ASSERT_GT(truth.gap, 0.02) << "the target is beyond the limits";
    Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}});
    ExactReverse rev;
    Forward fwd(0.0);
    r.host.forward = &fwd;
    r.host.reverse = &rev;
    ASSERT_TRUE(r.attach().ok());
    const std::array<double, 3> arm0 = {r.state[0].position, r.state[1].position, r.state[2].position};
    ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
    std::int64_t steps = 0;
    r.run(10, [&] { return ++steps, !r.b->status().busy; });
    const Event* failed = r.host.last(EventKind::goal_failed);
    ASSERT_NE(failed, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
    const std::string text = failed->text;
    EXPECT_NE(text.find("reach: the target is outside the arm's reach: "), std::string::npos) << text;
    EXPECT_NEAR(number_before(text, " mm from the nearest point the joints reach") / 1000, truth.gap, 0.001) << text;
    EXPECT_LT((point_after(text, "the joints reach (") - truth.hand).norm(), 0.002) << text;
    EXPECT_NE(text.find("at a limit"), std::string::npos) << text;
    // At once: the gaze's saccade and a few cycles, the arm never moved.
    EXPECT_LT(steps, 300) << text;
    for (int j = 0; j < 3; ++j) EXPECT_EQ(r.state[static_cast<std::size_t>(j)].position, arm0[static_cast<std::size_t>(j)]);
  }
}

TEST(Reach, AGapWithinTheReverseNetworksConfidenceIsNoReasonToRefuse) {
  // 26 mm beyond the limits, but the network is unsure by 30 mm: the reach
  // is tried (the arm moves), and only its end says the limit held it.
  const Eigen::Vector3d t = kBeyond[0];
  Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}});
  AlteredReverse rev({.bound = 0.03});
  Forward fwd(0.0, true);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  const std::array<double, 3> arm0 = {r.state[0].position, r.state[1].position, r.state[2].position};
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  r.run(30, [&] { return !r.b->status().busy; });
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  const std::string text = failed->text;
  EXPECT_EQ(text.find("reach: the target is outside the arm's reach: "), std::string::npos) << text;
  bool moved = false;
  for (int j = 0; j < 3; ++j) moved = moved || r.state[static_cast<std::size_t>(j)].position != arm0[static_cast<std::size_t>(j)];
  EXPECT_TRUE(moved) << text;
}

TEST(Reach, NearTheEdgeItTriesAndTheFinalReplySaysTheLimitHeldTheCorrections) {
  // unreachable_m above the gap: the reach is tried; the closed loop's
  // corrections press against a limit, and the reply says so from what the
  // eye measured.
  // 30 mm beyond the outstretched arm (J3 at its limit), where the head
  // can fixate it.
  const double edge[3] = {0.15, -0.1, 0.0};
  const Eigen::Vector3d outward = (hand_of(edge) - kSim.arm.shoulder).normalized();
  const Eigen::Vector3d t = hand_of(edge) + 0.03 * outward;
  const Nearest truth = nearest_reachable(t);
  ASSERT_NEAR(truth.gap, 0.03, 0.001);
  Rig r("reach", {{"move_s", "0.3"}, {"saccade_s", "0.2"}, {"correct_s", "0.1"}, {"unreachable_m", "0.05"}});
  ExactReverse rev;
  Forward fwd(0.0, true);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  r.run(20, [&] { return !r.b->status().busy; });
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  const std::string text = failed->text;
  EXPECT_NE(text.find("reach: the corrections are held at a joint's limit: error "), std::string::npos) << text;
  EXPECT_LE(number_before(text, " corrections;"), 4) << "it stops once the limit holds it: " << text;
  EXPECT_NE(text.find("; outside the arm's reach: "), std::string::npos) << text;
  EXPECT_NEAR(number_before(text, " mm from the nearest point reached") / 1000, truth.gap, 0.003) << text;
  EXPECT_LT((point_after(text, "the nearest point reached (") - truth.hand).norm(), 0.005) << text;
  EXPECT_LT((r.hand() - truth.hand).norm(), 0.01) << "the arm stays at the nearest point: " << text;
}

TEST(Reach, ATargetJustWithinTheLimitsIsReachedNotRefused) {
  // A pose 0.03 rad short of the outstretched arm: the check finds a pose
  // for it.
  const double q[3] = {0.15, -0.1, -0.03};
  const Eigen::Vector3d t = hand_of(q);
  Rig r("reach", {{"move_s", "0.5"}, {"saccade_s", "0.2"}});
  ExactReverse rev;
  Forward fwd(0.0);
  r.host.forward = &fwd;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  ASSERT_EQ(r.b->on_goal(reach_goal(t)), nullptr);
  r.run(10, [&] { return !r.b->status().busy; });
  ASSERT_NE(r.host.last(EventKind::goal_done), nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_LT((r.hand() - t).norm(), 0.003);
}

TEST(Reach, WorkspaceGivesTheHandsExtentOverTheJointLimitsWithoutMoving) {
  Rig r("reach", {{"workspace_grid", "12"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  ASSERT_TRUE(r.b->accepts(GoalKind::workspace));
  const std::array<double, 5> before = {r.state[0].position, r.state[1].position, r.state[2].position,
                                        r.state[3].position, r.state[4].position};
  Goal g;
  g.kind = GoalKind::workspace;
  std::strcpy(g.ticket.client, "test");
  g.ticket.request_id = 3;
  ASSERT_EQ(r.b->on_goal(g), nullptr) << "no forward network needed";
  r.run(5, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  const std::string text = done->text;
  // The truth on a fine grid: the survey's extent lies within it, and
  // within 2 cm of its bounds (a 12-step grid's spacing).
  const JointLayout layout = platform_layout();
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
  for (int a = 0; a <= 30; ++a)
    for (int b = 0; b <= 30; ++b)
      for (int c = 0; c <= 30; ++c) {
        const int k[3] = {a, b, c};
        double q[3];
        for (int j = 0; j < 3; ++j) {
          const JointInfo& info = layout.joints()[static_cast<std::size_t>(j)];
          q[j] = info.min_position + (info.max_position - info.min_position) * k[j] / 30;
        }
        lo = lo.cwiseMin(hand_of(q));
        hi = hi.cwiseMax(hand_of(q));
      }
  const char* axis[3] = {"x ", "y ", "z "};
  for (int i = 0; i < 3; ++i) {
    const std::size_t at = text.find(axis[i]);
    ASSERT_NE(at, std::string::npos) << text;
    char* end = nullptr;
    const double low = std::strtod(text.c_str() + at + 2, &end);
    const double high = std::strtod(end + 2, nullptr);  // ".."
    EXPECT_GE(low, lo(i) - 0.001) << axis[i] << text;
    EXPECT_LE(high, hi(i) + 0.001) << axis[i] << text;
    EXPECT_LT(low - lo(i), 0.02) << axis[i] << text;
    EXPECT_LT(hi(i) - high, 0.02) << axis[i] << text;
  }
  EXPECT_NE(text.find("knows 1728 of 1728 poses"), std::string::npos) << text;
  EXPECT_DOUBLE_EQ(done->value, 1.0);
  for (int j = 0; j < 5; ++j) EXPECT_EQ(r.state[static_cast<std::size_t>(j)].position, before[static_cast<std::size_t>(j)]);
  // Poses the network is unsure of do not count: here every one with J1
  // turned left (y > 0) has a confidence bound of 0.5 m.
  {
    class Unsure final : public LearnedMap {
     public:
      const MapShape& shape() const noexcept override { return exact_.shape(); }
      bool has_jacobian() const noexcept override { return true; }
      bool predict(const double* x, double* y, double* conf, double* jac) const noexcept override {
        const bool ok = exact_.predict(x, y, conf, jac);
        if (conf != nullptr && x[0] > 1e-9) conf[0] = conf[1] = conf[2] = 0.5;
        return ok;
      }
      LearnerStats stats() const override { return {}; }

     private:
      ExactReverse exact_;
    } unsure;
    Rig u("reach", {{"workspace_grid", "12"}});
    u.host.reverse = &unsure;
    ASSERT_TRUE(u.attach().ok());
    ASSERT_EQ(u.b->on_goal(g), nullptr);
    u.run(5, [&] { return !u.b->status().busy; });
    const Event* part = u.host.last(EventKind::goal_done);
    ASSERT_NE(part, nullptr) << (u.host.events.empty() ? "" : u.host.events.back().text);
    const std::string t = part->text;
    const std::size_t at = t.find(", y ");
    ASSERT_NE(at, std::string::npos) << t;
    char* end = nullptr;
    (void)std::strtod(t.c_str() + at + 4, &end);
    EXPECT_LE(std::strtod(end + 2, nullptr), 0.001) << "no pose with J1 > 0 counts: " << t;
    EXPECT_LT(part->value, 0.9) << t;
    EXPECT_GT(part->value, 0.1) << t;
  }
  // Without a reverse model there is nothing to survey.
  Rig none("reach");
  ASSERT_TRUE(none.attach().ok());
  const char* why = none.b->on_goal(g);
  ASSERT_NE(why, nullptr);
  EXPECT_NE(std::string(why).find("reverse network has no model"), std::string::npos) << why;
}

// ---- babble ------------------------------------------------------------------

Goal babble_goal(std::uint32_t n) {
  Goal g;
  g.kind = GoalKind::babble;
  std::strcpy(g.ticket.client, "test");
  g.count = n;
  return g;
}

TEST(Babble, StoresASamplePerMovementWhileTheHandIsNotRecognised) {
  Rig r("babble", {{"move_s", "0.3"}, {"saccade_s", "0.1"}, {"settle_s", "0.05"}, {"seed", "3"}});
  ASSERT_TRUE(r.attach().ok());  // no reverse model yet: nothing is recognised
  ASSERT_EQ(r.b->on_goal(babble_goal(6)), nullptr);
  r.run(60, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr);
  EXPECT_EQ(r.host.count(EventKind::progress), 6);
  ASSERT_GE(r.host.submitted.size(), 2u) << done->text;
  // Forward (x y z pan tilt -> arm, gaze space) and reverse (arm -> x y z,
  // visual space) in pairs, with the central area's 3-D position: the true
  // hand.
  for (std::size_t i = 0; i + 1 < r.host.submitted.size(); i += 2) {
    const Submitted& f = r.host.submitted[i];
    const Submitted& v = r.host.submitted[i + 1];
    ASSERT_EQ(f.network, 0);
    ASSERT_EQ(v.network, 1);
    ASSERT_EQ(f.x.size(), 5u);
    ASSERT_EQ(v.x.size(), 3u);
    ASSERT_EQ(v.y.size(), 3u);
    const Eigen::Vector3d gaze = left_camera_in_root(kSim.stereo, f.x[3], f.x[4]).inverse() * hand_of(v.x.data());
    const Eigen::Vector3d visual = left_camera_in_root(kSim.stereo, 0, 0).inverse() * hand_of(v.x.data());
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(f.x[static_cast<std::size_t>(k)], gaze(k), 1e-9);
      EXPECT_NEAR(v.y[static_cast<std::size_t>(k)], visual(k), 1e-9);
      EXPECT_DOUBLE_EQ(f.y[static_cast<std::size_t>(k)], v.x[static_cast<std::size_t>(k)]);
    }
  }
}

TEST(Babble, EachHeadTheHandWasSeenFromOnTheWayToFixationIsASample) {
  // Saccades of half the length they need: the hand comes into the central
  // area after several, and each head on the way gives a sample.
  Rig r("babble", {{"move_s", "0.3"}, {"saccade_s", "0.1"}, {"settle_s", "0.05"}, {"seed", "5"}});
  r.saccade_gain = 0.5;
  ASSERT_TRUE(r.attach().ok());
  ASSERT_EQ(r.b->on_goal(babble_goal(8)), nullptr);
  r.run(60, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr);
  // The forward samples, grouped by movement (the same arm joints).
  std::vector<std::vector<const Submitted*>> moves;
  for (const Submitted& f : r.host.submitted) {
    if (f.network != 0) continue;
    if (moves.empty() || moves.back().front()->y[0] != f.y[0]) moves.emplace_back();
    moves.back().push_back(&f);
  }
  ASSERT_FALSE(moves.empty());
  std::size_t samples = 0, most = 0;
  const CameraIntrinsics& k = kSim.stereo.intrinsics;
  for (const auto& m : moves) {
    samples += m.size();
    most = std::max(most, m.size());
    for (std::size_t i = 0; i < m.size(); ++i) {
      double u = 0, v = 0;
      ASSERT_TRUE(project(k, Eigen::Vector3d(m[i]->x[0], m[i]->x[1], m[i]->x[2]), u, v));
      // First the fixated sample, then the hand off-centre from each head
      // it was seen from, no head twice.
      if (i == 0) EXPECT_LT(std::hypot(u - k.cx, v - k.cy), 60);
      else EXPECT_GE(std::hypot(u - k.cx, v - k.cy), 60);
      for (std::size_t j = 0; j < i; ++j)
        EXPECT_FALSE(m[i]->x[3] == m[j]->x[3] && m[i]->x[4] == m[j]->x[4]);
    }
  }
  // Each reverse sample follows its forward one; visual space does not move
  // with the head, so a movement's reverse samples are one point.
  for (std::size_t i = 0; i + 1 < r.host.submitted.size(); i += 2) {
    const Submitted& f = r.host.submitted[i];
    const Submitted& v = r.host.submitted[i + 1];
    ASSERT_EQ(v.network, 1);
    ASSERT_EQ(v.x, f.y);
    const Eigen::Vector3d visual = left_camera_in_root(kSim.stereo, 0, 0).inverse() * hand_of(v.x.data());
    EXPECT_LT((Eigen::Vector3d(v.y[0], v.y[1], v.y[2]) - visual).norm(), 1e-9) << "sample " << i / 2;
  }
  EXPECT_GE(most, 3u) << "a movement with two saccades or more";
  const std::string text = done->text;
  EXPECT_NE(text.find(std::to_string(samples) + " samples stored from " +
                      std::to_string(moves.size()) + " fixations"),
            std::string::npos)
      << text;
}

TEST(Coordination, EveryBehaviourRefusesAReverseNetworkConfiguredWithTheHead) {
  for (const char* plugin : {"babble", "reach", "explore", "stop_to_fixate"}) {
    Rig r(plugin);
    r.host.reverse_inputs = 5;  // [j1, j2, j3, pan, tilt]
    const Result refused = r.attach();
    ASSERT_FALSE(refused.ok()) << plugin;
    EXPECT_NE(refused.message().find("network 'reverse' has 5 inputs and 3 outputs"), std::string::npos)
        << plugin << ": " << refused.message();
    EXPECT_NE(refused.message().find("[j1, j2, j3]"), std::string::npos) << refused.message();
    Rig ok(plugin);
    ok.host.reverse_inputs = 3;
    EXPECT_TRUE(ok.attach().ok()) << plugin << ": " << ok.attach().message();
  }
}

TEST(Babble, AGoalWithFixationsOnlyStoresTheFixatedSampleAlone) {
  // The same saccades of half their length as above (several heads on the
  // way), but paper A's protocol: one sample per fixation, at the centre.
  Rig r("babble", {{"move_s", "0.3"}, {"saccade_s", "0.1"}, {"settle_s", "0.05"}, {"seed", "5"}});
  r.saccade_gain = 0.5;
  ASSERT_TRUE(r.attach().ok());
  Goal g = babble_goal(8);
  g.fixations_only = true;
  ASSERT_EQ(r.b->on_goal(g), nullptr);
  r.run(60, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr);
  std::size_t reverse = 0;
  const CameraIntrinsics& k = kSim.stereo.intrinsics;
  for (const Submitted& f : r.host.submitted) {
    if (f.network != 0) {
      ++reverse;
      continue;
    }
    double u = 0, w = 0;
    ASSERT_TRUE(project(k, Eigen::Vector3d(f.x[0], f.x[1], f.x[2]), u, w));
    EXPECT_LT(std::hypot(u - k.cx, w - k.cy), 60) << "only fixated samples";
  }
  ASSERT_GE(reverse, 4u) << done->text;
  EXPECT_EQ(r.host.submitted.size(), 2 * reverse);
  const std::string text = done->text;
  EXPECT_NE(text.find(std::to_string(reverse) + " samples stored from " + std::to_string(reverse) +
                      " fixations"),
            std::string::npos)
      << text;
}

TEST(Babble, AGoalsSeedRestartsTheMovementsThere) {
  // Two goals with seed 11 on one behaviour (whose own seed is 3) move the
  // arm through the same targets; a goal without a seed goes on elsewhere.
  Rig r("babble", {{"move_s", "0.3"}, {"saccade_s", "0.1"}, {"settle_s", "0.05"}, {"seed", "3"}});
  ASSERT_TRUE(r.attach().ok());
  auto movements = [&](std::uint64_t seed) {
    r.host.submitted.clear();
    Goal g = babble_goal(3);
    g.seed = seed;
    EXPECT_EQ(r.b->on_goal(g), nullptr);
    r.run(60, [&] { return !r.b->status().busy; });
    std::vector<double> arms;
    for (const Submitted& v : r.host.submitted)
      if (v.network == 1) arms.insert(arms.end(), v.x.begin(), v.x.begin() + 3);
    return arms;
  };
  const auto first = movements(11);
  ASSERT_FALSE(first.empty());
  const auto onward = movements(0);
  const auto again = movements(11);
  EXPECT_EQ(again, first);
  EXPECT_NE(onward, first);
}

TEST(Babble, AHandTheImagesEdgeCutsIsJudgedAfterTheSaccadeTowardsIt) {
  // The reverse network is exact, but a hand near the image's edge is seen
  // 80 px off: judged there it would not be recognised.
  Rig r("babble", {{"move_s", "0.3"}, {"saccade_s", "0.1"}, {"settle_s", "0.05"}, {"seed", "3"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  r.clip_px = 200;
  r.clip_bias_px = 80;
  ASSERT_TRUE(r.attach().ok());
  ASSERT_EQ(r.b->on_goal(babble_goal(10)), nullptr);
  r.run(60, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr);
  EXPECT_TRUE(r.host.submitted.empty()) << done->text;
  EXPECT_NE(std::string(done->text).find("recognised 10"), std::string::npos) << done->text;
  EXPECT_FALSE(r.state[3].position == 0.0 && r.state[4].position == 0.75)
      << "a clipped first view is followed by a saccade";
}

TEST(Babble, AHandTheReverseNetworkPredictsIsRecognisedAndNotStored) {
  Rig r("babble", {{"move_s", "0.3"}, {"saccade_s", "0.1"}, {"settle_s", "0.05"}, {"seed", "3"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  ASSERT_EQ(r.b->on_goal(babble_goal(6)), nullptr);
  r.run(60, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr);
  EXPECT_TRUE(r.host.submitted.empty()) << done->text;
  EXPECT_NE(std::string(done->text).find("recognised 6"), std::string::npos) << done->text;
  EXPECT_DOUBLE_EQ(done->value, 1.0) << "the fraction recognised";
}

TEST(Babble, TheGoalsTimeoutEndsItWithWhatWasStored) {
  Rig r("babble", {{"move_s", "0.3"}, {"saccade_s", "0.1"}, {"settle_s", "0.05"}, {"seed", "3"}});
  ASSERT_TRUE(r.attach().ok());
  Goal g = babble_goal(1000);
  g.timeout_s = 2.0;
  ASSERT_EQ(r.b->on_goal(g), nullptr);
  r.run(60, [&] { return !r.b->status().busy; });
  EXPECT_FALSE(r.b->status().busy) << "1000 movements of 0.3 s do not fit in 2 s";
  EXPECT_EQ(r.host.last(EventKind::goal_done), nullptr);
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << r.host.events.back().text;
  const std::string text = failed->text;
  EXPECT_EQ(text.rfind("babble: timed out: ", 0), 0u) << text;
  const int progress = r.host.count(EventKind::progress);
  EXPECT_GE(progress, 2) << text;
  EXPECT_LE(progress, 7) << "about 2 s of movements, no more: " << text;
}

// ---- stop_to_fixate ----------------------------------------------------------

TEST(StopToFixate, StopsTheArmInTheCycleOfContactAndFixatesTheHand) {
  Rig r("stop_to_fixate", {{"saccade_s", "0.2"}, {"hold_s", "0.1"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  EXPECT_TRUE(r.b->reflex());
  // The arm moving (another behaviour's targets ahead of it), no contact.
  for (int i = 0; i < 20; ++i) {
    r.target[1] = r.state[1].position + 0.002;
    ASSERT_EQ(r.step(), ReturnType::ok);
  }
  EXPECT_FALSE(r.b->status().busy);
  // Contact: in this very update the arm's targets become where it is.
  r.host.touch_.contact = true;
  r.host.touch_.point_known = true;
  const Eigen::Vector3d contact = r.hand() + Eigen::Vector3d(0.02, 0, 0);
  for (int i = 0; i < 3; ++i) r.host.touch_.point[i] = contact(i);
  r.target[1] = r.state[1].position + 0.01;
  const double held[3] = {r.state[0].position, r.state[1].position, r.state[2].position};
  const CycleContext ctx{r.now, 1'000'000, r.cycle};
  ASSERT_EQ(r.b->update(ctx, r.state, r.target), ReturnType::ok);
  for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(r.target[static_cast<std::size_t>(j)], held[j]);
  EXPECT_TRUE(r.b->status().busy);
  EXPECT_EQ(r.host.count(EventKind::touch), 1);
  // Then the gaze goes to where the reverse network puts the hand.
  r.run(1.0, [&] { return !r.b->status().busy; });
  EXPECT_FALSE(r.b->status().busy);
  for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(r.state[static_cast<std::size_t>(j)].position, held[j]);
  const Eigen::Vector3d c = left_camera_in_root(kSim.stereo, r.state[3].position, r.state[4].position).inverse() * r.hand();
  double u = 0, v = 0;
  ASSERT_TRUE(project(kSim.stereo.intrinsics, c, u, v));
  EXPECT_LT(std::hypot(u - kSim.stereo.intrinsics.cx, v - kSim.stereo.intrinsics.cy), 1.0);
  const Event* obstacle = r.host.last(EventKind::obstacle);
  ASSERT_NE(obstacle, nullptr);
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(obstacle->position[i], contact(i));
  ASSERT_EQ(r.host.cancelled.size(), 1u) << "after_contact abort: what ran gives up";
  // Still touching: no second engagement until the contact is gone.
  r.run(0.2, [] { return false; });
  EXPECT_EQ(r.host.count(EventKind::touch), 1);
}

TEST(StopToFixate, ATouchWhileTheArmRestsIsNotAReflexAndWaitHoldsUntilStopped) {
  Rig r("stop_to_fixate", {{"after_contact", "wait"}, {"saccade_s", "0.1"}, {"hold_s", "0"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  r.host.touch_.contact = true;
  r.run(0.2, [] { return false; });
  EXPECT_FALSE(r.b->status().busy) << "nothing moved";
  r.host.touch_.contact = false;
  r.step();
  r.host.touch_.contact = true;
  r.target[0] = r.state[0].position + 0.05;
  r.step();
  EXPECT_TRUE(r.b->status().busy);
  r.run(1.0, [] { return false; });
  EXPECT_TRUE(r.b->status().busy) << "wait: held until a stop";
  EXPECT_TRUE(r.host.cancelled.empty());
  r.b->cancel("stopped");
  EXPECT_FALSE(r.b->status().busy);
}

TEST(StopToFixate, AJointHeldShortOfItsCommandIsAStallTakenLikeATouch) {
  Rig r("stop_to_fixate", {{"saccade_s", "0.2"}, {"hold_s", "0.1"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  // J2 moving freely for 0.3 s: no stall.
  for (int i = 0; i < 300; ++i) {
    r.target[1] = r.state[1].position - 0.0002;
    ASSERT_EQ(r.step(), ReturnType::ok);
  }
  EXPECT_FALSE(r.b->status().busy);
  EXPECT_EQ(r.host.count(EventKind::stall), 0);
  // Then held where it is (its link met something), still commanded on.
  r.stuck[1] = true;
  const double held[3] = {r.state[0].position, r.state[1].position, r.state[2].position};
  int engaged_at = -1;
  for (int i = 0; i < 400 && engaged_at < 0; ++i) {
    r.target[1] = held[1] + 0.0005 * i;
    ASSERT_EQ(r.step(), ReturnType::ok);
    if (r.b->status().busy) engaged_at = i;
  }
  // 0.03 rad short after 60 cycles, then 0.15 s without moving.
  ASSERT_GE(engaged_at, 0) << "no stall seen";
  EXPECT_NEAR(engaged_at, 60 + 150, 3);
  const Event* stall = r.host.last(EventKind::stall);
  ASSERT_NE(stall, nullptr);
  const std::string text = stall->text;
  EXPECT_NE(text.find("upper arm or the forearm"), std::string::npos) << text;
  EXPECT_NE(text.find("J2 0.1"), std::string::npos) << "the joint, and how far short: " << text;
  EXPECT_EQ(text.find("J1"), std::string::npos) << text;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(stall->position[i], r.hand()(i), 1e-9) << "where the hand is";
  EXPECT_EQ(r.host.count(EventKind::touch), 0);
  // As for a touch: the arm's targets become where it is, the gaze fixates
  // the hand, and an obstacle event says it was a stall.
  r.stuck[1] = false;
  r.run(1.0, [&] { return !r.b->status().busy; });
  for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(r.state[static_cast<std::size_t>(j)].position, held[j]);
  const Eigen::Vector3d c =
      left_camera_in_root(kSim.stereo, r.state[3].position, r.state[4].position).inverse() * r.hand();
  double u = 0, v = 0;
  ASSERT_TRUE(project(kSim.stereo.intrinsics, c, u, v));
  EXPECT_LT(std::hypot(u - kSim.stereo.intrinsics.cx, v - kSim.stereo.intrinsics.cy), 1.0);
  const Event* obstacle = r.host.last(EventKind::obstacle);
  ASSERT_NE(obstacle, nullptr);
  EXPECT_NE(std::string(obstacle->text).find("stalled"), std::string::npos) << obstacle->text;
  // Where: the upper arm's outer two thirds (J2 held, J3 not pushing),
  // moved by the link's radius the way J2 pushed it.
  ASSERT_TRUE(obstacle->has_end);
  const ArmModel arm;
  const ArmPoints at = arm_points(arm, held[0], held[1], held[2]);
  const ArmPoints on = arm_points(arm, held[0], held[1] + 0.1, held[2]);
  const Eigen::Vector3d shift = (on.elbow - at.elbow).normalized() * arm.link_radius;
  const Eigen::Vector3d a(obstacle->position[0], obstacle->position[1], obstacle->position[2]);
  const Eigen::Vector3d b(obstacle->end[0], obstacle->end[1], obstacle->end[2]);
  EXPECT_LT((a - (at.shoulder + (at.elbow - at.shoulder) / 3.0 + shift)).norm(), 1e-3);
  EXPECT_LT((b - (at.elbow + shift)).norm(), 1e-3);
  ASSERT_EQ(r.host.cancelled.size(), 1u);
}

TEST(StopToFixate, AStalledDistalJointSaysTheForearmAndLimitsAreNoStall) {
  Rig r("stop_to_fixate", {{"saccade_s", "0.1"}, {"hold_s", "0"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  // Commanded past J1's limit, it rests at the limit: not a stall.
  r.target[0] = r.layout.joints()[0].max_position + 0.5;
  r.run(1.0, [] { return false; });
  EXPECT_FALSE(r.b->status().busy);
  EXPECT_EQ(r.host.count(EventKind::stall), 0);
  r.target[0] = r.state[0].position;
  // J3 held.
  r.stuck[2] = true;
  r.target[2] = r.state[2].position + 0.05;
  r.run(1.0, [&] { return r.b->status().busy; });
  ASSERT_TRUE(r.b->status().busy);
  const Event* stall = r.host.last(EventKind::stall);
  ASSERT_NE(stall, nullptr);
  EXPECT_NE(std::string(stall->text).find("the forearm"), std::string::npos) << stall->text;
  EXPECT_NE(std::string(stall->text).find("J3 0.05"), std::string::npos) << stall->text;
}

TEST(StopToFixate, ALateCycleIsNoStallAndAContactNobodyCanPlaceIsNoObstacle) {
  Rig r("stop_to_fixate", {{"saccade_s", "0.1"}, {"hold_s", "0"}});
  ASSERT_TRUE(r.attach().ok());  // no reverse network: the hand cannot be placed (the links can)
  r.stuck[1] = true;
  r.target[1] = r.state[1].position + 0.05;
  r.run(0.01, [] { return false; });
  // The clock jumps 0.3 s (a late cycle): the joint had no time to move.
  r.now += 300'000'000;
  r.run(0.02, [] { return false; });
  EXPECT_FALSE(r.b->status().busy) << "30 cycles are not 0.15 s of a servo's time";
  r.run(0.3, [&] { return r.b->status().busy; });
  ASSERT_TRUE(r.b->status().busy) << "150 cycles are";
  r.stuck[1] = false;
  r.run(1.0, [&] { return !r.b->status().busy; });
  // A stalled link is where the arm's description puts it.
  ASSERT_EQ(r.host.count(EventKind::obstacle), 1);
  EXPECT_TRUE(r.host.last(EventKind::obstacle)->has_end);
  // A touch the sensor cannot place, and no reverse network for the hand:
  // where it is, nobody knows.
  for (int i = 0; i < 20; ++i) {
    r.target[1] = r.state[1].position + 0.002;
    ASSERT_EQ(r.step(), ReturnType::ok);
  }
  r.host.touch_.contact = true;
  r.host.touch_.point_known = false;
  r.target[1] = r.state[1].position + 0.01;
  r.run(1.0, [&] { return r.b->status().busy; });
  r.host.touch_.contact = false;
  r.run(1.0, [&] { return !r.b->status().busy; });
  EXPECT_EQ(r.host.count(EventKind::obstacle), 1) << "the touch is no obstacle";
  bool said = false;
  for (const Event& e : r.host.events)
    said = said || std::string(e.text).find("not in the obstacle map") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(StopToFixate, BadAfterContactIsRefusedByName) {
  ComponentPtr c = test::make_component("stop_to_fixate");
  Params p("p");
  p.add_scalar("after_contact", "bounce", "f:3");
  const Result r = c->on_configure(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("after_contact"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("bounce"), std::string::npos) << r.message();
}

// ---- gaze -------------------------------------------------------------------

// How far from the image centre a root-frame point is, at the rig's head.
double off_centre_px(const Rig& r, const Eigen::Vector3d& root) {
  const Eigen::Vector3d c =
      left_camera_in_root(kSim.stereo, r.state[3].position, r.state[4].position).inverse() * root;
  double u = 0, v = 0;
  if (!project(kSim.stereo.intrinsics, c, u, v)) return 1e9;
  return std::hypot(u - kSim.stereo.intrinsics.cx, v - kSim.stereo.intrinsics.cy);
}

Goal simple_goal(GoalKind kind, std::uint64_t id, const Eigen::Vector3d& target = Eigen::Vector3d::Zero()) {
  Goal g;
  g.kind = kind;
  std::strcpy(g.ticket.client, "test");
  g.ticket.request_id = id;
  for (int i = 0; i < 3; ++i) g.target[i] = target(i);
  return g;
}

TEST(Gaze, LookFixatesThePointAndRefusesOneBeyondTheHeadsRange) {
  Rig r("gaze", {{"saccade_s", "0.2"}});
  ASSERT_TRUE(r.attach().ok());
  ASSERT_TRUE(r.b->accepts(GoalKind::look) && r.b->accepts(GoalKind::track));
  ASSERT_FALSE(r.b->accepts(GoalKind::reach));
  const Eigen::Vector3d p = reachable_target();
  ASSERT_GT(off_centre_px(r, p), 30) << "the point starts off the centre";
  const double arm[3] = {r.state[0].position, r.state[1].position, r.state[2].position};
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::look, 3, p)), nullptr);
  EXPECT_NE(r.b->on_goal(simple_goal(GoalKind::look, 4, p)), nullptr) << "busy";
  r.run(2, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_EQ(done->ticket.request_id, 3u);
  EXPECT_LT(off_centre_px(r, p), 1.0);
  for (int j = 0; j < 3; ++j) EXPECT_DOUBLE_EQ(r.state[static_cast<std::size_t>(j)].position, arm[j]) << "the arm is left alone";

  // The table just in front of the arm: more tilt than the head has.
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::look, 5, Eigen::Vector3d(0.32, 0.05, 0.02))), nullptr);
  r.run(1, [&] { return !r.b->status().busy; });
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << r.host.events.back().text;
  EXPECT_EQ(failed->ticket.request_id, 5u);
  EXPECT_NE(std::string(failed->text).find("look: beyond the head's pan/tilt range"), std::string::npos)
      << failed->text;
  EXPECT_NE(std::string(failed->text).find("px from the image centre"), std::string::npos) << failed->text;
  EXPECT_DOUBLE_EQ(r.state[4].position, platform_layout().joints()[4].max_position) << "at the limit";
}

TEST(Gaze, TrackSaccadesToTheSalienceAndHoldsItAsItMovesUntilStopped) {
  Rig r("gaze", {{"saccade_s", "0.15"}, {"progress_s", "0.5"}});
  ASSERT_TRUE(r.attach().ok());
  r.state[3].position = r.target[3] = 0.25;  // the hand starts off the centre
  ASSERT_GT(off_centre_px(r, r.hand()), 60);
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::track, 8)), nullptr);
  r.run(1.5, [] { return false; });
  EXPECT_LT(off_centre_px(r, r.hand()), 8.0) << "the innate saccade, then fixation";
  // The arm moves on; the gaze follows.
  for (int k = 0; k < 40; ++k) {
    r.state[0].position = r.target[0] = r.state[0].position + 0.004;
    r.run(0.05, [] { return false; });
  }
  r.run(1.0, [] { return false; });
  EXPECT_LT(off_centre_px(r, r.hand()), 8.0);
  EXPECT_TRUE(r.b->status().busy);
  EXPECT_GE(r.host.count(EventKind::progress), 3);
  r.b->cancel("stopped");
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << "stop is a track's normal end";
  EXPECT_EQ(done->ticket.request_id, 8u);
  EXPECT_FALSE(r.b->status().busy);
}

TEST(Gaze, TrackFailsWhenNothingIsSalientAndEndsAtItsTimeout) {
  Rig r("gaze", {{"lost_s", "0.5"}});
  ASSERT_TRUE(r.attach().ok());
  r.see_hand = false;
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::track, 1)), nullptr);
  r.run(2, [&] { return !r.b->status().busy; });
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << r.host.events.back().text;
  EXPECT_STREQ(failed->text, "track: nothing salient in view");

  r.see_hand = true;
  Goal g = simple_goal(GoalKind::track, 2);
  g.timeout_s = 0.4;
  ASSERT_EQ(r.b->on_goal(g), nullptr);
  r.run(2, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr);
  EXPECT_EQ(done->ticket.request_id, 2u);
  EXPECT_STREQ(done->text, "track: tracked for the time asked");
}

// ---- calibrate_saccades -------------------------------------------------------

TEST(Gaze, CalibrateSaccadesLearnsTheMountTheModelGotWrongAndItsMapTakesFewerSaccades) {
  // The behaviour (and the eye) are told a camera mount 10 degrees off.
  const Eigen::Vector3d error = Eigen::Vector3d(3.0, -4.0, 8.5) * (M_PI / 180.0);
  const StereoModel told = turned(kSim.stereo, error);
  Rig r("gaze", {{"saccade_s", "0.1"}, {"calibrate_settle_s", "0.05"}});
  r.host.model = &told;
  ASSERT_TRUE(r.attach().ok());
  ASSERT_TRUE(r.b->accepts(GoalKind::calibrate_saccades));
  r.state[3].position = r.target[3] = 0.15;  // the hand starts off the centre
  const Eigen::Vector3d hand = r.hand();
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::calibrate_saccades, 9)), nullptr);
  r.run(60, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "no event" : r.host.events.back().text);
  EXPECT_EQ(done->ticket.request_id, 9u);
  EXPECT_NE(std::string(done->text).find("calibrate saccades: learned from "), std::string::npos) << done->text;
  EXPECT_EQ(r.host.count(EventKind::progress), 26) << "one per view";
  ASSERT_EQ(r.host.maps.size(), 1u);
  const SaccadeMap& m = r.host.maps[0];
  EXPECT_EQ(m.width, 1024);
  EXPECT_EQ(m.height, 768);
  // 26 planned views: some fall beyond the head's 16.5 degrees of tilt and
  // are clamped to its limit, which is still a view.
  EXPECT_GE(m.views, 20);
  EXPECT_LT(m.rms_px, 0.01) << "exact percepts, ideal servos";
  // The mount as learned undoes the error.
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(m.mount_rotation[i], -error(i), 1e-4) << i;
  EXPECT_NEAR(m.depth, (left_camera_in_root(kSim.stereo, m.pan0, m.tilt0).inverse() * hand).norm(), 1e-6);
  EXPECT_NEAR((hand - r.hand()).norm(), 0, 1e-12) << "the arm is left alone";

  // Against the truth: the learned map is the true camera's innate map
  // at the same head pose and depth.
  vision::Retina truth(kSim.stereo.intrinsics), innate_wrong(told.intrinsics), learned(told.intrinsics);
  truth.build_saccade_map(kSim.stereo, m.pan0, m.tilt0, m.depth);
  innate_wrong.build_saccade_map(told, m.pan0, m.tilt0, m.depth);
  ASSERT_TRUE(learned.use_saccade_map(m));
  const SaccadeMap t = truth.saccade_map(), w = innate_wrong.saccade_map();
  double worst_learned = 0, worst_innate = 0;
  for (int j = 0; j < SaccadeMap::kCells; ++j) {
    worst_learned = std::max({worst_learned, std::hypot(m.inner_pan[j] - t.inner_pan[j], m.inner_tilt[j] - t.inner_tilt[j]),
                              std::hypot(m.outer_pan[j] - t.outer_pan[j], m.outer_tilt[j] - t.outer_tilt[j])});
    worst_innate = std::max({worst_innate, std::hypot(w.inner_pan[j] - t.inner_pan[j], w.inner_tilt[j] - t.inner_tilt[j]),
                             std::hypot(w.outer_pan[j] - t.outer_pan[j], w.outer_tilt[j] - t.outer_tilt[j])});
  }
  EXPECT_LT(worst_learned, 1e-4) << "rad";
  EXPECT_GT(worst_innate, 0.03) << "the wrong mount's innate map is off";

  // Saccades to the central area, from head poses all around the point.
  const test::SaccadeCount n = test::compare_saccades(learned, innate_wrong, kSim.stereo, hand, m.pan0, m.tilt0, 200);
  std::printf("saccades to the central area from %d head poses: learned %d, innate with the wrong mount %d (%d "
              "where learned took more)\n",
              n.points, n.first, n.second, n.first_worse);
  EXPECT_EQ(n.points, 200);
  EXPECT_LT(n.first, n.second);
  // Not at every pose: a cell's saccade is its centre's, and from an outer
  // cell's edge it can leave the point just outside the central area where
  // a wrong map happens to carry it in.
  EXPECT_LE(n.first, 2 * n.points) << "at most outer -> inner -> central";
}

TEST(Gaze, CalibrateSaccadesFailsWhenThePointMovesOrNothingIsSalient) {
  Rig r("gaze", {{"saccade_s", "0.1"}, {"calibrate_settle_s", "0.05"}, {"lost_s", "0.5"}});
  ASSERT_TRUE(r.attach().ok());
  // The hand moves while the head steps: the views fit no still point.
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::calibrate_saccades, 1)), nullptr);
  bool moved = false;
  r.run(60, [&] {
    if (!moved && std::strcmp(r.b->status().phase, "calibration view") == 0) {
      r.state[0].position = r.target[0] = r.state[0].position + 0.05;
      moved = true;
    }
    return !r.b->status().busy;
  });
  ASSERT_TRUE(moved);
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << r.host.events.back().text;
  EXPECT_NE(std::string(failed->text).find("calibrate saccades: the views do not fit one still point (rms "),
            std::string::npos)
      << failed->text;
  EXPECT_TRUE(r.host.maps.empty()) << "no map from a failed calibration";

  r.see_hand = false;
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::calibrate_saccades, 2)), nullptr);
  r.run(5, [&] { return !r.b->status().busy; });
  failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr);
  EXPECT_EQ(failed->ticket.request_id, 2u);
  EXPECT_STREQ(failed->text, "calibrate saccades: nothing salient in view");
  EXPECT_TRUE(r.host.maps.empty());
}

// ---- explore ----------------------------------------------------------------

const Eigen::Vector3d kTableBall(0.32, 0.05, 0.02);  // the default world's target ball

TEST(Explore, ScansFindsTheObjectNotTheHandAsksAndConfirmHandsOnAReach) {
  Rig r("explore", {{"sweep_s", "2"}, {"saccade_s", "0.15"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  r.objects = {kTableBall};
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::confirm, 1)) != nullptr, true)
      << "nothing to confirm before anything is found";
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::explore, 2)), nullptr);
  r.run(15, [&] { return r.host.count(EventKind::progress) > 0; });
  const Event* ask = r.host.last(EventKind::progress);
  ASSERT_NE(ask, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_EQ(ask->ticket.request_id, 2u);
  EXPECT_NE(std::string(ask->text).find("confirm or reject"), std::string::npos) << ask->text;
  const Eigen::Vector3d found(ask->position[0], ask->position[1], ask->position[2]);
  EXPECT_LT((found - kTableBall).norm(), 1e-9) << "the object, not the hand";
  EXPECT_LT(off_centre_px(r, kTableBall), 60) << "in the central area";
  EXPECT_STREQ(r.b->status().phase, "waiting for confirm or reject");
  const double pan = r.state[3].position;
  r.run(0.5, [] { return false; });
  EXPECT_DOUBLE_EQ(r.state[3].position, pan) << "the scan pauses";

  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::confirm, 3)), nullptr);
  ASSERT_EQ(r.host.requested.size(), 1u);
  const Goal& reach = r.host.requested[0];
  EXPECT_EQ(reach.kind, GoalKind::reach);
  EXPECT_EQ(reach.ticket.request_id, 3u) << "the confirm's client gets the reach's replies";
  const Eigen::Vector3d pre_grasp = kTableBall + Eigen::Vector3d(0, -0.05, 0.08);  // reach_offset_m
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(reach.target[i], pre_grasp(i));
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr);
  EXPECT_EQ(done->ticket.request_id, 2u);
  EXPECT_FALSE(r.b->status().busy) << "explore lets go of the head for the reach";
}

TEST(Explore, RejectedObjectsAreIgnoredAndTheScanFailsWhenNothingElseIsThere) {
  Rig r("explore", {{"sweep_s", "1.5"}, {"sweeps", "2"}, {"saccade_s", "0.15"}});
  ExactReverse rev;
  r.host.reverse = &rev;
  ASSERT_TRUE(r.attach().ok());
  r.objects = {kTableBall};
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::explore, 2)), nullptr);
  r.run(15, [&] { return r.host.count(EventKind::progress) > 0; });
  ASSERT_EQ(r.host.count(EventKind::progress), 1);
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::reject, 4)), nullptr);
  r.run(15, [&] { return !r.b->status().busy; });
  EXPECT_EQ(r.host.count(EventKind::progress), 1) << "never asked about it again";
  const Event* rejected = r.host.last(EventKind::goal_done);
  ASSERT_NE(rejected, nullptr);
  EXPECT_EQ(rejected->ticket.request_id, 4u);
  const Event* failed = r.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr) << r.host.events.back().text;
  EXPECT_EQ(failed->ticket.request_id, 2u);
  EXPECT_STREQ(failed->text, "explore: nothing found in the sweeps");
  EXPECT_NE(r.b->on_goal(simple_goal(GoalKind::reject, 5)), nullptr) << "nothing to reject";
  EXPECT_TRUE(r.host.requested.empty());
}

TEST(Explore, AScanRangeBeyondTheHeadIsRefused) {
  ComponentPtr c = test::make_component("explore");
  Params p("p");
  p.add_sequence("scan_pan", {"-3.0", "3.0"}, "f:4");
  ASSERT_TRUE(c->on_configure(p).ok());
  const Result r = c->as_behaviour()->bind(platform_layout());
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("scan_pan"), std::string::npos) << r.message();
}

// ---- grasp ------------------------------------------------------------------

TEST(Grasp, OpensApproachesClosesAndLiftsByTheConfiguredOffsets) {
  Rig r("grasp", {{"move_s", "0.3"}, {"open_s", "0.1"}});
  ASSERT_TRUE(r.attach().ok());
  const double start[3] = {r.state[0].position, r.state[1].position, r.state[2].position};
  const double head[2] = {r.state[3].position, r.state[4].position};
  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::grasp, 6)), nullptr);
  r.run(5, [&] { return !r.b->status().busy; });
  const Event* done = r.host.last(EventKind::goal_done);
  ASSERT_NE(done, nullptr) << (r.host.events.empty() ? "" : r.host.events.back().text);
  EXPECT_STREQ(done->text, "grasp: grasped and lifted");
  EXPECT_EQ(r.host.gripper_commands, (std::vector<bool>{false, true})) << "open, then close";
  const double lift[3] = {0, 0.2, 0};  // the defaults: no approach, J2 up 0.2 rad
  for (int j = 0; j < 3; ++j)
    EXPECT_NEAR(r.state[static_cast<std::size_t>(j)].position, start[j] + lift[j], 1e-9);
  EXPECT_DOUBLE_EQ(r.state[3].position, head[0]);
  EXPECT_DOUBLE_EQ(r.state[4].position, head[1]);

  ASSERT_EQ(r.b->on_goal(simple_goal(GoalKind::release, 7)), nullptr);
  r.run(2, [&] { return !r.b->status().busy; });
  EXPECT_STREQ(r.host.last(EventKind::goal_done)->text, "release: released");
  EXPECT_EQ(r.host.gripper_commands.back(), false);
}

TEST(Grasp, FailsWithoutLiftingWhenTheGripperDoesNotClose) {
  Rig q("grasp", {{"move_s", "0.2"}, {"open_s", "0"}, {"close_timeout_s", "0.3"}});
  q.host.gripper_works = false;
  ASSERT_TRUE(q.attach().ok());
  const double j2 = q.state[1].position;
  ASSERT_EQ(q.b->on_goal(simple_goal(GoalKind::grasp, 9)), nullptr);
  q.run(3, [&] { return !q.b->status().busy; });
  const Event* failed = q.host.last(EventKind::goal_failed);
  ASSERT_NE(failed, nullptr);
  EXPECT_STREQ(failed->text, "grasp: the gripper did not close in time");
  EXPECT_DOUBLE_EQ(q.state[1].position, j2) << "not lifted";
}

TEST(Grasp, ABadOffsetIsRefusedByName) {
  ComponentPtr c = test::make_component("grasp");
  Params p("p");
  p.add_sequence("lift", {"0", "0.2"}, "f:7");
  const Result r = c->on_configure(p);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.message().find("lift"), std::string::npos) << r.message();
}

}  // namespace
}  // namespace handeye
