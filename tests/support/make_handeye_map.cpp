// Writes the 6-in/3-out hand-eye map the learner benchmark and tests use
// (tests/data/handeye/handeye_map.csv): random arm and head poses of the
// simulated platform within Table I's limits, the hand seen by both cameras.
//
//   inputs:  xl, yl, xr, yr  the hand in the left and right image, normalised
//                            image coordinates ((u - cx) / fx, (v - cy) / fy)
//            pan, tilt       the head (rad)
//   outputs: j1, j2, j3      the arm joints (rad)
//
// Only poses with the hand in front of both cameras and inside both images
// are kept. Deterministic: the same rows and seed give the same bytes.
//
//   make_handeye_map ROWS SEED > handeye_map.csv
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "kinematics.hpp"
#include "sim_robot.hpp"

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: make_handeye_map ROWS SEED\n");
    return 2;
  }
  const long rows = std::strtol(argv[1], nullptr, 10);
  std::mt19937_64 rng(std::strtoull(argv[2], nullptr, 10));
  // A uniform number in [lo, hi] from the generator's bits (the same on
  // every standard library, unlike std::uniform_real_distribution).
  auto uniform = [&rng](double lo, double hi) {
    return lo + (hi - lo) * static_cast<double>(rng() >> 11) * 0x1.0p-53;
  };
  using namespace handeye::sim;
  const SimConfig c = default_config();
  const handeye::StereoModel& m = c.stereo;
  const handeye::CameraIntrinsics& k = m.intrinsics;
  std::printf("xl,yl,xr,yr,pan,tilt,j1,j2,j3\n");
  long written = 0;
  while (written < rows) {
    double q[kJointCount];
    for (int j = 0; j < kJointCount; ++j)
      q[j] = uniform(c.calibration[j].min_rad(), c.calibration[j].max_rad());
    const Eigen::Vector3d hand = arm_forward_kinematics(c.arm, q[kJ1], q[kJ2], q[kJ3]).hand;
    const Eigen::Isometry3d left = left_camera_in_root(m, q[kPan], q[kTilt]);
    const Eigen::Vector3d pl = left.inverse() * hand;
    const Eigen::Vector3d pr =
        pl - Eigen::Vector3d(m.baseline, 0, 0);  // right camera: +x of the left
    if (pl.z() < 0.05 || pr.z() < 0.05) continue;
    const double xl = pl.x() / pl.z(), yl = pl.y() / pl.z(), xr = pr.x() / pr.z(),
                 yr = pr.y() / pr.z();
    auto inside = [&](double x, double y) {
      const double u = x * k.fx + k.cx, v = y * k.fy + k.cy;
      return u >= 0 && u < k.width && v >= 0 && v < k.height;
    };
    if (!inside(xl, yl) || !inside(xr, yr)) continue;
    std::printf("%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g,%.17g\n", xl, yl, xr, yr, q[kPan],
                q[kTilt], q[kJ1], q[kJ2], q[kJ3]);
    ++written;
  }
  return 0;
}
