// The eye on frames the simulator draws, against the simulator's ground
// truth: salience, 3-D, the retina's geometry (paper A eqs. 1-4) and
// saccades.
#include "eye.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "handeye/saccades.hpp"
#include "handeye/stereo_geometry.hpp"
#include "renderer.hpp"
#include "support/plugin_component.hpp"
#include "sim_robot.hpp"
#include "world.hpp"
#include "kinematics.hpp"

namespace handeye::vision {
namespace {

using sim::default_config;
using sim::Renderer;
using sim::SceneState;
using sim::SimConfig;
using sim::World;

World world(const std::string& objects, const std::string& background = "[205, 205, 210]") {
  World w;
  std::string error;
  EXPECT_TRUE(sim::parse_world("background: " + background + "\nobjects:\n" + objects, "test.yaml",
                               w, error))
      << error;
  return w;
}

std::string ball(double x, double y, double z, const std::string& colour = "[255, 115, 0]",
                 double r = 0.02) {
  return "  - {name: ball, shape: sphere, radius: " + std::to_string(r) + ", position: [" +
         std::to_string(x) + ", " + std::to_string(y) + ", " + std::to_string(z) +
         "], colour: " + colour + "}\n";
}

const char* const kTable =
    "  - {name: table, shape: box, size: [1.0, 1.0, 0.04], position: [0.30, 0.0, -0.02], "
    "colour: [120, 150, 110]}\n";

struct Rig {
  SimConfig c = default_config();
  World w;
  Renderer renderer;
  StereoFrame frame;
  Rig(World world_in, double noise_px = 0.1)
      : w(std::move(world_in)),
        renderer((c.render.disparity_noise_px = noise_px, c.stereo), c.arm, w, c.render) {
    renderer.allocate(frame);
  }
  // Draws with the arm turned away, the head at (pan, tilt).
  const StereoFrame& look(double pan, double tilt) {
    SceneState s;
    const auto& cal = c.calibration;
    s.arm[0] = cal[sim::kJ1].to_rad(430);
    s.arm[1] = cal[sim::kJ2].to_rad(600);
    s.arm[2] = cal[sim::kJ3].to_rad(700);
    s.pan = s.measured_pan = pan;
    s.tilt = s.measured_tilt = tilt;
    s.ball_in_gripper = false;
    renderer.render(s, frame);
    frame.head_pan = pan;
    frame.head_tilt = tilt;
    return frame;
  }
  // Where a root-frame point appears in the left image.
  Eigen::Vector2d pixel(const Eigen::Vector3d& p, double pan, double tilt) const {
    const Eigen::Vector3d q = left_camera_in_root(c.stereo, pan, tilt).inverse() * p;
    double u = 0, v = 0;
    project(c.stereo.intrinsics, q, u, v);
    return {u, v};
  }
  // A head pose that looks straight at p.
  void aim(const Eigen::Vector3d& p, double& pan, double& tilt) const {
    const Eigen::Vector2d px = pixel(p, 0, 0.8);
    const Eigen::Vector3d cam = left_camera_in_root(c.stereo, 0, 0.8).inverse() * p;
    double dp = 0, dt = 0;
    ASSERT_TRUE(foveate(c.stereo, 0, 0.8, px.x(), px.y(), cam.norm(), dp, dt));
    pan = dp;
    tilt = 0.8 + dt;
  }
};

TEST(Retina, GeometryIsPaperAEquationsOneToFour) {
  CameraIntrinsics k{1024, 768, 800, 800, 512, 384};
  Retina r(k);
  const double d2 = 586.52 * (std::pow(1.1055, 2) - 1), d3 = 586.52 * (std::pow(1.1055, 3) - 1);
  EXPECT_NEAR(r.distance(2), d2, 1e-9);
  EXPECT_NEAR(r.distance(3), d3, 1e-9);
  EXPECT_NEAR(r.radius(2), d2 * M_PI * 0.13, 1e-9);
  EXPECT_NEAR(r.radius(3), d3 * M_PI * 0.13, 1e-9);
  EXPECT_NEAR(d2, 130.29, 0.01);
  EXPECT_NEAR(d3, 205.91, 0.01);
  EXPECT_NEAR(r.central_radius(), d2 - d2 * M_PI * 0.13, 1e-9);
  for (int j = 1; j <= 12; ++j) {
    const auto& in = r.inner()[static_cast<std::size_t>(j - 1)];
    const auto& out = r.outer()[static_cast<std::size_t>(j - 1)];
    EXPECT_NEAR(in.beta, j * M_PI / 6, 1e-12);
    EXPECT_NEAR(in.u, 512 + d2 * std::cos(j * M_PI / 6), 1e-9);
    EXPECT_NEAR(in.v, 384 - d2 * std::sin(j * M_PI / 6), 1e-9);
    EXPECT_NEAR(out.u, 512 + d3 * std::cos(j * M_PI / 6), 1e-9);
    // Eq. 4's boundary points are on the cell's circle: they classify into
    // that ring (or a neighbour where cells overlap), never outside.
    for (int n = 0; n < 100; ++n) {
      const double a = n * M_PI / 50;
      const double x = 0.999 * in.radius * std::cos(a) + d2 * std::cos(in.beta);
      const double y = 0.999 * in.radius * std::sin(a) + d2 * std::sin(in.beta);
      const auto w = r.classify(512 + x, 384 - y);
      EXPECT_TRUE(w.area == RetinaArea::inner || w.area == RetinaArea::central) << j << " " << n;
    }
  }
  EXPECT_EQ(r.classify(512, 384).area, RetinaArea::central);
  EXPECT_EQ(r.classify(512 + d2, 384).area, RetinaArea::inner);
  EXPECT_EQ(r.classify(512 + d2, 384).cell, 11);  // beta = 2 pi
  EXPECT_EQ(r.classify(512, 384 - d3).area, RetinaArea::outer);
  EXPECT_EQ(r.classify(512, 384 - d3).cell, 2);  // beta = pi / 2
  EXPECT_EQ(r.classify(5, 5).area, RetinaArea::outside);
  // Scaled to the image: a 640-wide image has the paper's geometry times 0.625.
  Retina small(CameraIntrinsics{640, 480, 500, 500, 320, 240});
  EXPECT_NEAR(small.distance(3), 0.625 * d3, 1e-9);
  EXPECT_NEAR(small.radius(2), 0.625 * d2 * M_PI * 0.13, 1e-9);
}

TEST(Eye, SalientCentroidAndThreeDMatchTheGroundTruth) {
  // A ball 0.5 m from the camera on its optical axis, then at other places
  // in the view.
  const SimConfig c = default_config();
  double pan = 0.1, tilt = 0.75;
  const Eigen::Isometry3d cam0 = left_camera_in_root(c.stereo, pan, tilt);
  const Eigen::Vector3d truth = cam0 * Eigen::Vector3d(0, 0, 0.5);
  ASSERT_GT(truth.z(), 0.02) << "above the table";
  Rig rig(world(std::string(kTable) + ball(truth.x(), truth.y(), truth.z())));
  EyeParams p;
  Eye eye(rig.c.stereo, p);
  const Eigen::Vector3d cam = cam0.inverse() * truth;
  PerceptSet out;
  eye.process(rig.look(pan, tilt), out);
  ASSERT_EQ(out.count, 1);
  const Percept& b = out.items[0];
  const Eigen::Vector2d px = rig.pixel(truth, pan, tilt);
  EXPECT_NEAR(b.u, px.x(), 1.5);
  EXPECT_NEAR(b.v, px.y(), 1.5);
  EXPECT_EQ(b.area, RetinaArea::central);
  ASSERT_TRUE(b.has_position);
  const Eigen::Vector3d root(b.position_root[0], b.position_root[1], b.position_root[2]);
  EXPECT_LT((root - truth).norm(), 0.005) << "3-D error at " << cam.norm() << " m";
  std::printf("3-D error %.2f mm at %.3f m; centroid error %.2f, %.2f px\n",
              1e3 * (root - truth).norm(), cam.norm(), b.u - px.x(), b.v - px.y());
  EXPECT_NEAR(b.size_m, 0.04, 0.004);
  // Across the view: the centroid stays within 1.5 px wherever the ball is.
  for (double dp : {-0.25, -0.12, 0.0, 0.12, 0.25}) {
    for (double dt : {-0.15, 0.0, 0.15}) {
      eye.process(rig.look(pan + dp, tilt + dt), out);
      const Eigen::Vector2d q = rig.pixel(truth, pan + dp, tilt + dt);
      const bool inside = q.x() > 20 && q.x() < 1004 && q.y() > 20 && q.y() < 748;
      if (!inside) continue;
      ASSERT_EQ(out.count, 1) << dp << " " << dt;
      EXPECT_NEAR(out.items[0].u, q.x(), 1.5) << dp << " " << dt;
      EXPECT_NEAR(out.items[0].v, q.y(), 1.5) << dp << " " << dt;
      EXPECT_EQ(out.items[0].has_position, out.items[0].area == RetinaArea::central);
    }
  }
}

// The ball in the gripper, partly hidden by the forearm: the visible part's
// centroid and extent are off by up to the ball's radius; a sphere fitted to
// its 3-D points is not.
TEST(Eye, TheHandsBallPartlyHiddenByTheArmIsLocatedByItsSphere) {
  Rig rig(world(kTable));
  const double poses[][3] = {{0.1, 0.4, -1.2}, {-0.1, 0.6, -1.5}, {0.2, 0.3, -0.9}, {0.0, 0.8, -1.8}};
  double worst_fit = 0, worst_plain = 0;
  for (const auto& q : poses) {
    const Eigen::Vector3d hand = sim::arm_forward_kinematics(rig.c.arm, q[0], q[1], q[2]).hand;
    double pan = 0, tilt = 0;
    ASSERT_TRUE(fixation(rig.c.stereo, hand, 0, 0.8, pan, tilt));
    SceneState st;
    for (int i = 0; i < 3; ++i) st.arm[i] = q[i];
    st.pan = st.measured_pan = pan;
    st.tilt = st.measured_tilt = tilt;
    rig.renderer.render(st, rig.frame);
    rig.frame.head_pan = pan;
    rig.frame.head_tilt = tilt;
    for (bool fit : {true, false}) {
      EyeParams ep;
      ep.fit_spheres = fit;
      ep.fit_circles = fit;
      Eye eye(rig.c.stereo, ep);
      PerceptSet out;
      eye.process(rig.frame, out);
      ASSERT_GE(out.count, 1);
      const Percept& p = out.items[0];
      if (!p.has_position) {
        EXPECT_FALSE(fit) << "the fit needs no window around the centroid";
        continue;
      }
      const double e =
          (Eigen::Vector3d(p.position_root[0], p.position_root[1], p.position_root[2]) - hand).norm();
      (fit ? worst_fit : worst_plain) = std::max(fit ? worst_fit : worst_plain, e);
      if (fit) {
        EXPECT_NEAR(p.size_m, 2 * rig.c.arm.ball_radius, 0.001);
      }
    }
  }
  EXPECT_LT(worst_fit, 0.001);
  EXPECT_GT(worst_plain, 0.004) << "the arm hides enough of the ball to matter";
}

// The same ball seen off-centre, where the eye gives no 3-D: its image
// position is its outline's circle's centre, on the ball centre's
// projection, where the visible part's centroid is pixels off.
TEST(Eye, TheHandsBallPartlyHiddenByTheArmIsPlacedInTheImageByItsOutline) {
  Rig rig(world(kTable));
  const double poses[][3] = {{0.1, 0.4, -1.2}, {-0.1, 0.6, -1.5}, {0.2, 0.3, -0.9}, {0.0, 0.8, -1.8}};
  double worst_circle = 0, worst_centroid = 0;
  int seen = 0;
  for (const auto& q : poses) {
    const Eigen::Vector3d hand = sim::arm_forward_kinematics(rig.c.arm, q[0], q[1], q[2]).hand;
    double pan = 0, tilt = 0;
    ASSERT_TRUE(fixation(rig.c.stereo, hand, 0, 0.8, pan, tilt));
    for (const auto& [dp, dt] : {std::pair{0.0, 0.0}, {0.2, 0.0}, {-0.2, 0.1}, {0.1, -0.15}}) {
      SceneState st;
      for (int i = 0; i < 3; ++i) st.arm[i] = q[i];
      st.pan = st.measured_pan = pan + dp;
      st.tilt = st.measured_tilt = tilt + dt;
      rig.renderer.render(st, rig.frame);
      rig.frame.head_pan = st.pan;
      rig.frame.head_tilt = st.tilt;
      const Eigen::Vector2d truth = rig.pixel(hand, st.pan, st.tilt);
      if (truth.x() < 40 || truth.x() > 984 || truth.y() < 40 || truth.y() > 728) continue;
      ++seen;
      for (bool circle : {true, false}) {
        EyeParams ep;
        ep.fit_circles = circle;
        Eye eye(rig.c.stereo, ep);
        PerceptSet out;
        eye.process(rig.frame, out);
        ASSERT_GE(out.count, 1);
        const double e = std::hypot(out.items[0].u - truth.x(), out.items[0].v - truth.y());
        double& worst = circle ? worst_circle : worst_centroid;
        worst = std::max(worst, e);
      }
    }
  }
  EXPECT_GE(seen, 10);
  EXPECT_LT(worst_circle, 1.5) << "px";
  EXPECT_GT(worst_centroid, 6.0) << "px: the arm hides enough of the ball to matter";
}

TEST(Eye, ABallTheImagesEdgeCutsIsClipped) {
  const SimConfig c = default_config();
  const double pan = 0.1, tilt = 0.75;
  const Eigen::Vector3d truth = left_camera_in_root(c.stereo, pan, tilt) * Eigen::Vector3d(0, 0, 0.5);
  Rig rig(world(std::string(kTable) + ball(truth.x(), truth.y(), truth.z())));
  Eye eye(rig.c.stereo, EyeParams{});
  PerceptSet out;
  eye.process(rig.look(pan, tilt), out);
  ASSERT_EQ(out.count, 1);
  EXPECT_FALSE(out.items[0].clipped);
  // Tilted until the ball's centre is 5 px inside the top edge: half of it
  // is out of view.
  double t = tilt;
  while (rig.pixel(truth, pan, t).y() > 5 && t < tilt + 1) t += 0.001;
  ASSERT_LT(rig.pixel(truth, pan, t).y(), 6);
  eye.process(rig.look(pan, t), out);
  ASSERT_EQ(out.count, 1);
  EXPECT_TRUE(out.items[0].clipped);
  EXPECT_FALSE(out.items[0].has_position);
}

TEST(Eye, TwoColoursGiveTwoPerceptsAndNothingSalientGivesNone) {
  const std::string blue_box =
      "  - {name: box, shape: box, size: [0.05, 0.05, 0.05], position: [0.30, -0.08, 0.025], "
      "colour: [20, 60, 230]}\n";
  Rig rig(world(std::string(kTable) + ball(0.30, 0.06, 0.02) + blue_box));
  EyeParams p;
  SalienceParams blue;
  blue.target = Channel::blue;
  p.colours = {SalienceParams{}, blue};
  Eye eye(rig.c.stereo, p);
  double pan = 0, tilt = 0;
  rig.aim(Eigen::Vector3d(0.30, 0.0, 0.02), pan, tilt);
  PerceptSet out;
  eye.process(rig.look(pan, tilt), out);
  ASSERT_EQ(out.count, 2);
  const Percept& a = out.items[0].colour == 0 ? out.items[0] : out.items[1];
  const Percept& b = out.items[0].colour == 0 ? out.items[1] : out.items[0];
  EXPECT_EQ(a.colour, 0);
  EXPECT_EQ(b.colour, 1);
  const Eigen::Vector2d pa = rig.pixel({0.30, 0.06, 0.02}, pan, tilt);
  EXPECT_NEAR(a.u, pa.x(), 1.5);
  EXPECT_LT(a.u + 50, b.u) << "the ball is left of the box in the image (+y is left)";
  // The table alone: nothing.
  Rig empty(world(kTable));
  Eye eye2(empty.c.stereo, EyeParams{});
  eye2.process(empty.look(pan, tilt), out);
  EXPECT_EQ(out.count, 0);
  // A large uniform region that is not the target colour (thesis B's sky:
  // a bright, bluish-white wall filling the view) is never salient, and
  // neither is a dark one.
  for (const char* wall : {"[215, 225, 255]", "[250, 250, 250]", "[25, 12, 10]"}) {
    Rig sky(
        world(std::string(
                  "  - {name: wall, shape: box, size: [0.05, 3.0, 3.0], position: [0.6, 0.0, 0.2], "
                  "colour: ") +
                  wall + "}\n",
              wall));
    Eye eye3(sky.c.stereo, EyeParams{});
    eye3.process(sky.look(0.0, 0.5), out);
    EXPECT_EQ(out.count, 0) << wall;
  }
}

TEST(Eye, SaccadesBringAnyVisibleSalienceToTheCentreInThreeSteps) {
  Rig rig(world(std::string(kTable) + ball(0.30, 0.05, 0.02)));
  Eye eye(rig.c.stereo, EyeParams{});
  const Eigen::Vector3d truth(0.30, 0.05, 0.02);
  double pan0 = 0, tilt0 = 0;
  rig.aim(truth, pan0, tilt0);
  int tried = 0, worst = 0;
  for (double dp = -0.45; dp <= 0.451; dp += 0.15) {
    for (double dt = -0.3; dt <= 0.301; dt += 0.1) {
      double pan = pan0 + dp, tilt = tilt0 + dt;
      const Eigen::Vector2d q = rig.pixel(truth, pan, tilt);
      if (!(q.x() > 15 && q.x() < 1009 && q.y() > 15 && q.y() < 753)) continue;  // not visible
      ++tried;
      int steps = 0;
      PerceptSet out;
      for (;;) {
        eye.process(rig.look(pan, tilt), out);
        ASSERT_GE(out.count, 1) << "lost the ball after " << steps << " saccades from " << dp
                                << ", " << dt;
        if (out.items[0].area == RetinaArea::central) break;
        pan += out.items[0].saccade_pan;
        tilt += out.items[0].saccade_tilt;
        ASSERT_LE(++steps, 3) << "from " << dp << ", " << dt;
      }
      worst = std::max(worst, steps);
    }
  }
  EXPECT_GT(tried, 20);
  RecordProperty("most_saccades", worst);
  std::printf("%d starting poses, at most %d saccades\n", tried, worst);
}

TEST(Eye, ALearnedSaccadeMapReplacesTheInnateOneWhenItFitsTheCamera) {
  const SimConfig c = default_config();
  auto component = test::make_component("eye");
  ASSERT_NE(component, nullptr);
  Vision* v = component->as_vision();
  Params p("p");
  ASSERT_TRUE(component->on_configure(p).ok());
  ASSERT_TRUE(v->bind_camera(c.stereo).ok());
  Retina innate(c.stereo.intrinsics);
  innate.build_saccade_map(c.stereo, 0, 0.8, 0.5);
  SaccadeMap m = innate.saccade_map();
  for (int j = 0; j < SaccadeMap::kCells; ++j) m.inner_pan[j] += 0.01;
  m.width = 640;
  EXPECT_EQ(v->use_saccade_map(m).message(), "the map is for 640x768 images, the camera's are 1024x768");
  m.width = 1024;
  m.outer_tilt[4] = NAN;
  EXPECT_EQ(v->use_saccade_map(m).message(), "the map has a saccade that is not finite or beyond 1.5 rad");
  m.outer_tilt[4] = innate.saccade_map().outer_tilt[4];
  ASSERT_TRUE(v->use_saccade_map(m).ok());

  // A ball in inner cell 12 (straight right of the centre): its percept
  // carries the learned saccade.
  Rig rig(world(std::string(kTable) + ball(0.30, 0.05, 0.02)));
  const Eigen::Vector3d truth(0.30, 0.05, 0.02);
  double pan = 0, tilt = 0;
  rig.aim(truth, pan, tilt);
  PerceptSet out;
  for (double dp = 0; dp < 0.3; dp += 0.005) {
    v->process(rig.look(pan + dp, tilt), out);
    if (out.count > 0 && out.items[0].area == RetinaArea::inner) break;
  }
  ASSERT_GT(out.count, 0);
  ASSERT_EQ(out.items[0].area, RetinaArea::inner);
  const auto j = static_cast<std::size_t>(out.items[0].cell);
  EXPECT_EQ(out.items[0].saccade_pan, m.inner_pan[j]);
  EXPECT_NE(out.items[0].saccade_pan, innate.saccade_map().inner_pan[j]);

  // saccade_map: innate keeps the innate map.
  auto fixed = test::make_component("eye");
  Params q("p");
  q.add_scalar("saccade_map", "innate", "test");
  ASSERT_TRUE(fixed->on_configure(q).ok());
  ASSERT_TRUE(fixed->as_vision()->bind_camera(c.stereo).ok());
  EXPECT_EQ(fixed->as_vision()->use_saccade_map(m).message(), "saccade_map is innate: a learned map is not used");
  Params bad("p");
  bad.add_scalar("saccade_map", "taught", "test");
  const Result r = test::make_component("eye")->on_configure(bad);
  EXPECT_NE(r.message().find("saccade_map"), std::string::npos) << r.message();
  EXPECT_NE(r.message().find("'taught' is not learned or innate"), std::string::npos) << r.message();
}

}  // namespace
}  // namespace handeye::vision

