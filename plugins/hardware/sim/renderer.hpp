// Renders the simulated stereo camera: shaded, z-buffered spheres, boxes,
// cylinders and planes by ray casting in each camera's frame, into the
// preallocated images of a StereoFrame, with the left camera's per-pixel 3-D
// point image (as a Bumblebee2 gives it) and stereo depth noise.
//
// The world's objects do not move, so what they look like from one head pose
// is kept and reused until the head moves; only the arm is drawn anew each
// frame.
//
// Thread contract: one renderer per thread; render() does not allocate once
// the first frame of a given size has been drawn.
#pragma once

#include <Eigen/Core>

#include <cstdint>
#include <vector>

#include "handeye/devices.hpp"
#include "kinematics.hpp"
#include "world.hpp"

namespace handeye::sim {

/// What the camera sees besides the world: the arm and the head's pose.
struct SceneState {
  std::uint64_t sequence = 0;
  std::int64_t stamp_ns = 0;
  double arm[3] = {0, 0, 0};  ///< true joint angles, rad
  double pan = 0, tilt = 0;   ///< true head angles, rad (what is drawn)
  double measured_pan = 0, measured_tilt = 0;  ///< the head encoders at capture (what the frame says)
  bool ball_in_gripper = true;
};

struct RenderOptions {
  /// Stereo disparity noise (px, one sigma): depth noise grows with z^2 as
  /// sigma_z = z^2 sigma_d / (f b). 0: exact depth.
  double disparity_noise_px = 0.1;
  std::uint64_t seed = 1;
  std::array<float, 3> arm_colour{0.22f, 0.22f, 0.24f};
  std::array<float, 3> ball_colour{1.0f, 0.45f, 0.0f};  ///< orange ping-pong ball
  std::array<float, 3> sensor_colour{0.1f, 0.1f, 0.1f};
};

class Renderer {
 public:
  Renderer(const StereoModel& model, const ArmGeometry& arm, const World& world,
           const RenderOptions& options);

  /// Draws both cameras for `scene` into `frame` (sized by allocate()).
  void render(const SceneState& scene, StereoFrame& frame) noexcept;
  /// Sizes a frame's images for this camera.
  void allocate(StereoFrame& frame) const;

  /// Drops the cached world layer (the next frame draws everything).
  void invalidate() noexcept { cache_valid_ = false; }

 private:
  struct Primitive {
    Shape shape = Shape::sphere;
    Eigen::Vector3f centre = Eigen::Vector3f::Zero();        // camera frame
    Eigen::Matrix3f rotation = Eigen::Matrix3f::Identity();  // object axes in camera frame
    Eigen::Vector3f half = Eigen::Vector3f::Zero();          // box half extents
    float radius = 0;
    float half_height = 0;
    Eigen::Vector3f normal = Eigen::Vector3f::UnitZ();       // plane
    float bounding = 0;
    std::array<float, 3> colour{};
    // Cylinders wholly in front of the camera: the image lies within `spread`
    // pixels of the projected axis (a0, a1), which bounds each row's span.
    bool has_axis = false;
    float a0u = 0, a0v = 0, a1u = 0, a1v = 0, spread = 0;
  };
  struct Target {
    std::uint8_t* bgr;
    float* depth;   // z buffer
    float* points;  // xyz per pixel or nullptr
  };

  void add_world(const Eigen::Isometry3d& cam_from_root, std::vector<Primitive>& out) const;
  void add_arm(const SceneState& s, const Eigen::Isometry3d& cam_from_root,
               std::vector<Primitive>& out) const;
  struct Rect {
    int u0 = 0, u1 = 0, v0 = 0, v1 = 0;
    bool empty() const noexcept { return u1 <= u0 || v1 <= v0; }
  };
  /// Screen rectangle that holds a primitive (the whole image for planes and
  /// for anything reaching behind the near plane).
  Rect bounds(const Primitive& p) const noexcept;
  Rect sphere_bounds(const Eigen::Vector3f& c, float r) const noexcept;
  /// Fills a cylinder's projected axis and spread when it is in front.
  void project_axis(Primitive& p) const noexcept;
  /// The columns of row v a primitive may cover, within [u0, u1).
  void row_span(const Primitive& p, int v, int& u0, int& u1) const noexcept;
  void draw(const Primitive& p, const Eigen::Vector3f& light, const Target& t) const noexcept;
  void clear(const Target& t) const noexcept;

  StereoModel model_;
  ArmGeometry arm_;
  const World& world_;
  RenderOptions options_;
  int width_, height_;
  std::vector<float> ray_x_, ray_y_;  // normalised image coordinates per column / row
  std::vector<float> noise_;          // unit normal deviates, looked up by pixel and frame

  // Cached world layer, per camera (0 left, 1 right).
  bool cache_valid_ = false;
  double cache_pan_ = 0, cache_tilt_ = 0;
  std::vector<std::uint8_t> cache_bgr_[2];
  std::vector<float> cache_depth_[2];
  std::vector<float> cache_points_;
  std::vector<float> depth_[2];
  std::vector<Primitive> prims_;
};

}  // namespace handeye::sim
