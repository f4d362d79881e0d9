#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "contact.hpp"
#include "kinematics.hpp"
#include "plugin_loader.hpp"
#include "renderer.hpp"
#include "sim_robot.hpp"
#include "support/test_paths.hpp"
#include "world.hpp"

namespace handeye::sim {
namespace {

World load(const std::string& name) {
  World w;
  std::string error;
  EXPECT_TRUE(load_world(test::source_dir() + "/etc/worlds/" + name, w, error)) << error;
  return w;
}

TEST(SimKinematics, ForwardKinematicsMatchesHandComputedPoses) {
  ArmGeometry g;
  g.shoulder = Eigen::Vector3d(0.01, 0.02, 0.25);
  g.upper_arm = 0.2;
  g.forearm = 0.18;
  ArmPose p = arm_forward_kinematics(g, 0, 0, 0);
  EXPECT_TRUE(p.hand.isApprox(Eigen::Vector3d(0.39, 0.02, 0.25), 1e-12)) << p.hand.transpose();
  // J1 90 deg, upper arm straight up, forearm back to horizontal.
  p = arm_forward_kinematics(g, M_PI / 2, M_PI / 2, -M_PI / 2);
  EXPECT_TRUE(p.elbow.isApprox(Eigen::Vector3d(0.01, 0.02, 0.45), 1e-12)) << p.elbow.transpose();
  EXPECT_TRUE(p.hand.isApprox(Eigen::Vector3d(0.01, 0.20, 0.45), 1e-12)) << p.hand.transpose();
  // 30 deg up, elbow folded 60 deg down: the forearm points 30 deg down.
  p = arm_forward_kinematics(g, 0, M_PI / 6, -M_PI / 3);
  const double r = 0.2 * std::cos(M_PI / 6) + 0.18 * std::cos(-M_PI / 6);
  const double z = 0.25 + 0.2 * std::sin(M_PI / 6) + 0.18 * std::sin(-M_PI / 6);
  EXPECT_NEAR(p.hand.x(), 0.01 + r, 1e-12);
  EXPECT_NEAR(p.hand.z(), z, 1e-12);
}

TEST(SimKinematics, HeadTiltLooksDownAndPanTurnsLeft) {
  const SimConfig c = default_config();
  const Eigen::Isometry3d straight = left_camera_in_root(c.stereo, 0, 0);
  // Optical z is the head's forward axis.
  EXPECT_TRUE(straight.linear().col(2).isApprox(Eigen::Vector3d::UnitX(), 1e-12));
  const Eigen::Isometry3d down = left_camera_in_root(c.stereo, 0, 0.5);
  EXPECT_LT(down.linear().col(2).z(), -0.4) << "positive tilt looks down";
  const Eigen::Isometry3d left = left_camera_in_root(c.stereo, 0.5, 0);
  EXPECT_GT(left.linear().col(2).y(), 0.4) << "positive pan looks left";
}

TEST(SimCalibration, TableOneLimitsInDeviceUnitsAndRadians) {
  const SimConfig c = default_config();
  const double expected[5][2] = {{430, 535}, {430, 674}, {372, 808}, {453, 616}, {651, 698}};
  for (int j = 0; j < kJointCount; ++j) {
    EXPECT_EQ(c.calibration[j].min_pw, expected[j][0]);
    EXPECT_EQ(c.calibration[j].max_pw, expected[j][1]);
    EXPECT_NEAR(c.calibration[j].to_pw(c.calibration[j].to_rad(500)), 500, 1e-9);
    EXPECT_NEAR(c.calibration[j].max_rad() - c.calibration[j].min_rad(),
                (expected[j][1] - expected[j][0]) * 0.35 * M_PI / 180, 1e-9);
  }
}

TEST(SimRobot, JointsNeverLeaveTheirLimitsAndOutOfRangeIsCounted) {
  World w = load("default.yaml");
  SimConfig c = default_config();
  c.encoder_noise_units = 0;
  SimRobot robot(c, w);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> any(-2000, 3000);
  std::int64_t t = 0;
  for (int i = 0; i < 5000; ++i) {
    if (i % 50 == 0) {
      for (int j = 0; j < kJointCount; ++j) robot.set_target_pw(j, any(rng));
    }
    t += 1'000'000;
    robot.step(t, 0.001);
    const GroundTruth g = robot.truth();
    for (int j = 0; j < kJointCount; ++j) {
      ASSERT_GE(g.position_pw[j], c.calibration[j].min_pw) << "joint " << j;
      ASSERT_LE(g.position_pw[j], c.calibration[j].max_pw) << "joint " << j;
      ASSERT_GE(robot.encoder_pw(j), c.calibration[j].min_pw);
    }
  }
  EXPECT_GT(robot.clamped_commands(), 100u);
  robot.set_target_pw(kJ1, std::nan(""));
  EXPECT_TRUE(std::isfinite(robot.target_pw(kJ1))) << "NaN keeps the previous target";
}

TEST(SimRobot, ServosMoveAtBoundedSpeed) {
  World w = load("default.yaml");
  SimConfig c = default_config();
  c.encoder_noise_units = 0;
  c.servo_speed[kPan] = 100;  // units per second
  SimRobot robot(c, w);
  const double start = robot.truth().position_pw[kPan];
  robot.set_target_pw(kPan, 616);
  std::int64_t t = 0;
  for (int i = 0; i < 200; ++i) robot.step(t += 1'000'000, 0.001);
  EXPECT_NEAR(robot.truth().position_pw[kPan] - start, 20.0, 1e-6) << "0.2 s at 100 units/s";
  for (int i = 0; i < 2000; ++i) robot.step(t += 1'000'000, 0.001);
  EXPECT_DOUBLE_EQ(robot.truth().position_pw[kPan], 616);
}

TEST(SimContact, SpherePenetrationPointsOnTheObjectSurface) {
  Object box;
  box.shape = Shape::box;
  box.size = Eigen::Vector3d(0.2, 0.2, 0.1);
  box.position = Eigen::Vector3d(0.5, 0, 0.05);
  const Penetration p = sphere_against(Eigen::Vector3d(0.52, 0.01, 0.108), 0.01, box);
  ASSERT_TRUE(p.penetrating);
  EXPECT_NEAR(p.depth, 0.002, 1e-5);
  EXPECT_NEAR(p.point.z(), 0.1, 1e-5) << "on the box's top face";
  EXPECT_FALSE(sphere_against(Eigen::Vector3d(0.52, 0.01, 0.112), 0.01, box).penetrating);
  Object cyl;
  cyl.shape = Shape::cylinder;
  cyl.radius = 0.03;
  cyl.height = 0.2;
  cyl.position = Eigen::Vector3d(0, 0, 0.1);
  const Penetration side = sphere_against(Eigen::Vector3d(0.035, 0, 0.1), 0.01, cyl);
  ASSERT_TRUE(side.penetrating);
  EXPECT_NEAR(side.point.x(), 0.03, 1e-5);
  // On the top rim, from above and a little outside: the nearest point is on
  // the rim's edge, the normal from it to the centre (MPR gave a sideways
  // normal here and a point at the centre's height, 16 mm above the top).
  const Eigen::Vector3d above_rim(0.032, 0, 0.208);
  const Penetration rim = sphere_against(above_rim, 0.01, cyl);
  ASSERT_TRUE(rim.penetrating);
  EXPECT_NEAR(rim.point.x(), 0.03, 1e-12);
  EXPECT_NEAR(rim.point.z(), 0.2, 1e-12);
  EXPECT_NEAR(rim.depth, 0.01 - std::hypot(0.002, 0.008), 1e-12);
  EXPECT_NEAR((rim.normal - (above_rim - rim.point).normalized()).norm(), 0, 1e-12);
  // On the top face: straight down, the point on the face under the centre.
  const Penetration top = sphere_against(Eigen::Vector3d(0.01, 0.012, 0.206), 0.01, cyl);
  ASSERT_TRUE(top.penetrating);
  EXPECT_NEAR(top.point.z(), 0.2, 1e-12);
  EXPECT_NEAR(top.point.x(), 0.01, 1e-12);
  EXPECT_NEAR(top.point.y(), 0.012, 1e-12);
  EXPECT_NEAR(top.normal.z(), 1, 1e-12);
  EXPECT_NEAR(top.depth, 0.004, 1e-12);
  // A centre inside: out through the nearest of side and caps.
  const Penetration inside = sphere_against(Eigen::Vector3d(0.025, 0, 0.1), 0.01, cyl);
  ASSERT_TRUE(inside.penetrating);
  EXPECT_NEAR(inside.point.x(), 0.03, 1e-12);
  EXPECT_NEAR(inside.depth, 0.015, 1e-12);
  // A box's edge, and a rotated box's face.
  const Penetration edge = sphere_against(Eigen::Vector3d(0.605, 0, 0.105), 0.01, box);
  ASSERT_TRUE(edge.penetrating);
  EXPECT_NEAR(edge.point.x(), 0.6, 1e-12);
  EXPECT_NEAR(edge.point.z(), 0.1, 1e-12);
  EXPECT_NEAR(edge.depth, 0.01 - std::hypot(0.005, 0.005), 1e-12);
  Object turned = box;
  turned.rotation = Eigen::AngleAxisd(M_PI / 4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d corner_dir = Eigen::Vector3d(1, 1, 0).normalized();
  const Penetration face = sphere_against(turned.position + (0.1 + 0.005) * corner_dir, 0.01, turned);
  ASSERT_TRUE(face.penetrating) << "the rotated box's face is 0.1 m out along (1, 1)/sqrt 2";
  EXPECT_NEAR(face.depth, 0.005, 1e-12);
  EXPECT_NEAR((face.normal - corner_dir).norm(), 0, 1e-12);
  Object plane;
  plane.shape = Shape::plane;
  const Penetration floor = sphere_against(Eigen::Vector3d(1, 2, 0.004), 0.01, plane);
  ASSERT_TRUE(floor.penetrating);
  EXPECT_NEAR(floor.depth, 0.006, 1e-12);
  EXPECT_NEAR(floor.point.z(), 0, 1e-12);
}

TEST(SimRobot, TouchIsReportedInTheCycleOfContactAndTheArmStopsAtTheSurface) {
  World w;
  std::string error;
  ASSERT_TRUE(parse_world(R"(objects:
  - {name: wall, shape: box, size: [0.05, 0.6, 0.6], position: [0.30, 0, 0.25], visible: false}
)", "wall.yaml", w, error)) << error;
  SimConfig c = default_config();
  c.encoder_noise_units = 0;
  c.ball_in_gripper = false;
  c.initial_pw = {482.5, 560, 470, 534.5, 674};  // hand folded back, clear of the wall
  SimRobot robot(c, w);
  ASSERT_LT(robot.truth().hand[0], 0.26);
  robot.set_target_pw(kJ3, 808);  // unfold the forearm towards the wall
  std::int64_t t = 0;
  int contact_step = -1;
  double previous_gap = 1;
  for (int i = 0; i < 3000 && contact_step < 0; ++i) {
    robot.step(t += 1'000'000, 0.001);
    const GroundTruth g = robot.truth();
    // Gap between the sensor sphere and the wall's face at x = 0.275.
    const double gap = 0.275 - g.hand[0] - c.arm.touch_radius;
    if (robot.touch().contact) {
      contact_step = i;
      EXPECT_LE(gap, c.arm.touch_margin + 1e-6) << "sensed only within its margin";
      EXPECT_GT(previous_gap, c.arm.touch_margin - 1e-9 - 0.003)
          << "and in the cycle it came within it";
      ASSERT_TRUE(robot.touch().point_known);
      EXPECT_NEAR(robot.touch().point[0], 0.275, 1e-4) << "the point is on the wall's face";
    }
    previous_gap = gap;
  }
  ASSERT_GE(contact_step, 0) << "the wall was never touched";
  for (int i = 0; i < 500; ++i) robot.step(t += 1'000'000, 0.001);
  const GroundTruth g = robot.truth();
  EXPECT_TRUE(g.stopped_by_contact);
  EXPECT_TRUE(robot.touch().contact);
  const double gap = 0.275 - g.hand[0] - c.arm.touch_radius;
  EXPECT_GE(gap, -1e-9) << "the hand never passes into the solid";
  EXPECT_LT(gap, 1e-4) << "it stops at the surface";
  EXPECT_LT(robot.truth().position_pw[kJ3], 808) << "the servo did not reach its target";
}

TEST(SimContact, CapsulePenetrationPointsOnTheObjectSurface) {
  Object box;
  box.shape = Shape::box;
  box.size = Eigen::Vector3d(0.2, 0.2, 0.1);
  box.position = Eigen::Vector3d(0.5, 0, 0.05);
  // A link lying across the box's top, its axis 8 mm above it: 4 mm deep.
  const Penetration p =
      capsule_against(Eigen::Vector3d(0.3, 0.02, 0.108), Eigen::Vector3d(0.7, 0.02, 0.108), 0.012, box);
  ASSERT_TRUE(p.penetrating);
  EXPECT_NEAR(p.depth, 0.004, 1e-5);
  EXPECT_NEAR(p.point.z(), 0.1, 1e-5) << "on the box's top face";
  EXPECT_NEAR(p.point.y(), 0.02, 1e-5) << "under the link";
  EXPECT_FALSE(capsule_against(Eigen::Vector3d(0.3, 0.02, 0.113), Eigen::Vector3d(0.7, 0.02, 0.113), 0.012, box)
                   .penetrating);
  // Its end alone reaching into the box's side; then the same segment clear of it.
  const Penetration end =
      capsule_against(Eigen::Vector3d(0.1, 0, 0.05), Eigen::Vector3d(0.395, 0, 0.05), 0.01, box);
  ASSERT_TRUE(end.penetrating);
  EXPECT_NEAR(end.depth, 0.005, 1e-5);
  EXPECT_NEAR(end.point.x(), 0.4, 1e-5);
  EXPECT_FALSE(capsule_against(Eigen::Vector3d(0.1, 0, 0.05), Eigen::Vector3d(0.385, 0, 0.05), 0.01, box)
                   .penetrating);
  Object plane;
  plane.shape = Shape::plane;
  const Penetration floor =
      capsule_against(Eigen::Vector3d(0, 0, 0.3), Eigen::Vector3d(0.2, 0.1, 0.004), 0.01, plane);
  ASSERT_TRUE(floor.penetrating);
  EXPECT_NEAR(floor.depth, 0.006, 1e-12);
  EXPECT_NEAR(floor.point.x(), 0.2, 1e-12) << "under the lower end";
  EXPECT_NEAR(floor.point.z(), 0, 1e-12);
}

namespace {

// A robot without encoder noise or the ball, in a world of one invisible box.
struct LinkRig {
  World w;
  SimConfig c = default_config();
  explicit LinkRig(const std::string& box) {
    std::string error;
    EXPECT_TRUE(parse_world("objects:\n  - {name: block, shape: box, visible: false, " + box + "}\n",
                            "block.yaml", w, error))
        << error;
    c.encoder_noise_units = 0;
    c.ball_in_gripper = false;
  }
};

}  // namespace

TEST(SimRobot, AnUpperArmMeetingASolidStopsItAndTheForearmGoesOn) {
  // Above the upper arm near the shoulder, 1 cm clear of it: raising J2
  // brings the upper arm into it; J3, which does not move the upper arm,
  // unfolds on to its target.
  LinkRig r("size: [0.02, 0.2, 0.04], position: [0.03, 0, 0.32]");
  SimRobot robot(r.c, r.w);
  ASSERT_FALSE(robot.truth().stopped_by_contact);
  robot.set_target_pw(kJ2, 674);
  robot.set_target_pw(kJ3, 650);
  std::int64_t t = 0;
  ArmPart stopped = ArmPart::none;
  for (int i = 0; i < 2000; ++i) {
    robot.step(t += 1'000'000, 0.001);
    if (robot.truth().stopped_by_contact) stopped = robot.truth().stopped_part;
    EXPECT_FALSE(robot.touch().contact) << "a link has no touch sensor";
  }
  const GroundTruth g = robot.truth();
  EXPECT_EQ(stopped, ArmPart::upper_arm);
  EXPECT_LT(g.position_pw[kJ2], 674 - 20) << "J2 held well short of its target";
  EXPECT_GT(g.position_pw[kJ2], 560) << "after moving some way";
  EXPECT_DOUBLE_EQ(g.position_pw[kJ3], 650) << "J3 went on";
  // The upper arm rests on the block, not in it.
  const auto& cal = r.c.calibration;
  const ArmPose pose = arm_forward_kinematics(r.c.arm, cal[kJ1].to_rad(g.position_pw[kJ1]),
                                              cal[kJ2].to_rad(g.position_pw[kJ2]),
                                              cal[kJ3].to_rad(g.position_pw[kJ3]));
  EXPECT_FALSE(capsule_against(pose.shoulder, pose.elbow, r.c.arm.link_radius, r.w.objects[0]).penetrating);
  EXPECT_TRUE(capsule_against(pose.shoulder, pose.elbow, r.c.arm.link_radius + 1e-4, r.w.objects[0]).penetrating);
}

TEST(SimRobot, AForearmMeetingASolidStopsTheWholeArm) {
  // Beside the forearm's middle: turning J1 sweeps the forearm into it.
  LinkRig r("size: [0.04, 0.02, 0.04], position: [0.22, 0.05, 0.31]");
  SimRobot robot(r.c, r.w);
  robot.set_target_pw(kJ1, 535);
  std::int64_t t = 0;
  ArmPart stopped = ArmPart::none;
  for (int i = 0; i < 1000; ++i) {
    robot.step(t += 1'000'000, 0.001);
    if (robot.truth().stopped_by_contact) stopped = robot.truth().stopped_part;
    EXPECT_FALSE(robot.touch().contact);
  }
  EXPECT_EQ(stopped, ArmPart::forearm);
  const double j1 = robot.truth().position_pw[kJ1];
  EXPECT_GT(j1, 482.5 + 5);
  EXPECT_LT(j1, 535 - 5);
  // Without link collisions (the papers' sim) it passes through.
  r.c.links_collide = false;
  SimRobot ghost(r.c, r.w);
  ghost.set_target_pw(kJ1, 535);
  t = 0;
  for (int i = 0; i < 1000; ++i) ghost.step(t += 1'000'000, 0.001);
  EXPECT_DOUBLE_EQ(ghost.truth().position_pw[kJ1], 535);
  EXPECT_FALSE(ghost.truth().stopped_by_contact);
}

TEST(SimRenderer, TargetCentroidAndThreeDPointMatchThePinholeModel) {
  World w = load("default.yaml");
  SimConfig c = default_config();
  c.render.disparity_noise_px = 0;
  Renderer renderer(c.stereo, c.arm, w, c.render);
  StereoFrame frame;
  renderer.allocate(frame);
  SceneState s;
  const auto& cal = c.calibration;
  s.arm[0] = cal[kJ1].to_rad(430);  // arm turned away to the right
  s.arm[1] = cal[kJ2].to_rad(600);
  s.arm[2] = cal[kJ3].to_rad(700);
  s.pan = cal[kPan].to_rad(534.5);
  s.tilt = cal[kTilt].to_rad(674);
  s.ball_in_gripper = false;
  renderer.render(s, frame);
  // Orange pixels: the target ball.
  double su = 0, sv = 0, n = 0;
  const int W = frame.left.width;
  for (int v = 0; v < frame.left.height; ++v) {
    for (int u = 0; u < W; ++u) {
      const std::uint8_t* px = &frame.left.data[3 * (static_cast<std::size_t>(v) * W + u)];
      const int b = px[0], g = px[1], r = px[2];
      if (r > 90 && r > 2 * b + 40 && g < 0.75 * r && g > 0.2 * r) {
        su += u + 0.5;
        sv += v + 0.5;
        n += 1;
      }
    }
  }
  ASSERT_GT(n, 100) << "the target ball must be in view";
  const Object* ball = w.find("target_ball");
  ASSERT_NE(ball, nullptr);
  const Eigen::Vector3d in_cam = left_camera_in_root(c.stereo, s.pan, s.tilt).inverse() * ball->position;
  const CameraIntrinsics& k = c.stereo.intrinsics;
  const double u = k.fx * in_cam.x() / in_cam.z() + k.cx, v = k.fy * in_cam.y() / in_cam.z() + k.cy;
  EXPECT_NEAR(su / n, u, 1.0);
  EXPECT_NEAR(sv / n, v, 1.0);
  // The 3-D point at the ball's centre pixel lies on its front surface.
  const auto* points = reinterpret_cast<const float*>(frame.points.data.data());
  const std::size_t i = static_cast<std::size_t>(std::floor(v)) * W + static_cast<std::size_t>(std::floor(u));
  const Eigen::Vector3d p(points[3 * i], points[3 * i + 1], points[3 * i + 2]);
  EXPECT_NEAR((p - in_cam).norm(), ball->radius, 0.001);
  EXPECT_LT(p.z(), in_cam.z());
}

TEST(SimRenderer, InvisibleObjectsAreNotDrawnAndNoDepthOnBackground) {
  // The bottle world, and the same world without its bottle.
  World bottle = load("bottle.yaml"), plain = bottle;
  ASSERT_NE(bottle.find("bottle"), nullptr);
  EXPECT_FALSE(bottle.find("bottle")->visible);
  std::erase_if(plain.objects, [](const Object& o) { return o.name == "bottle"; });
  ASSERT_EQ(plain.objects.size() + 1, bottle.objects.size());
  SimConfig c = default_config();
  c.render.disparity_noise_px = 0;
  Renderer a(c.stereo, c.arm, plain, c.render), b(c.stereo, c.arm, bottle, c.render);
  StereoFrame fa, fb;
  a.allocate(fa);
  b.allocate(fb);
  SceneState s;
  s.tilt = c.calibration[kTilt].to_rad(674);
  a.render(s, fa);
  b.render(s, fb);
  EXPECT_EQ(fa.left.data, fb.left.data) << "the camera cannot see the bottle";
  const auto* points = reinterpret_cast<const float*>(fa.points.data.data());
  EXPECT_TRUE(std::isnan(points[2])) << "the top-left pixel sees the background: no depth";
}

TEST(SimDeterminism, SameSeedAndCommandsGiveTheSameStatesAndImages) {
  World w = load("default.yaml");
  auto run = [&](std::uint64_t seed, std::vector<double>& encoders, std::vector<std::uint8_t>& img,
                 std::vector<std::uint8_t>& pts) {
    SimConfig c = default_config();
    c.seed = seed;
    c.render.seed = seed;
    SimRobot robot(c, w);
    Renderer renderer(c.stereo, c.arm, w, c.render);
    StereoFrame frame;
    renderer.allocate(frame);
    std::int64_t t = 0;
    for (int i = 0; i < 400; ++i) {
      if (i == 10) robot.set_target_pw(kJ2, 620);
      if (i == 20) robot.set_target_pw(kPan, 560);
      robot.step(t += 1'000'000, 0.001);
      for (int j = 0; j < kJointCount; ++j) encoders.push_back(robot.encoder_pw(j));
      SceneState s;
      while (robot.next_scene(s)) renderer.render(s, frame);
    }
    img = frame.left.data;
    pts = frame.points.data;
  };
  std::vector<double> e1, e2, e3;
  std::vector<std::uint8_t> i1, i2, i3, p1, p2, p3;
  run(42, e1, i1, p1);
  run(42, e2, i2, p2);
  run(43, e3, i3, p3);
  EXPECT_EQ(e1, e2);
  EXPECT_EQ(i1, i2);
  EXPECT_EQ(p1, p2);
  EXPECT_NE(e1, e3) << "another seed, other encoder noise";
  EXPECT_NE(p1, p3) << "another seed, other depth noise";
}

TEST(SimWorld, ErrorsNameFileLineAndKey) {
  World w;
  std::string error;
  EXPECT_FALSE(parse_world(R"(objects:
  - name: a
    shape: cone
    position: [0, 0, 0]
  - name: b
    shape: sphere
    position: [0, 0]
    colour: [300, 0, 0]
    glass: true
)", "w.yaml", w, error));
  EXPECT_NE(error.find("w.yaml:3: objects.a.shape: 'cone' is not one of"), std::string::npos) << error;
  EXPECT_NE(error.find("w.yaml:5: objects.b.radius: missing (a sphere needs it)"), std::string::npos) << error;
  EXPECT_NE(error.find("w.yaml:7: objects.b.position: expected a sequence of 3 numbers"), std::string::npos) << error;
  EXPECT_NE(error.find("w.yaml:8: objects.b.colour[0]: must be in [0, 255], got 300"), std::string::npos) << error;
  EXPECT_NE(error.find("w.yaml:9: objects.b.glass: unknown key"), std::string::npos) << error;
  EXPECT_TRUE(w.objects.empty());
  error.clear();
  EXPECT_FALSE(parse_world("objects:\n  - name: a\n    ? [shape]\n    : sphere\n", "w.yaml", w, error));
  EXPECT_NE(error.find("w.yaml:3: objects.a: a key must be a plain name"), std::string::npos) << error;
}

TEST(SimPlugin, ProvidesJointsTouchGripperAndCameraThroughTheSdk) {
  auto lib = PluginLibrary::open(test::plugin_dir() + "/sim.so");
  ASSERT_TRUE(lib.ok()) << lib.error();
  auto made = lib.value()->create();
  ASSERT_TRUE(made.ok()) << made.error();
  ComponentPtr c = made.value();
  Params p("components.robot.params", "h.yaml:1");
  p.set_base_dir(test::source_dir() + "/etc");
  p.add_scalar("seed", "3", "h.yaml:2");
  p.add_scalar("camera.width", "320", "h.yaml:3");
  p.add_scalar("camera.height", "240", "h.yaml:4");
  Result r = c->on_configure(p);
  ASSERT_TRUE(r.ok()) << r.message();
  Hardware* hw = c->as_hardware();
  ASSERT_NE(hw, nullptr);
  ASSERT_EQ(hw->joints().size(), 5u);
  EXPECT_EQ(hw->joints()[0].role, JointRole::arm);
  EXPECT_EQ(hw->joints()[3].role, JointRole::head_pan);
  EXPECT_NEAR(hw->joints()[1].max_position - hw->joints()[1].min_position, 244 * 0.35 * M_PI / 180, 1e-9);
  ASSERT_NE(hw->touch_sensor(), nullptr);
  ASSERT_NE(hw->gripper(), nullptr);
  StereoCamera* cam = hw->stereo_camera();
  ASSERT_NE(cam, nullptr);
  EXPECT_EQ(cam->stereo_model().intrinsics.width, 320);
  StereoFrame frame;
  cam->prepare(frame);
  EXPECT_FALSE(cam->grab(frame, 1'000'000)) << "no frame before the sim has run";
  JointState state[5];
  std::int64_t t = 1'000'000'000;
  const double target[5] = {0.1, 0.2, -0.5, 0.0, 0.8};
  for (int i = 0; i < 60; ++i) {
    ASSERT_EQ(hw->read({t, 1'000'000, static_cast<std::uint64_t>(i)}, state), ReturnType::ok);
    ASSERT_EQ(hw->write({t, 1'000'000, static_cast<std::uint64_t>(i)}, target), ReturnType::ok);
    t += 1'000'000;
  }
  ASSERT_TRUE(cam->grab(frame, 1'000'000));
  EXPECT_EQ(frame.left.width, 320);
  // The frame says what the head's encoders read (whole device units), not
  // the simulator's exact angle.
  const double pan_pw = default_config().calibration[kPan].to_pw(frame.head_pan);
  EXPECT_NEAR(pan_pw, std::round(pan_pw), 1e-6);
  EXPECT_TRUE(frame.has_points);
  EXPECT_GT(state[1].position, hw->joints()[1].min_position);
  EXPECT_LE(state[4].position, hw->joints()[4].max_position + 1e-12) << "tilt target beyond its limit is held to it";
  hw->gripper()->command_gripper(true);
  EXPECT_FALSE(hw->gripper()->gripper_closed());
  for (int i = 0; i < 600; ++i) (void)hw->read({t += 1'000'000, 1'000'000, 0}, state);
  EXPECT_TRUE(hw->gripper()->gripper_closed());

  Params bad("components.robot.params", "h.yaml:1");
  bad.set_base_dir(test::source_dir() + "/etc");
  bad.add_scalar("world", "worlds/none.yaml", "h.yaml:2");
  auto other = lib.value()->create();
  ASSERT_TRUE(other.ok());
  Result br = other.value()->on_configure(bad);
  ASSERT_FALSE(br.ok());
  EXPECT_NE(br.message().find("worlds/none.yaml: cannot be read"), std::string::npos) << br.message();
}

}  // namespace
TEST(SimPlugin, VelocitiesAreSmallAtRestAndFollowAMotion) {
  // The encoder's one-unit steps (0.35 deg in 1 ms would be 6 rad/s) and
  // its noise are differenced over 40 ms.
  auto lib = PluginLibrary::open(test::plugin_dir() + "/sim.so");
  ASSERT_TRUE(lib.ok()) << lib.error();
  auto made = lib.value()->create();
  ASSERT_TRUE(made.ok()) << made.error();
  ComponentPtr c = made.value();
  Params p("components.robot.params", "h.yaml:1");
  p.set_base_dir(test::source_dir() + "/etc");
  p.add_scalar("camera.width", "64", "h.yaml:2");
  p.add_scalar("camera.height", "48", "h.yaml:3");
  p.add_scalar("fault_after_reads", "1500", "h.yaml:4");
  ASSERT_TRUE(c->on_configure(p).ok());
  ASSERT_TRUE(c->on_activate().ok());
  Hardware* hw = c->as_hardware();
  JointState state[5];
  double rest[5] = {};
  std::int64_t t = 1'000'000'000;
  double worst_at_rest = 0, peak_moving = 0;
  for (int i = 0; i < 1499; ++i) {
    ASSERT_EQ(hw->read({t, 1'000'000, static_cast<std::uint64_t>(i)}, state), ReturnType::ok) << i;
    if (i == 0) {
      for (int j = 0; j < 5; ++j) rest[j] = state[j].position;
    }
    // Held still for 0.5 s, then J1 moves.
    double target[5];
    for (int j = 0; j < 5; ++j) target[j] = rest[j];
    if (i >= 500) target[0] = rest[0] + 0.5;
    ASSERT_EQ(hw->write({t, 1'000'000, static_cast<std::uint64_t>(i)}, target), ReturnType::ok);
    if (i < 500) {
      for (int j = 0; j < 5; ++j) worst_at_rest = std::max(worst_at_rest, std::fabs(state[j].velocity));
    } else {
      peak_moving = std::max(peak_moving, state[0].velocity);
    }
    t += 1'000'000;
  }
  EXPECT_LT(worst_at_rest, 0.31) << "at rest: at most two encoder units over the window";
  EXPECT_GT(peak_moving, 0.5 * hw->joints()[0].max_velocity) << "a moving joint's velocity shows";
  EXPECT_LT(peak_moving, 1.2 * hw->joints()[0].max_velocity);
  // Fault injection: the 1500th read fails.
  EXPECT_EQ(hw->read({t, 1'000'000, 1499}, state), ReturnType::error);
}

}  // namespace handeye::sim