#include "hand_tracker.hpp"
#include "kinematics.hpp"
#include "flow_hand.hpp"

namespace handeye::vision {
namespace {

// A recorded reach: the arm moves from one pose to another over 40 frames,
// the orange ball in the gripper, the head still or panning.
void follow_a_reach(double pan_rate, bool with_expected, int& frames_followed, int& frames,
                    double& on_arm_fraction) {
  Rig rig(world(kTable));
  const auto& cal = rig.c.calibration;
  const double a0[3] = {cal[sim::kJ1].to_rad(470), cal[sim::kJ2].to_rad(560),
                        cal[sim::kJ3].to_rad(640)};
  const double a1[3] = {cal[sim::kJ1].to_rad(500), cal[sim::kJ2].to_rad(520),
                        cal[sim::kJ3].to_rad(560)};
  HandTracker tracker(rig.c.stereo);
  const double pan0 = 0.0, tilt = 0.85;
  frames_followed = frames = 0;
  long arm_features = 0, hand_features = 0;
  for (int f = 0; f <= 40; ++f) {
    const double s = f / 40.0;
    SceneState st;
    for (int j = 0; j < 3; ++j) st.arm[j] = a0[j] + s * (a1[j] - a0[j]);
    st.pan = st.measured_pan = pan0 + pan_rate * f;
    st.tilt = st.measured_tilt = tilt;
    st.ball_in_gripper = true;
    rig.renderer.render(st, rig.frame);
    rig.frame.head_pan = st.pan;
    rig.frame.head_tilt = st.tilt;
    const sim::ArmPose pose =
        sim::arm_forward_kinematics(rig.c.arm, st.arm[0], st.arm[1], st.arm[2]);
    const Eigen::Vector2d hand = rig.pixel(pose.hand, st.pan, st.tilt);
    const cv::Point2d target(hand.x(), hand.y());
    // The commanded motion's image direction, as a behaviour has it from the
    // reverse network: here from the arm's kinematics one frame ahead, in the
    // still camera.
    const double s1 = (f + 1) / 40.0;
    double next[3];
    for (int j = 0; j < 3; ++j) next[j] = a0[j] + s1 * (a1[j] - a0[j]);
    const Eigen::Vector2d ahead = rig.pixel(
        sim::arm_forward_kinematics(rig.c.arm, next[0], next[1], next[2]).hand, st.pan, st.tilt);
    const cv::Point2d expected(ahead.x() - hand.x(), ahead.y() - hand.y());
    const HandEstimate e = tracker.step(rig.frame, with_expected ? &expected : nullptr, &target);
    if (f < 2) continue;
    ++frames;
    // Followed: the hand is inside the moving features' extent (a margin
    // of the ball's image size) and some hand feature is on it.
    const double margin = 25;
    if (e.found && hand.x() > e.left - margin && hand.x() < e.right + margin &&
        hand.y() > e.top - margin && hand.y() < e.bottom + margin &&
        std::hypot(e.offset_u, e.offset_v) < 30) {
      ++frames_followed;
    }
    // Every feature called the hand's should be on the arm, not on the
    // background the head's motion moves.
    for (std::size_t i = 0; i < tracker.features().size(); ++i) {
      if (!tracker.is_hand()[i]) continue;
      ++hand_features;
      const Eigen::Vector2d p(tracker.features()[i].x, tracker.features()[i].y);
      // On the arm: the arm's dark grey or the ball's orange within a few
      // pixels (features sit on edges), in the frame as drawn.
      auto arm_pixel = [&](int u, int v) {
        if (u < 0 || v < 0 || u >= rig.frame.left.width || v >= rig.frame.left.height) return false;
        const std::uint8_t* px =
            &rig.frame.left.data[3 * (static_cast<std::size_t>(v) *
                                          static_cast<std::size_t>(rig.frame.left.width) +
                                      static_cast<std::size_t>(u))];
        const int b = px[0], g = px[1], r = px[2];
        const int hi = std::max({r, g, b}), lo = std::min({r, g, b});
        return (hi < 110 && hi - lo < 30) || (r > 50 && 10 * r > 16 * g && 2 * b < r);
      };
      bool on = false;
      for (int dv = -4; dv <= 4 && !on; ++dv) {
        for (int du = -4; du <= 4 && !on; ++du)
          on = arm_pixel(static_cast<int>(p.x()) + du, static_cast<int>(p.y()) + dv);
      }
      if (on) ++arm_features;
    }
  }
  on_arm_fraction = hand_features > 0
                        ? static_cast<double>(arm_features) / static_cast<double>(hand_features)
                        : 0.0;
}

TEST(HandTracker, FollowsTheGripperAcrossARecordedReach) {
  int followed = 0, frames = 0;
  double on_arm = 0;
  follow_a_reach(0.0, false, followed, frames, on_arm);
  std::printf("head still: followed %d of %d frames, %.0f%% of hand features on the arm\n",
              followed, frames, 100 * on_arm);
  EXPECT_GE(followed, frames * 9 / 10);
  EXPECT_GT(on_arm, 0.9);
}

TEST(HandTracker, TakesOutTheHeadsOwnMotion) {
  int followed = 0, frames = 0;
  double on_arm = 0;
  // The head pans 0.23 deg a frame during the reach; the tracker is told the
  // commanded motion's direction.
  follow_a_reach(0.004, true, followed, frames, on_arm);
  std::printf("head panning: followed %d of %d frames, %.0f%% of hand features on the arm\n",
              followed, frames, 100 * on_arm);
  EXPECT_GE(followed, frames * 8 / 10);
  EXPECT_GT(on_arm, 0.9) << "background features the head's motion moved were taken for the hand";
}

}  // namespace
}  // namespace handeye::vision

