// Paper A's retina-like visual system as far as behaviours need it: where
// its cells are (section III.A.2, eqs. 1-4, Fig. 4) and the saccade map
// that gives each cell the head motion that foveates it (III.B step 3).
//
// The eye (plugins/vision/eye) classifies percepts by this layout and
// builds its innate map from the camera model; a behaviour that measures
// the saccades (gaze's calibrate_saccades) hands the host a learned map in
// the same form, which the host stores and the eye then uses instead.
//
//   d_i = d_o (mu^i - 1),  i = 2 inner, i = 3 outer           (1)
//   beta_j = j pi / 6,     j = 1..12                           (2)
//   r_i = d_i pi c                                             (3)
//
// with d_o = 586.52, mu = 1.1055, c = 0.13 in the paper's 1024 x 768
// images, scaled by width / 1024. Cell centres are at (cx + d cos beta,
// cy - d sin beta): beta counts counter-clockwise from the image's right.
//
// Thread contract: plain data and pure functions, any thread, RT-safe.
#pragma once

#include <cmath>
#include <cstdint>

#include "handeye/devices.hpp"

namespace handeye {

struct RetinaConstants {
  double d_o = 586.52;
  double mu = 1.1055;
  double c = 0.13;
  double paper_width = 1024;

  /// d_i for ring 2 (inner) or 3 (outer), in the pixels of an image `width` wide.
  double distance(int ring, int width) const noexcept {
    return width / paper_width * d_o * (std::pow(mu, ring) - 1.0);
  }
  double radius(int ring, int width) const noexcept { return distance(ring, width) * M_PI * c; }
  /// The centre (continuous pixels) of cell j (1..12) of ring 2 or 3.
  void centre(const CameraIntrinsics& k, int ring, int j, double& u, double& v) const noexcept {
    const double beta = j * M_PI / 6.0;
    u = k.cx + distance(ring, k.width) * std::cos(beta);
    v = k.cy - distance(ring, k.width) * std::sin(beta);
  }
};

/// Per cell, the head displacement (rad) that brings a point at the cell's
/// centre to the image centre; index j - 1 for cell j (eq. 2).
struct SaccadeMap {
  static constexpr int kCells = 12;
  std::int32_t width = 0, height = 0;  ///< of the images it is for
  double inner_pan[kCells] = {}, inner_tilt[kCells] = {};
  double outer_pan[kCells] = {}, outer_tilt[kCells] = {};
  // How it was learned.
  double pan0 = 0, tilt0 = 0;  ///< rad: the head pose it was measured about
  double depth = 0;            ///< m: the fixated point's distance
  std::int32_t views = 0;      ///< head poses the point was seen from
  double rms_px = 0;           ///< the views' residual against the learned geometry
  /// The left camera's mount as learned, against the model's: a rotation
  /// vector in the left optical frame (rad).
  double mount_rotation[3] = {0, 0, 0};

  /// Every saccade finite and under `limit` rad (a map from a file or a
  /// client is checked before it is used).
  bool plausible(double limit = 1.5) const noexcept {
    for (int j = 0; j < kCells; ++j) {
      for (double a : {inner_pan[j], inner_tilt[j], outer_pan[j], outer_tilt[j]}) {
        if (!std::isfinite(a) || std::fabs(a) > limit) return false;
      }
    }
    return width > 0 && height > 0;
  }
};

}  // namespace handeye
