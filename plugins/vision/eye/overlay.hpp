// The retina-like visual system drawn over a frame (paper A Fig. 4, and the
// bottom row of Fig. 12): the central area's circle, the inner and outer
// cells' circles by eq. 4 (alpha in steps of pi / 50), and each percept as a
// square around it with its centroid marked. For tools and reports.
//
// Thread contract: any non-RT thread (allocates).
#pragma once

#include <opencv2/core.hpp>

#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"
#include "retina.hpp"

namespace handeye::vision {

/// A copy of the left image with the retina and the percepts drawn on it.
cv::Mat overlay(const StereoFrame& frame, const Retina& retina, const PerceptSet& percepts);

/// The live view (the camera topic): overlay()'s, and what the eye decided:
/// the percept in the central area (the fixation) in green with its 3-D
/// position's depth, an arrow from the centre to the largest percept
/// outside it (the saccade it asks for), and the hand tracker's view (its
/// box and the arm's outline) in magenta. Percepts are numbered as the
/// percepts topic numbers them.
cv::Mat live_view(const StereoFrame& frame, const Retina& retina, const PerceptSet& percepts);

}  // namespace handeye::vision