namespace handeye::vision {
namespace {

TEST(Eye, StereoDepthWithoutThePerPixelImage) {
  const SimConfig c = default_config();
  for (double range : {0.4, 0.5, 0.7}) {
    const double pan = 0.1, tilt = 0.75;
    const Eigen::Isometry3d cam0 = left_camera_in_root(c.stereo, pan, tilt);
    const Eigen::Vector3d truth = cam0 * Eigen::Vector3d(0.03, -0.02, range);
    Rig rig(world(std::string(kTable) + ball(truth.x(), truth.y(), truth.z())));
    StereoFrame f = rig.look(pan, tilt);
    f.has_points = false;  // a camera without a 3-D image: stereo matching
    const double z_true = (cam0.inverse() * truth).z();
    for (StereoMethod m : {StereoMethod::sad, StereoMethod::bm, StereoMethod::sgbm}) {
      EyeParams p;
      p.stereo = m;
      Eye eye(rig.c.stereo, p);
      PerceptSet out;
      eye.process(f, out);
      ASSERT_EQ(out.count, 1);
      ASSERT_TRUE(out.items[0].has_position) << static_cast<int>(m) << " at " << range;
      const double signed_err = (out.items[0].position[2] - z_true) / z_true;
      const double err = std::fabs(signed_err);
      std::printf("stereo %d at %.2f m: depth error %+.2f%%\n", static_cast<int>(m), z_true,
                  100 * signed_err);
      EXPECT_LT(err, 0.02) << "method " << static_cast<int>(m) << " at " << z_true << " m";
    }
  }
}

}  // namespace
}  // namespace handeye::vision

