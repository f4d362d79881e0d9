// What vision hands the RT thread: the salient objects of one frame, where
// they are in the image, in which area of the retina-like visual system
// (paper A Fig. 4) they fall, their 3-D position where the central area
// gives one, and the head motion that would foveate them.
//
// Fixed-size and trivially copyable, so it crosses threads through
// Latest<PerceptSet> (channel.hpp) without allocating.
#pragma once

#include <array>
#include <cstdint>

namespace handeye {

/// Paper A's three areas, and outside them all.
enum class RetinaArea : int { central = 0, inner = 1, outer = 2, outside = 3 };

struct Percept {
  /// Left image, continuous pixels (pixel u spans [u, u + 1)): the centre
  /// of the circle the blob's outline follows when it follows one (a round
  /// object part of which is hidden), else the blob's centroid.
  double u = 0, v = 0;
  double size_px = 0;   ///< extent from leftmost to rightmost pixel
  std::int32_t area_px = 0;
  std::int32_t colour = 0;  ///< index of the colour rule that found it
  RetinaArea area = RetinaArea::outside;
  std::int32_t cell = -1;  ///< 0..11 in the inner or outer area, else -1
  /// The blob touches the image's edge: part of it may be out of view, and
  /// its position in the image is uncertain by up to its size.
  bool clipped = false;
  /// Head displacement that foveates it (rad): the cell's saccade, or for
  /// the central area none.
  double saccade_pan = 0, saccade_tilt = 0;
  /// 3-D position, only in the central area (paper A: the inner and outer
  /// areas carry motor information only): the object's centre in the left
  /// optical frame and in the root frame, metres, and its size.
  bool has_position = false;
  double position[3] = {0, 0, 0};
  double position_root[3] = {0, 0, 0};
  double size_m = 0;
};

/// The hand as the hand tracker sees it (thesis B 3.3.4): the features that
/// move on their own (not with the head), their median and extent.
struct HandView {
  bool found = false;
  std::int32_t features = 0;
  double u = 0, v = 0;
  double left = 0, right = 0, top = 0, bottom = 0;
  /// The moving arm's outline around those features, where the camera gives
  /// a 3-D image: its boundaries' vertices, each boundary's in order and its
  /// vertices together, each (u, v, x, y, z, piece): the pixel, the 3-D
  /// point in the left optical frame (m), and which boundary (0, 1, ...:
  /// parts of the arm in front of others cut it into pieces). The hand is
  /// at the outline's far end.
  static constexpr int kMaxOutline = 96;
  std::int32_t outline = 0;
  std::array<std::array<float, 6>, kMaxOutline> vertex{};
};

struct PerceptSet {
  static constexpr int kMax = 8;
  std::uint64_t sequence = 0;          ///< the frame's
  std::int64_t stamp_ns = 0;           ///< the frame's capture time
  double head_pan = 0, head_tilt = 0;  ///< head at capture
  std::int32_t count = 0;              ///< largest first
  std::array<Percept, kMax> items{};
  HandView hand;  ///< when the eye tracks the hand
};

}  // namespace handeye
