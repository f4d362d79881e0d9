// One frame to percepts: colour salience per colour rule, the 3-D position
// and size of each blob from the camera's per-pixel 3-D image, and where it
// falls on the retina with the saccade that foveates it.
//
// 3-D: the median of the blob's 3-D points near its centroid is a point on
// the object's visible surface; the object's size follows from its extent
// and that depth; its centre lies half a size further along the ray through
// the centroid (exact for a sphere, the paper's ball).
//
// Thread contract: one Eye per thread; process() does not allocate.
#pragma once

#include <array>
#include <vector>

#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"
#include "retina.hpp"
#include "salience.hpp"

namespace handeye::vision {

struct EyeParams {
  std::vector<SalienceParams> colours{SalienceParams{}};
  /// The saccade map's reference head pose and nominal depth.
  double map_pan = 0, map_tilt = 0.8, map_depth = 0.5;
  /// Half-width of the window around the centroid whose 3-D points are used.
  int window = 3;
};

class Eye {
 public:
  Eye(const StereoModel& model, const EyeParams& p);

  void process(const StereoFrame& frame, PerceptSet& out) noexcept;

  const Retina& retina() const noexcept { return retina_; }
  const Salience& salience(int colour) const { return salience_[static_cast<std::size_t>(colour)]; }
  int colours() const noexcept { return static_cast<int>(salience_.size()); }

 private:
  bool locate(const StereoFrame& f, const Salience& s, const Blob& b, Percept& p) noexcept;

  StereoModel model_;
  EyeParams p_;
  Retina retina_;
  std::vector<Salience> salience_;
  std::array<Blob, PerceptSet::kMax> blobs_{};
  std::vector<float> zs_;  // window scratch
};

}  // namespace handeye::vision
