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
}

namespace {

double median(std::vector<double>& v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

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
      hand_[i] = arm ? 1 : 0;
      // Keep what is still tracked for the next step.
      cur_[kept] = cur_[i];
      hand_[kept] = hand_[i];
      moved_[kept] = moved_[i];
      ++kept;
    }
    cur_.resize(kept);
    hand_.resize(kept);
    moved_.resize(kept);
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
  } else {
    cur_.clear();
    moved_.clear();
  }
  shown_ = cur_;
  shown_hand_ = hand_;
  if (static_cast<int>(cur_.size()) < p_.redetect_below) {
    // New corners join the tracked ones (which keep their history) where
    // none is tracked yet.
    cv::goodFeaturesToTrack(grey_, fresh_, p_.max_corners, p_.quality, p_.min_distance);
    const std::size_t tracked = cur_.size();
    for (const cv::Point2f& q : fresh_) {
      bool taken = false;
      for (std::size_t i = 0; i < tracked && !taken; ++i) {
        taken = std::hypot(cur_[i].x - q.x, cur_[i].y - q.y) < p_.min_distance;
      }
      if (!taken && static_cast<int>(cur_.size()) < p_.max_corners) {
        cur_.push_back(q);
        moved_.push_back(0);
      }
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