namespace handeye::vision {
namespace {

// A gripper with nothing salient (no ball): the arm moves for 24 frames to
// a pose and rests for 12, the head looking at where it goes. At rest the
// tracker still holds the hand's features, outlines the moving arm, and
// reach's flow_hand finds the hand's centre at the outline's round end,
// given a prediction 15 mm off (the reverse network's error).
TEST(HandTracker, OutlinesTheArmAtRestAndTheHandsCentreIsFoundAtItsEnd) {
  Rig rig(world(kTable));
  const auto& cal = rig.c.calibration;
  std::uint32_t seed = 3;
  auto uni = [&seed] {  // [-1, 1), the same on every standard library
    seed = seed * 1664525u + 1013904223u;
    return static_cast<double>(seed >> 8) / static_cast<double>(1u << 24) * 2.0 - 1.0;
  };
  constexpr int kTrials = 10;
  int within = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    double a0[3], a1[3];
    for (int j = 0; j < 3; ++j) {
      const double lo = cal[static_cast<std::size_t>(j)].min_rad(), hi = cal[static_cast<std::size_t>(j)].max_rad();
      a1[j] = 0.5 * (lo + hi) + 0.35 * (hi - lo) * uni();
      a0[j] = a1[j] + 0.3 * uni();
    }
    HandTracker tracker(rig.c.stereo);
    const sim::ArmPose pose = sim::arm_forward_kinematics(rig.c.arm, a1[0], a1[1], a1[2]);
    double pan = 0, tilt = 0.8;
    rig.aim(pose.hand, pan, tilt);
    HandEstimate e;
    for (int f = 0; f < 36; ++f) {
      const double s = std::min(1.0, f / 24.0);
      SceneState st;
      for (int j = 0; j < 3; ++j) st.arm[j] = a0[j] + s * (a1[j] - a0[j]);
      st.pan = st.measured_pan = pan;
      st.tilt = st.measured_tilt = tilt;
      st.ball_in_gripper = false;
      rig.renderer.render(st, rig.frame);
      rig.frame.head_pan = pan;
      rig.frame.head_tilt = tilt;
      e = tracker.step(rig.frame);
    }
    const Eigen::Vector3d truth = left_camera_in_root(rig.c.stereo, pan, tilt).inverse() * pose.hand;
    const Eigen::Vector3d predicted = truth + 0.015 * Eigen::Vector3d(uni(), uni(), uni()).normalized();
    HandView view;
    view.found = e.found;
    view.outline = e.outline;
    view.vertex = e.vertex;
    Eigen::Vector3d at;
    const bool found = coordination::flow_hand(view, rig.c.stereo.intrinsics, predicted, rig.c.arm.touch_radius, 0.04, at);
    const double err = found ? (at - truth).norm() : NAN;
    std::printf("trial %d: %d hand features at rest, outline of %d vertices, the hand %s %.1f mm off\n", trial,
                e.features, e.outline, found ? "found" : "not found", 1000 * err);
    if (found && err < 0.005) ++within;
  }
  EXPECT_GE(within, 6) << "the hand's centre within 5 mm";
}

}  // namespace
}  // namespace handeye::vision
