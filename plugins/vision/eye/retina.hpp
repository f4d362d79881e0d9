// Paper A's retina-like visual system (section III.A.2, eqs. 1-4, Fig. 4):
// a central area, and around it an inner and an outer ring of 12 cells each,
// laid out as handeye/saccades.hpp says (eqs. 1-3; eq. 4 is each cell's
// circle). The central area is the disc the inner cells leave uncovered,
// radius d_2 - r_2. A point in no cell and outside the central area is
// outside the retina.
//
// The saccade map (paper A III.B step 3) gives every cell the head
// displacement that brings its centre to the image centre. The innate one
// is built from the camera model and the head kinematics at a reference head
// pose and a nominal depth, so a saccade may take more than one step (outer
// -> inner -> central), and it is only as good as the model; a learned one
// (SaccadeMap, measured by the robot) replaces it.
//
// Thread contract: built on a setup thread; const members are RT-safe.
#pragma once

#include <array>

#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"
#include "handeye/saccades.hpp"

namespace handeye::vision {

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
  /// The cells' saccades as a map (the innate one, or the one in use).
  SaccadeMap saccade_map() const noexcept;
  /// Takes every cell's saccade from `map`; false (and nothing changes)
  /// when it is for another image size or not plausible.
  bool use_saccade_map(const SaccadeMap& map) noexcept;

  /// The head displacement for a percept at (u, v): its cell's saccade; for
  /// a point outside the retina, the saccade of the outer cell in its
  /// direction (which moves it inwards). Zero in the central area.
  void saccade(double u, double v, double& pan, double& tilt) const noexcept;

 private:
  RetinaConstants rc_;
  int width_, height_;
  double cu_, cv_, central_;
  std::array<RetinaCell, 12> inner_, outer_;
};

}  // namespace handeye::vision
