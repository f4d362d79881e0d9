// Contact between the arm and the world's solid objects: the hand's touch
// sensor (a sphere) and the links (capsules: a segment swept by a sphere).
// The hand's sphere in closed form against every shape (the nearest point
// of the solid's surface: exact on faces, edges and rims); the links'
// capsules by libccd's MPR against spheres, boxes and cylinders, and in
// closed form against planes (half spaces).
//
// Thread contract: pure functions of their arguments; RT-safe (no
// allocation, no system call).
#pragma once

#include <Eigen/Core>

#include "world.hpp"

namespace handeye::sim {

struct Penetration {
  bool penetrating = false;
  double depth = 0;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   ///< on the touched surface, root frame
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  ///< out of the object (sphere, capsule)
};

/// Whether a sphere (centre, radius) overlaps object `o`, with depth and the
/// contact point when it does.
Penetration sphere_against(const Eigen::Vector3d& centre, double radius, const Object& o) noexcept;

/// The first solid object the sphere overlaps, if any; `which` gets its index.
Penetration sphere_against_world(const Eigen::Vector3d& centre, double radius, const World& w,
                                 int* which = nullptr) noexcept;

/// Whether a capsule (the segment a-b swept by a sphere of `radius`)
/// overlaps object `o`, with depth and the contact point when it does.
Penetration capsule_against(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                            const Object& o) noexcept;

/// The first solid object the capsule overlaps, if any; `which` gets its index.
Penetration capsule_against_world(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                                  const World& w, int* which = nullptr) noexcept;

}  // namespace handeye::sim
