// How many saccades a retina's map takes to bring a still point into the
// central area, as the gaze's track goal makes them (each the saccade of
// the cell the point falls in), with the true camera deciding where the
// point appears: the measure that compares a learned saccade map with an
// innate one built from a wrong camera model.
#pragma once

#include <cmath>

#include "handeye/stereo_geometry.hpp"
#include "retina.hpp"

namespace handeye::test {

/// From the head at (pan, tilt); 99 when ten saccades do not get there.
inline int saccades_to_centre(const vision::Retina& retina, const StereoModel& truth,
                              const Eigen::Vector3d& root, double pan, double tilt) {
  for (int n = 0; n < 10; ++n) {
    const Eigen::Vector3d c = left_camera_in_root(truth, pan, tilt).inverse() * root;
    double u = 0, v = 0;
    if (!project(truth.intrinsics, c, u, v)) return 99;
    if (retina.classify(u, v).area == RetinaArea::central) return n;
    double dp = 0, dt = 0;
    retina.saccade(u, v, dp, dt);
    pan += dp;
    tilt += dt;
  }
  return 99;
}

struct SaccadeCount {
  int points = 0;
  int first = 0, second = 0;  ///< saccades each map took over all points
  int first_worse = 0;        ///< points where the first took more
};

/// Over `points` head poses about (pan0, tilt0) (up to 0.3 rad of pan and
/// 0.25 of tilt away, a fixed sequence) from which the point is in an inner
/// or outer cell.
inline SaccadeCount compare_saccades(const vision::Retina& first, const vision::Retina& second,
                                     const StereoModel& truth, const Eigen::Vector3d& root,
                                     double pan0, double tilt0, int points) {
  SaccadeCount c;
  for (int i = 0; c.points < points && i < 100 * points; ++i) {
    // A low-discrepancy sequence (R2), so that no generator is needed.
    const double a = std::fmod(0.5 + i * 0.7548776662466927, 1.0);
    const double b = std::fmod(0.5 + i * 0.5698402909980532, 1.0);
    const double pan = pan0 + 0.6 * (a - 0.5), tilt = tilt0 + 0.5 * (b - 0.5);
    const Eigen::Vector3d cam = left_camera_in_root(truth, pan, tilt).inverse() * root;
    double u = 0, v = 0;
    if (!project(truth.intrinsics, cam, u, v)) continue;
    const RetinaArea area = first.classify(u, v).area;
    if (area != RetinaArea::inner && area != RetinaArea::outer) continue;
    ++c.points;
    const int n1 = saccades_to_centre(first, truth, root, pan, tilt);
    const int n2 = saccades_to_centre(second, truth, root, pan, tilt);
    c.first += n1;
    c.second += n2;
    c.first_worse += n1 > n2 ? 1 : 0;
  }
  return c;
}

}  // namespace handeye::test
