// Hand tracking (thesis B 3.3.4): Shi-Tomasi corners followed between
// frames by pyramidal Lucas-Kanade optical flow. The head's own motion is
// taken out first: each feature's flow is compared with where the head's
// rotation between the two frames (from the encoders in the frames) moves a
// static point at that feature's depth. What is left moving is the arm;
// with the commanded arm motion's expected image direction, only features
// moving that way are kept. Their extent is the hand's region: its point
// nearest to a target gives the hand-to-target offset for closed-loop
// correction.
//
// Thread contract: one tracker per thread (the vision thread). OpenCV's
// optical flow allocates its pyramids inside each call, so step() is not
// allocation-free.
#pragma once

#include <array>
#include <opencv2/core.hpp>
#include <vector>

#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"

namespace handeye::vision {

struct HandTrackerParams {
  int max_corners = 300;           ///< found at a time (at most twice that tracked)
  double quality = 0.01;
  double min_distance = 6;         ///< px between corners
  int window = 21;                 ///< LK window, px
  int levels = 3;                  ///< pyramid levels above the image
  double min_motion_px = 1.0;      ///< residual flow that counts as moving...
  double head_motion_share = 0.5;  ///< ...plus this share of the head's own image motion there
  double nominal_depth = 0.6;      ///< m, where the frame has no 3-D point
  int redetect_below = 80;         ///< corners are found again when fewer are tracked...
  int redetect_every = 5;          ///< ...and every this many frames (where none is tracked yet)
  double max_round_trip_px = 0.5;  ///< forward-backward tracking error that drops a feature
  double cluster_px = 150;         ///< hand features lie this close to their median
  /// A feature that moved as the arm stays the hand's this many frames after
  /// it stops (while it is tracked), so that the hand is seen at rest, after
  /// a motion, as a closed loop needs it.
  int hold_frames = 45;
  double outline_grow_px = 120;  ///< the outline is looked for this far around the hand features
  double outline_step_m = 0.006; ///< neighbouring 3-D points this close are one surface
};

struct HandEstimate {
  bool found = false;
  int features = 0;                                 ///< features moving as the arm
  double u = 0, v = 0;                              ///< their median
  double left = 0, right = 0, top = 0, bottom = 0;  ///< their extent
  /// The hand feature nearest to the target given to step(), and its offset
  /// from it (px); 0 when no target was given.
  double near_u = 0, near_v = 0, offset_u = 0, offset_v = 0;
  /// The moving arm's outline around the hand features: the boundaries of
  /// the surface grown from them over continuous depth in the frame's 3-D
  /// image, simplified to at most kMaxOutline vertices in all, each vertex's
  /// pixel, 3-D point and piece (HandView::vertex). None without a 3-D image.
  int outline = 0;
  std::array<std::array<float, 6>, HandView::kMaxOutline> vertex{};
};

class HandTracker {
 public:
  HandTracker(const StereoModel& model, const HandTrackerParams& p = {});

  /// One frame. `expected` (optional, px per frame): the image direction in
  /// which the commanded arm motion should move the hand; `target`
  /// (optional): the pixel to measure the hand's offset from.
  HandEstimate step(const StereoFrame& frame, const cv::Point2d* expected = nullptr,
                    const cv::Point2d* target = nullptr);

  /// The features of the last step and whether each was the hand's.
  const std::vector<cv::Point2f>& features() const noexcept { return shown_; }
  const std::vector<unsigned char>& is_hand() const noexcept { return shown_hand_; }

 private:
  void outline(const StereoFrame& frame, HandEstimate& est);
  static constexpr std::size_t kMaxRegion = 200'000;  // pixels grown at most

  StereoModel model_;
  HandTrackerParams p_;
  cv::Mat grey_, prev_grey_;
  std::vector<cv::Point2f> prev_, cur_, back_, fresh_;
  std::vector<unsigned char> moved_;  // per tracked feature: it moved at the last step
  std::vector<int> since_hand_;       // per tracked feature: frames since it moved as the arm
  int since_detect_ = 0;              // frames since corners were last looked for
  cv::Mat mask_;                      // the outline's grown pixels
  cv::Mat detect_mask_;               // where no feature is tracked yet
  std::vector<cv::Point> region_;
  std::vector<std::vector<cv::Point>> pieces_;
  std::vector<std::vector<cv::Point>> contours_;
  std::vector<unsigned char> back_status_;
  std::vector<double> prev_depth_;
  std::vector<unsigned char> status_, hand_;
  std::vector<cv::Point2f> shown_;
  std::vector<unsigned char> shown_hand_;
  std::vector<float> err_;
  std::vector<double> xs_, ys_;
  double prev_pan_ = 0, prev_tilt_ = 0;
  bool have_prev_ = false;
};

}  // namespace handeye::vision
