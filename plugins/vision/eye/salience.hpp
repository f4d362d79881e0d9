// Colour salience (thesis B 3.3.2): in normalised RGB, the target channel
// minus the mean of the other two, thresholded; connected regions of what
// passes are the salient blobs, largest first, with their centroid (first
// moments) and extent (leftmost to rightmost pixel).
//
// A pixel darker than `min_intensity` (R + G + B) has no reliable colour and
// is never salient; so a large uniform region that is not the target colour
// (thesis B's sky) gives a value near 0 and is never salient either.
//
// Thread contract: one Salience per thread. detect() does not allocate: the
// buffers are sized for the image in the constructor.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "handeye/devices.hpp"

namespace handeye::vision {

enum class Channel : int { red = 0, green = 1, blue = 2 };

struct SalienceParams {
  Channel target = Channel::red;
  /// On the normalised value target - (other1 + other2) / 2, in [-0.5, 1].
  double threshold = 0.25;
  double min_intensity = 60;  ///< R + G + B, 0..765
  int min_area = 20;          ///< px
};

struct Blob {
  double u = 0, v = 0;  ///< centroid, continuous pixel coordinates
  std::int32_t area = 0;
  std::int32_t left = 0, right = 0, top = 0, bottom = 0;  ///< inclusive pixel bounds
  std::int32_t label = 0;                                 ///< in labels()
  double size_px() const noexcept { return right - left + 1; }
};

class Salience {
 public:
  Salience(const SalienceParams& p, int width, int height);

  /// The largest blobs of a BGR image (at most out.size()), largest first;
  /// returns how many.
  int detect(const Image& bgr, std::span<Blob> out) noexcept;

  /// The circle that the blob's outline follows, from the last detect():
  /// true with its centre (continuous pixel coordinates) and radius when a
  /// quarter of the outline lies on one circle, covering a quarter of its
  /// circumference, and the blob fills a tenth of it. A round object part of which something nearer hides (the hand's
  /// ball behind the arm), or that the image's edge cuts, keeps its centre
  /// this way, where the visible part's centroid is off by up to its
  /// radius. Outline pixels are those with a neighbour in the image that is
  /// not in the blob; a circle is found by sampling triples of them
  /// (deterministically) and refined by least squares on its inliers.
  bool fit_circle(const Blob& b, double& u, double& v, double& radius) noexcept;

  /// Per pixel: the blob label of the last detect() (0: not salient).
  const std::vector<std::int32_t>& labels() const noexcept { return label_; }
  int width() const noexcept { return w_; }
  int height() const noexcept { return h_; }
  const SalienceParams& params() const noexcept { return p_; }
  /// The salience value as a grey image (0..255 for -0.5..1), for reports;
  /// writes `out` (width x height bytes).
  void grey(const Image& bgr, std::uint8_t* out) const noexcept;

 private:
  std::int32_t find(std::int32_t x) noexcept;

  SalienceParams p_;
  int w_, h_;
  std::vector<std::int32_t> label_;   // per pixel
  std::vector<std::int32_t> parent_;  // union-find over provisional labels
  struct Acc {
    std::int64_t n, su, sv;
    std::int32_t left, right, top, bottom;
  };
  std::vector<Acc> acc_;
  std::vector<float> outline_;  // fit_circle's points, u v interleaved
};

}  // namespace handeye::vision
