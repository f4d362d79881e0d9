// eye: paper A's retina-like visual system with thesis B's colour salience,
// as a vision plugin. Each frame: salient blobs per colour, their area of the
// retina and saccade, and in the central area their 3-D position.
//
// params:
//   colours: [red]            target channels (red, green, blue), one rule each
//   threshold: 0.25           on target - mean(other two) in normalised RGB
//   min_intensity: 60         R + G + B below which a pixel has no colour
//   min_area: 20              px
//   map_pan: 0, map_tilt: 0.8, map_depth: 0.5   the innate saccade map's
//                             reference head pose (rad) and nominal depth (m)
//   saccade_map: learned      learned: a map the robot learned
//                             (calibrate_saccades; the host keeps it in its
//                             state directory) replaces the innate one;
//                             innate: the innate map always
//   stereo: sad               for cameras without a 3-D image: sad, bm
//                             (StereoBM) or sgbm (StereoSGBM)
//   min_depth: 0.25           m, bounds the disparity search
//   block_size: 11            px, bm and sgbm
//   fit_circles: true         a round blob's image position is its outline's
//                             circle's centre (part of it hidden), else the
//                             centroid
//   track_hand: false         also track the moving hand (optical flow; the
//                             tracker allocates inside OpenCV each frame)
#include <memory>
#include <optional>

#include <algorithm>
#include <opencv2/imgcodecs.hpp>

#include "eye.hpp"
#include "hand_tracker.hpp"
#include "overlay.hpp"
#include "handeye/plugin.hpp"

namespace {

using handeye::Result;

class EyePlugin final : public handeye::Vision {
 public:
  Result on_configure(handeye::Params& p) override {
    params_ = {};
    params_.colours.clear();
    handeye::vision::SalienceParams base;
    base.threshold = p.number("threshold", base.threshold, -0.5, 1.0);
    base.min_intensity = p.number("min_intensity", base.min_intensity, 0, 765);
    base.min_area = static_cast<int>(p.integer("min_area", base.min_area, 1, 1'000'000));
    for (const std::string& c : p.strings("colours", {"red"})) {
      handeye::vision::SalienceParams s = base;
      if (c == "red")
        s.target = handeye::vision::Channel::red;
      else if (c == "green")
        s.target = handeye::vision::Channel::green;
      else if (c == "blue")
        s.target = handeye::vision::Channel::blue;
      else
        p.fail("colours", "'" + c + "' is not red, green or blue");
      params_.colours.push_back(s);
    }
    if (params_.colours.empty()) p.fail("colours", "needs at least one colour");
    params_.map_pan = p.number("map_pan", params_.map_pan, -3.2, 3.2);
    params_.map_tilt = p.number("map_tilt", params_.map_tilt, -3.2, 3.2);
    params_.map_depth = p.number("map_depth", params_.map_depth, 0.05, 10.0);
    const std::string map = p.string("saccade_map", "learned");
    if (map != "learned" && map != "innate") p.fail("saccade_map", "'" + map + "' is not learned or innate");
    learned_map_ = map == "learned";
    const std::string stereo = p.string("stereo", "sad");
    if (stereo == "sad")
      params_.stereo = handeye::vision::StereoMethod::sad;
    else if (stereo == "bm")
      params_.stereo = handeye::vision::StereoMethod::bm;
    else if (stereo == "sgbm")
      params_.stereo = handeye::vision::StereoMethod::sgbm;
    else
      p.fail("stereo", "'" + stereo + "' is not sad, bm or sgbm");
    params_.min_depth = p.number("min_depth", params_.min_depth, 0.05, 10.0);
    params_.block_size = static_cast<int>(p.integer("block_size", params_.block_size, 5, 51));
    params_.fit_circles = p.boolean("fit_circles", true);
    track_hand_ = p.boolean("track_hand", false);
    return p.finish();
  }

  Result bind_camera(const handeye::StereoModel& model) override {
    if (model.intrinsics.width < 16 || model.intrinsics.height < 16 || !(model.intrinsics.fx > 0)) {
      return Result::failure("eye: the camera's model is not usable (image size or focal length)");
    }
    eye_ = std::make_unique<handeye::vision::Eye>(model, params_);
    model_ = model;
    tracker_.reset();
    if (track_hand_) tracker_ = std::make_unique<handeye::vision::HandTracker>(model);
    return Result::success();
  }

  Result use_saccade_map(const handeye::SaccadeMap& map) override {
    if (!learned_map_) return Result::failure("saccade_map is innate: a learned map is not used");
    if (!eye_) return Result::failure("no camera bound");
    const handeye::CameraIntrinsics& k = model_.intrinsics;
    if (map.width != k.width || map.height != k.height) {
      return Result::failure("the map is for " + std::to_string(map.width) + "x" +
                             std::to_string(map.height) + " images, the camera's are " +
                             std::to_string(k.width) + "x" + std::to_string(k.height));
    }
    if (!eye_->use_saccade_map(map)) return Result::failure("the map has a saccade that is not finite or beyond 1.5 rad");
    return Result::success();
  }

  Result on_activate() override {
    return eye_ ? Result::success() : Result::failure("eye: no camera bound");
  }

  bool draw(const handeye::StereoFrame& frame, const handeye::PerceptSet& percepts, int quality,
            std::vector<std::uint8_t>& jpeg, int& width, int& height) noexcept override {
    if (!eye_ || frame.left.data.empty()) return false;
    try {
      const cv::Mat img = handeye::vision::live_view(frame, eye_->retina(), percepts);
      if (!cv::imencode(".jpg", img, jpeg, {cv::IMWRITE_JPEG_QUALITY, std::clamp(quality, 1, 100)}))
        return false;
      width = img.cols;
      height = img.rows;
      return true;
    } catch (...) {
      return false;  // OpenCV failed (out of memory): no image this time
    }
  }

  void process(const handeye::StereoFrame& frame, handeye::PerceptSet& out) noexcept override {
    if (eye_) eye_->process(frame, out);
    out.hand = {};
    if (tracker_) {
      try {
        const handeye::vision::HandEstimate e = tracker_->step(frame);
        out.hand.found = e.found;
        out.hand.features = e.features;
        out.hand.u = e.u;
        out.hand.v = e.v;
        out.hand.left = e.left;
        out.hand.right = e.right;
        out.hand.top = e.top;
        out.hand.bottom = e.bottom;
        out.hand.outline = e.outline;
        out.hand.vertex = e.vertex;
      } catch (...) {
        out.hand = {};  // OpenCV failed (out of memory): no hand this frame
      }
    }
  }

 private:
  handeye::vision::EyeParams params_;
  std::unique_ptr<handeye::vision::Eye> eye_;
  std::unique_ptr<handeye::vision::HandTracker> tracker_;
  bool track_hand_ = false;
  bool learned_map_ = true;
  handeye::StereoModel model_;
};

}  // namespace

HANDEYE_PLUGIN(vision, EyePlugin, "eye", "1.0.0")
