// Paper A's retina-like visual system (section III.A.2, eqs. 1-4, Fig. 4):
// a central area, and around it an inner and an outer ring of 12 cells each.
//
//   d_i = d_o (mu^i - 1),  i = 2 inner, i = 3 outer           (1)
//   beta_j = j pi / 6,     j = 1..12                           (2)
//   r_i = d_i pi c                                             (3)
//   x = r_i cos alpha + d_i cos beta_j, y = r_i sin alpha + d_i sin beta_j   (4)
//
// with d_o = 586.52, mu = 1.1055, c = 0.13 in the paper's 1024 x 768 images,
// scaled here by width / 1024. Cell centres are at (cx + d cos beta,
// cy - d sin beta): beta counts counter-clockwise from the image's right. The
// central area is the disc the inner cells leave uncovered, radius
// d_2 - r_2. A point in no cell and outside the central area is outside the
// retina.
//
// The saccade map (paper A III.B step 3, innate) gives every cell the head
// displacement that brings its centre to the image centre. It is built from
// the camera model and the head kinematics at a reference head pose and a
// nominal depth, so a saccade may take more than one step (outer -> inner ->
// central).
//
// Thread contract: built on a setup thread; const members are RT-safe.
#pragma once

#include <array>

#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"

namespace handeye::vision {

struct RetinaConstants {
  double d_o = 586.52;
  double mu = 1.1055;
  double c = 0.13;
  double paper_width = 1024;
};

struct RetinaCell {
  double u = 0, v = 0;  ///< centre, continuous pixels
  double radius = 0;
  double beta = 0;           ///< rad
  double pan = 0, tilt = 0;  ///< the saccade that foveates the centre, rad
};

class Retina {
 public:
  Retina(const CameraIntrinsics& k, const RetinaConstants& rc = {});

  /// d_i for i = 2 (inner) or 3 (outer), in this image's pixels.
  double distance(int i) const noexcept;
  double radius(int i) const noexcept;
  double central_radius() const noexcept { return central_; }
  const std::array<RetinaCell, 12>& inner() const noexcept { return inner_; }
  const std::array<RetinaCell, 12>& outer() const noexcept { return outer_; }
  double centre_u() const noexcept { return cu_; }
  double centre_v() const noexcept { return cv_; }

  struct Where {
    RetinaArea area = RetinaArea::outside;
    int cell = -1;
  };
  /// The area (and cell) of a point: central first, then the inner cell
  /// whose centre is nearest among those that hold it (the finer saccade),
  /// then the outer.
  Where classify(double u, double v) const noexcept;

  /// Fills every cell's saccade for the head at (pan0, tilt0) looking at
  /// points `depth` metres along the cell centre's ray.
  void build_saccade_map(const StereoModel& m, double pan0, double tilt0, double depth);

  /// The head displacement for a percept at (u, v): its cell's saccade; for
  /// a point outside the retina, the saccade of the outer cell in its
  /// direction (which moves it inwards). Zero in the central area.
  void saccade(double u, double v, double& pan, double& tilt) const noexcept;

 private:
  double scale_;
  RetinaConstants rc_;
  double cu_, cv_, central_;
  std::array<RetinaCell, 12> inner_, outer_;
};

/// The head displacement (from pan0, tilt0) that brings the point `depth`
/// metres along the ray through (u, v) to the image centre: Newton on the
/// head kinematics (stereo_geometry.hpp). Returns false if it does not
/// converge.
bool foveate(const StereoModel& m, double pan0, double tilt0, double u, double v, double depth,
             double& pan, double& tilt);

}  // namespace handeye::vision
