// One frame to percepts: colour salience per colour rule, the 3-D position
// and size of each blob from the camera's per-pixel 3-D image, and where it
// falls on the retina with the saccade that foveates it.
//
// 3-D: the median of the blob's 3-D points near its centroid is a point on
// the object's visible surface; the object's size follows from its extent
// and that depth; its centre lies half a size further along the ray through
// the centroid (exact for a sphere, the paper's ball). Without a 3-D image,
// the blob's disparity in the stereo pair (SAD, StereoBM or SGBM) gives the
// depth of its outline, about that of its centre.
//
// Thread contract: one Eye per thread; process() does not allocate.
#pragma once

#include <array>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"
#include "retina.hpp"
#include "salience.hpp"

namespace handeye::vision {

/// Where depth comes from when the camera gives no per-pixel 3-D image.
enum class StereoMethod : int { sad = 0, bm = 1, sgbm = 2 };

struct EyeParams {
  std::vector<SalienceParams> colours{SalienceParams{}};
  /// The saccade map's reference head pose and nominal depth.
  double map_pan = 0, map_tilt = 0.8, map_depth = 0.5;
  /// Half-width of the window around the centroid whose 3-D points are used.
  int window = 3;
  /// Without per-pixel 3-D: the blob's disparity between the rectified
  /// pair, by sum of absolute differences over the blob's box along the
  /// epipolar line (thesis B's SAD, sub-pixel by a parabola), or OpenCV's
  /// StereoBM / StereoSGBM on the band of rows that holds the blob.
  StereoMethod stereo = StereoMethod::sad;
  double min_depth = 0.25;  ///< m: bounds the disparity search
  int block_size = 11;      ///< bm, sgbm
  /// With per-pixel 3-D: fit a sphere to the blob's surface points and take
  /// its centre when the fit holds (round objects, the hand's ball, part of
  /// which the arm hides: the visible part's centroid and extent would be
  /// off by up to its radius). Else the centroid-and-extent estimate.
  bool fit_spheres = true;
  /// In the image: a blob's position is the centre of the circle its
  /// outline follows when it follows one (Salience::fit_circle), else its
  /// centroid. The retina's area, the saccade and eq. 8 outside the
  /// central area all go by it.
  bool fit_circles = true;
};

class Eye {
 public:
  Eye(const StereoModel& model, const EyeParams& p);

  void process(const StereoFrame& frame, PerceptSet& out) noexcept;

  const Retina& retina() const noexcept { return retina_; }
  /// A learned saccade map in place of the innate one (Retina::use_saccade_map).
  bool use_saccade_map(const SaccadeMap& map) noexcept { return retina_.use_saccade_map(map); }
  const Salience& salience(int colour) const { return salience_[static_cast<std::size_t>(colour)]; }
  int colours() const noexcept { return static_cast<int>(salience_.size()); }

 private:
  bool locate(const StereoFrame& f, const Salience& s, const Blob& b, Percept& p) noexcept;
  /// The blob's disparity (px) from the stereo pair, or <= 0.
  double disparity(const StereoFrame& f, const Salience& s, const Blob& b) noexcept;
  /// The blob's centre and size from a depth: of its visible surface (then
  /// the centre is half a size further), or of its centre.
  bool place(const StereoFrame& f, const Blob& b, double z, bool surface_depth,
             Percept& p) noexcept;
  /// A sphere through the blob's 3-D points (left optical frame): true with
  /// its centre and radius when at least 30 points fit it within a tenth of
  /// its radius (RMS).
  bool fit_sphere(const StereoFrame& f, const Salience& s, const Blob& b, Eigen::Vector3d& centre,
                  double& radius) const noexcept;

  StereoModel model_;
  EyeParams p_;
  Retina retina_;
  std::vector<Salience> salience_;
  std::array<Blob, PerceptSet::kMax> blobs_{};
  std::vector<float> zs_;    // window scratch
  std::vector<double> sad_;  // per disparity
  struct Matchers;
  std::shared_ptr<Matchers> matchers_;  // OpenCV state for bm / sgbm
};

}  // namespace handeye::vision
