// What the robot knows of the obstacles it cannot see, as the RT thread
// sees it: the obstacle map's estimates (capsules: the segment a-b swept by
// radius, root frame), fixed-size so that it crosses to the RT thread in a
// Latest. The host fills it from the obstacle map (core/src/obstacle_map);
// behaviours read it through BehaviourHost::obstacles().
//
// Thread contract: a plain value; RT-safe to copy and read.
#pragma once

#include <cstdint>

namespace handeye {

struct ObstacleSet {
  static constexpr int kMax = 32;
  struct Capsule {
    double a[3] = {0, 0, 0}, b[3] = {0, 0, 0};  ///< m, root frame
    double radius = 0;                          ///< m
  };
  std::uint64_t revision = 0;  ///< the map's: changes with every change
  int count = 0;
  Capsule items[kMax] = {};
};

}  // namespace handeye
