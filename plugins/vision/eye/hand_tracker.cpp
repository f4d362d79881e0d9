#include "hand_tracker.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "handeye/stereo_geometry.hpp"

namespace handeye::vision {

HandTracker::HandTracker(const StereoModel& model, const HandTrackerParams& p)
    : model_(model), p_(p) {
  grey_.create(model.intrinsics.height, model.intrinsics.width, CV_8UC1);
  prev_grey_.create(model.intrinsics.height, model.intrinsics.width, CV_8UC1);
  mask_.create(model.intrinsics.height, model.intrinsics.width, CV_8UC1);
  detect_mask_.create(model.intrinsics.height, model.intrinsics.width, CV_8UC1);
  region_.reserve(kMaxRegion);
}

namespace {

constexpr int kNever = 1 << 20;

double median(std::vector<double>& v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

void HandTracker::outline(const StereoFrame& frame, HandEstimate& est) {
  est.outline = 0;
  if (!est.found || !frame.has_points) return;
  const CameraIntrinsics& k = model_.intrinsics;
  const auto* pts = reinterpret_cast<const float*>(frame.points.data.data());
  const auto at = [&](int u, int v) {
    return pts + 3 * (static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + static_cast<std::size_t>(u));
  };
  const auto valid = [](const float* q) {
    return std::isfinite(q[0]) && std::isfinite(q[1]) && std::isfinite(q[2]) && q[2] > 0;
  };
  const int u0 = std::max(0, static_cast<int>(est.left - p_.outline_grow_px));
  const int u1 = std::min(k.width - 1, static_cast<int>(est.right + p_.outline_grow_px));
  const int v0 = std::max(0, static_cast<int>(est.top - p_.outline_grow_px));
  const int v1 = std::min(k.height - 1, static_cast<int>(est.bottom + p_.outline_grow_px));
  if (u1 < u0 || v1 < v0) return;
  mask_(cv::Rect(u0, v0, u1 - u0 + 1, v1 - v0 + 1)).setTo(0);
  region_.clear();
  // Seeds: each hand feature's nearest point around it (features sit on
  // edges, where the pixel itself may be the background behind the arm).
  for (std::size_t i = 0; i < cur_.size(); ++i) {
    if (!hand_[i]) continue;
    const int pu = static_cast<int>(cur_[i].x), pv = static_cast<int>(cur_[i].y);
    int bu = -1, bv = -1;
    for (int v = std::max(pv - 2, v0); v <= std::min(pv + 2, v1); ++v) {
      for (int u = std::max(pu - 2, u0); u <= std::min(pu + 2, u1); ++u) {
        if (valid(at(u, v)) && (bu < 0 || at(u, v)[2] < at(bu, bv)[2])) {
          bu = u;
          bv = v;
        }
      }
    }
    if (bu < 0 || mask_.at<unsigned char>(bv, bu)) continue;
    mask_.at<unsigned char>(bv, bu) = 1;
    region_.emplace_back(bu, bv);
  }
  // Grown over continuous depth: neighbours whose 3-D points are within
  // outline_step_m of each other are one surface (the arm, not the table
  // centimetres behind it).
  const double step2 = p_.outline_step_m * p_.outline_step_m;
  for (std::size_t n = 0; n < region_.size() && region_.size() < kMaxRegion; ++n) {
    const cv::Point c = region_[n];
    const float* q = at(c.x, c.y);
    const int du[4] = {1, -1, 0, 0}, dv[4] = {0, 0, 1, -1};
    for (int d = 0; d < 4; ++d) {
      const int u = c.x + du[d], v = c.y + dv[d];
      if (u < u0 || u > u1 || v < v0 || v > v1 || mask_.at<unsigned char>(v, u)) continue;
      const float* r = at(u, v);
      if (!valid(r)) continue;
      const double dx = r[0] - q[0], dy = r[1] - q[1], dz = r[2] - q[2];
      if (dx * dx + dy * dy + dz * dz > step2) continue;
      mask_.at<unsigned char>(v, u) = 1;
      region_.emplace_back(u, v);
    }
  }
  if (region_.size() < 3) return;
  // The region's outer boundaries: one per piece (an arm part in front of
  // another cuts the surface behind it into pieces, and the hand's end may
  // be one of them). findContours leaves a one-pixel frame alone: the mask
  // is cleared around the box first.
  const cv::Rect box(std::max(0, u0 - 1), std::max(0, v0 - 1), std::min(k.width, u1 + 2) - std::max(0, u0 - 1),
                     std::min(k.height, v1 + 2) - std::max(0, v0 - 1));
  cv::Mat roi = mask_(box);
  roi.row(0).setTo(0);
  roi.row(roi.rows - 1).setTo(0);
  roi.col(0).setTo(0);
  roi.col(roi.cols - 1).setTo(0);
  cv::findContours(roi, contours_, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE, box.tl());
  // Pieces of kMinPiece boundary pixels or more, largest first, each
  // simplified with one tolerance, raised until all fit in kMaxOutline.
  constexpr std::size_t kMinPiece = 20;
  std::sort(contours_.begin(), contours_.end(),
            [](const std::vector<cv::Point>& x, const std::vector<cv::Point>& y) { return x.size() > y.size(); });
  while (!contours_.empty() && contours_.back().size() < kMinPiece) contours_.pop_back();
  if (contours_.empty()) return;
  pieces_.resize(contours_.size());
  for (double eps = 1.0;; eps *= 1.3) {
    std::size_t total = 0;
    for (std::size_t i = 0; i < contours_.size(); ++i) {
      cv::approxPolyDP(contours_[i], pieces_[i], eps, true);
      total += pieces_[i].size() >= 3 ? pieces_[i].size() : 0;
    }
    if (total <= static_cast<std::size_t>(HandView::kMaxOutline)) break;
  }
  for (std::size_t i = 0; i < pieces_.size(); ++i) {
    if (pieces_[i].size() < 3) continue;
    for (const cv::Point& h : pieces_[i]) {
      const float* q = at(h.x, h.y);
      auto& out = est.vertex[static_cast<std::size_t>(est.outline++)];
      out = {static_cast<float>(h.x) + 0.5f, static_cast<float>(h.y) + 0.5f, q[0], q[1], q[2],
             static_cast<float>(i)};
    }
  }
}

HandEstimate HandTracker::step(const StereoFrame& frame, const cv::Point2d* expected,
                               const cv::Point2d* target) {
  HandEstimate est;
  const cv::Mat bgr(frame.left.height, frame.left.width, CV_8UC3,
                    const_cast<std::uint8_t*>(frame.left.data.data()), frame.left.stride());
  cv::cvtColor(bgr, grey_, cv::COLOR_BGR2GRAY);
  const CameraIntrinsics& k = model_.intrinsics;
  hand_.clear();
  if (have_prev_ && !prev_.empty()) {
    cv::calcOpticalFlowPyrLK(prev_grey_, grey_, prev_, cur_, status_, err_,
                             cv::Size(p_.window, p_.window), p_.levels);
    // Forward-backward check: a feature that does not track back to where
    // it came from (occlusion at the arm's edge, drift) is dropped.
    cv::calcOpticalFlowPyrLK(grey_, prev_grey_, cur_, back_, back_status_, err_,
                             cv::Size(p_.window, p_.window), p_.levels);
    for (std::size_t i = 0; i < cur_.size(); ++i) {
      if (!back_status_[i] ||
          std::hypot(back_[i].x - prev_[i].x, back_[i].y - prev_[i].y) > p_.max_round_trip_px) {
        status_[i] = 0;
      }
    }
    // Where the head's motion alone moves a static point seen at prev_[i].
    const Eigen::Isometry3d before = left_camera_in_root(model_, prev_pan_, prev_tilt_);
    const Eigen::Isometry3d after_inv =
        left_camera_in_root(model_, frame.head_pan, frame.head_tilt).inverse();
    const Eigen::Isometry3d moved = after_inv * before;
    hand_.assign(cur_.size(), 0);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < cur_.size(); ++i) {
      if (!status_[i]) continue;
      const double depth = prev_depth_[i];
      const Eigen::Vector3d r = ray(k, prev_[i].x, prev_[i].y);
      double eu = prev_[i].x, ev = prev_[i].y;
      project(k, moved * (r * (depth / r.z())), eu, ev);
      const double du = cur_[i].x - eu, dv = cur_[i].y - ev;  // motion the head does not explain
      const double m = std::hypot(du, dv);
      // Prediction errors grow with the head's own image motion (aliased
      // edges, the aperture problem along them): the threshold grows with it.
      const double head_flow = std::hypot(eu - prev_[i].x, ev - prev_[i].y);
      bool arm = m > p_.min_motion_px + p_.head_motion_share * head_flow;
      if (arm && expected != nullptr) {
        const double n = std::hypot(expected->x, expected->y);
        arm = n > 0 && (du * expected->x + dv * expected->y) / (m * n) > 0.7;
      }
      // The hand's features keep moving: one step's motion alone (an aliased
      // edge's jump) is not enough.
      const bool moving = arm;
      arm = moving && moved_[i] != 0;
      moved_[i] = moving ? 1 : 0;
      // A feature that moved as the arm stays the hand's for hold_frames.
      since_hand_[i] = arm ? 0 : std::min(since_hand_[i] + 1, kNever);
      hand_[i] = since_hand_[i] <= p_.hold_frames ? 1 : 0;
      // Keep what is still tracked for the next step.
      cur_[kept] = cur_[i];
      hand_[kept] = hand_[i];
      moved_[kept] = moved_[i];
      since_hand_[kept] = since_hand_[i];
      ++kept;
    }
    cur_.resize(kept);
    hand_.resize(kept);
    moved_.resize(kept);
    since_hand_.resize(kept);
    // The hand is one compact region: candidates far from the candidates'
    // median (edges the head's motion makes jump, elsewhere in the image)
    // are not the hand's.
    xs_.clear();
    ys_.clear();
    for (std::size_t i = 0; i < cur_.size(); ++i) {
      if (hand_[i]) {
        xs_.push_back(cur_[i].x);
        ys_.push_back(cur_[i].y);
      }
    }
    if (!xs_.empty()) {
      const double mu = median(xs_), mv = median(ys_);
      xs_.clear();
      ys_.clear();
      for (std::size_t i = 0; i < cur_.size(); ++i) {
        if (!hand_[i]) continue;
        if (std::hypot(cur_[i].x - mu, cur_[i].y - mv) > p_.cluster_px) {
          hand_[i] = 0;
          continue;
        }
        xs_.push_back(cur_[i].x);
        ys_.push_back(cur_[i].y);
        if (!est.found) {
          est.left = est.right = cur_[i].x;
          est.top = est.bottom = cur_[i].y;
          est.near_u = cur_[i].x;
          est.near_v = cur_[i].y;
        }
        est.found = true;
        est.left = std::min<double>(est.left, cur_[i].x);
        est.right = std::max<double>(est.right, cur_[i].x);
        est.top = std::min<double>(est.top, cur_[i].y);
        est.bottom = std::max<double>(est.bottom, cur_[i].y);
        if (target != nullptr && std::hypot(cur_[i].x - target->x, cur_[i].y - target->y) <
                                     std::hypot(est.near_u - target->x, est.near_v - target->y)) {
          est.near_u = cur_[i].x;
          est.near_v = cur_[i].y;
        }
      }
    }
    est.features = static_cast<int>(xs_.size());
    if (est.found) {
      est.u = median(xs_);
      est.v = median(ys_);
      if (target != nullptr) {
        est.offset_u = est.near_u - target->x;
        est.offset_v = est.near_v - target->y;
      }
    }
    outline(frame, est);
  } else {
    cur_.clear();
    moved_.clear();
    since_hand_.clear();
  }
  shown_ = cur_;
  shown_hand_ = hand_;
  if (static_cast<int>(cur_.size()) < p_.redetect_below || ++since_detect_ >= p_.redetect_every) {
    since_detect_ = 0;
    // New corners join the tracked ones (which keep their history) where
    // none is tracked yet: the strongest corners of the untracked part of
    // the image, so that an arm coming into view gets features even when
    // the table's edges already hold max_corners (up to twice that in all).
    detect_mask_.setTo(255);
    for (const cv::Point2f& q : cur_)
      cv::circle(detect_mask_, q, static_cast<int>(std::ceil(p_.min_distance)), cv::Scalar(0), -1);
    cv::goodFeaturesToTrack(grey_, fresh_, p_.max_corners, p_.quality, p_.min_distance, detect_mask_);
    for (const cv::Point2f& q : fresh_) {
      if (static_cast<int>(cur_.size()) >= 2 * p_.max_corners) break;
      cur_.push_back(q);
      moved_.push_back(0);
      since_hand_.push_back(kNever);
    }
  }
  std::swap(prev_grey_, grey_);
  prev_ = cur_;
  // Each feature's depth in this frame, for taking out the head's motion at
  // the next step.
  const auto* pts =
      frame.has_points ? reinterpret_cast<const float*>(frame.points.data.data()) : nullptr;
  prev_depth_.assign(prev_.size(), p_.nominal_depth);
  for (std::size_t i = 0; i < prev_.size() && pts != nullptr; ++i) {
    const int pu = static_cast<int>(prev_[i].x), pv = static_cast<int>(prev_[i].y);
    if (pu < 0 || pv < 0 || pu >= k.width || pv >= k.height) continue;
    const float z = pts[3 * (static_cast<std::size_t>(pv) * static_cast<std::size_t>(k.width) +
                             static_cast<std::size_t>(pu)) +
                        2];
    if (std::isfinite(z) && z > 0) prev_depth_[i] = z;
  }
  prev_pan_ = frame.head_pan;
  prev_tilt_ = frame.head_tilt;
  have_prev_ = true;
  return est;
}

}  // namespace handeye::vision
