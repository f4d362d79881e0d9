#include "renderer.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace handeye::sim {
namespace {

constexpr float kNear = 0.02f;
constexpr float kInf = std::numeric_limits<float>::infinity();

Eigen::Vector3f f(const Eigen::Vector3d& v) { return v.cast<float>(); }

// Ray p(t) = t * d from the optical centre; returns the depth-scaled t (d has
// z = 1, so t is the point's z) and the outward normal, or t = inf.
inline float hit_sphere(const Eigen::Vector3f& c, float r, const Eigen::Vector3f& d,
                        Eigen::Vector3f& n) noexcept {
  const float a = d.squaredNorm();
  const float b = d.dot(c);
  const float disc = b * b - a * (c.squaredNorm() - r * r);
  if (disc < 0) return kInf;
  const float t = (b - std::sqrt(disc)) / a;
  if (t < kNear) return kInf;
  n = (t * d - c) / r;
  return t;
}

inline float hit_box(const Eigen::Vector3f& c, const Eigen::Matrix3f& rot, const Eigen::Vector3f& h,
                     const Eigen::Vector3f& d, Eigen::Vector3f& n) noexcept {
  const Eigen::Vector3f o = rot.transpose() * (-c);
  const Eigen::Vector3f dl = rot.transpose() * d;
  float tmin = -kInf, tmax = kInf;
  int axis = 0;
  float sign = 1;
  for (int i = 0; i < 3; ++i) {
    if (std::fabs(dl[i]) < 1e-12f) {
      if (o[i] < -h[i] || o[i] > h[i]) return kInf;
      continue;
    }
    float t1 = (-h[i] - o[i]) / dl[i];
    float t2 = (h[i] - o[i]) / dl[i];
    float s = -1;
    if (t1 > t2) {
      std::swap(t1, t2);
      s = 1;
    }
    if (t1 > tmin) {
      tmin = t1;
      axis = i;
      sign = s;
    }
    tmax = std::min(tmax, t2);
  }
  if (tmax < tmin || tmin < kNear) return kInf;
  n = rot.col(axis) * sign;
  return tmin;
}

inline float hit_cylinder(const Eigen::Vector3f& c, const Eigen::Vector3f& axis, float r, float hh,
                          const Eigen::Vector3f& d, Eigen::Vector3f& n) noexcept {
  const Eigen::Vector3f w = -c;
  const float da = d.dot(axis), wa = w.dot(axis);
  const Eigen::Vector3f dp = d - da * axis, wp = w - wa * axis;
  float best = kInf;
  const float qa = dp.squaredNorm();
  if (qa > 1e-12f) {
    const float qb = dp.dot(wp);
    const float qc = wp.squaredNorm() - r * r;
    const float disc = qb * qb - qa * qc;
    if (disc >= 0) {
      const float t = (-qb - std::sqrt(disc)) / qa;
      const float along = wa + t * da;
      if (t >= kNear && std::fabs(along) <= hh) {
        best = t;
        const Eigen::Vector3f q = w + t * d;
        n = (q - (q.dot(axis)) * axis) / r;
      }
    }
  }
  if (std::fabs(da) > 1e-12f) {
    for (float cap : {-hh, hh}) {
      const float t = (cap - wa) / da;
      if (t < kNear || t >= best) continue;
      const Eigen::Vector3f q = w + t * d;
      if ((q - q.dot(axis) * axis).squaredNorm() <= r * r) {
        best = t;
        n = axis * (cap > 0 ? 1.0f : -1.0f);
      }
    }
  }
  return best;
}

inline float hit_plane(const Eigen::Vector3f& p0, const Eigen::Vector3f& normal,
                       const Eigen::Vector3f& d, Eigen::Vector3f& n) noexcept {
  const float dn = d.dot(normal);
  if (std::fabs(dn) < 1e-9f) return kInf;
  const float t = p0.dot(normal) / dn;
  if (t < kNear) return kInf;
  n = dn < 0 ? normal : Eigen::Vector3f(-normal);
  return t;
}

}  // namespace

Renderer::Renderer(const StereoModel& model, const ArmGeometry& arm, const World& world,
                   const RenderOptions& options)
    : model_(model), arm_(arm), world_(world), options_(options),
      width_(model.intrinsics.width), height_(model.intrinsics.height) {
  const CameraIntrinsics& k = model.intrinsics;
  ray_x_.resize(static_cast<std::size_t>(width_));
  ray_y_.resize(static_cast<std::size_t>(height_));
  // Pixel centres: pixel u covers [u, u+1), its centre is u + 0.5.
  for (int u = 0; u < width_; ++u) ray_x_[u] = static_cast<float>((u + 0.5 - k.cx) / k.fx);
  for (int v = 0; v < height_; ++v) ray_y_[v] = static_cast<float>((v + 0.5 - k.cy) / k.fy);
  std::mt19937_64 rng(options.seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  noise_.resize(1u << 16);
  for (float& x : noise_) x = normal(rng);
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  for (int c = 0; c < 2; ++c) {
    cache_bgr_[c].assign(n * 3, 0);
    cache_depth_[c].assign(n, kInf);
    depth_[c].assign(n, kInf);
  }
  cache_points_.assign(n * 3, 0.0f);
  prims_.reserve(world.objects.size() + 8);
}

void Renderer::allocate(StereoFrame& frame) const {
  frame.left.allocate(width_, height_, PixelFormat::bgr8);
  frame.right.allocate(width_, height_, PixelFormat::bgr8);
  frame.points.allocate(width_, height_, PixelFormat::xyz32f);
  frame.has_points = true;
}

void Renderer::add_world(const Eigen::Isometry3d& cam_from_root, std::vector<Primitive>& out) const {
  for (const Object& o : world_.objects) {
    if (!o.visible) continue;
    Primitive p;
    p.shape = o.shape;
    p.centre = f(cam_from_root * o.position);
    p.rotation = (cam_from_root.linear() * o.rotation).cast<float>();
    p.half = (0.5 * o.size).cast<float>();
    p.radius = static_cast<float>(o.radius);
    p.half_height = static_cast<float>(0.5 * o.height);
    p.normal = p.rotation.col(2);
    p.bounding = static_cast<float>(o.bounding_radius());
    p.colour = o.colour;
    if (p.shape == Shape::cylinder) project_axis(p);
    out.push_back(p);
  }
}

void Renderer::add_arm(const SceneState& s, const Eigen::Isometry3d& cam_from_root,
                       std::vector<Primitive>& out) const {
  const ArmPose pose = arm_forward_kinematics(arm_, s.arm[0], s.arm[1], s.arm[2]);
  auto link = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    Primitive p;
    p.shape = Shape::cylinder;
    const Eigen::Vector3d ca = cam_from_root * a, cb = cam_from_root * b;
    p.centre = f(0.5 * (ca + cb));
    const Eigen::Vector3d axis = (cb - ca).normalized();
    p.rotation = Eigen::Matrix3f::Identity();
    p.rotation.col(2) = f(axis);
    p.radius = static_cast<float>(arm_.link_radius);
    p.half_height = static_cast<float>(0.5 * (cb - ca).norm());
    p.bounding = std::sqrt(p.radius * p.radius + p.half_height * p.half_height);
    p.colour = options_.arm_colour;
    project_axis(p);
    out.push_back(p);
  };
  auto ball = [&](const Eigen::Vector3d& c, double r, const std::array<float, 3>& colour) {
    Primitive p;
    p.shape = Shape::sphere;
    p.centre = f(cam_from_root * c);
    p.radius = static_cast<float>(r);
    p.bounding = p.radius;
    p.colour = colour;
    out.push_back(p);
  };
  link(pose.shoulder, pose.elbow);
  link(pose.elbow, pose.hand);
  ball(pose.elbow, arm_.link_radius * 1.3, options_.arm_colour);
  if (s.ball_in_gripper) {
    ball(pose.hand, arm_.ball_radius, options_.ball_colour);
  } else {
    ball(pose.hand, arm_.touch_radius, options_.sensor_colour);
  }
}

void Renderer::clear(const Target& t) const noexcept {
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  const auto b = static_cast<std::uint8_t>(std::lround(world_.background[2] * 255));
  const auto g = static_cast<std::uint8_t>(std::lround(world_.background[1] * 255));
  const auto r = static_cast<std::uint8_t>(std::lround(world_.background[0] * 255));
  for (std::size_t i = 0; i < n; ++i) {
    t.bgr[3 * i] = b;
    t.bgr[3 * i + 1] = g;
    t.bgr[3 * i + 2] = r;
  }
  std::fill(t.depth, t.depth + n, kInf);
  if (t.points != nullptr) {
    std::fill(t.points, t.points + 3 * n, std::numeric_limits<float>::quiet_NaN());
  }
}

Renderer::Rect Renderer::sphere_bounds(const Eigen::Vector3f& c, float r) const noexcept {
  if (c.z() + r < kNear) return {};  // wholly behind the camera
  if (c.z() - r <= kNear) return {0, width_, 0, height_};
  const CameraIntrinsics& k = model_.intrinsics;
  float umin = kInf, umax = -kInf, vmin = kInf, vmax = -kInf;
  for (float z : {c.z() - r, c.z() + r}) {
    for (float s : {-1.0f, 1.0f}) {
      const float x = (c.x() + s * r) / z, y = (c.y() + s * r) / z;
      umin = std::min(umin, x);
      umax = std::max(umax, x);
      vmin = std::min(vmin, y);
      vmax = std::max(vmax, y);
    }
  }
  Rect out;
  out.u0 = std::clamp(static_cast<int>(std::floor(umin * k.fx + k.cx)) - 1, 0, width_);
  out.u1 = std::clamp(static_cast<int>(std::ceil(umax * k.fx + k.cx)) + 1, 0, width_);
  out.v0 = std::clamp(static_cast<int>(std::floor(vmin * k.fy + k.cy)) - 1, 0, height_);
  out.v1 = std::clamp(static_cast<int>(std::ceil(vmax * k.fy + k.cy)) + 1, 0, height_);
  return out;
}

Renderer::Rect Renderer::bounds(const Primitive& p) const noexcept {
  if (p.shape == Shape::plane) return {0, width_, 0, height_};
  if (p.shape == Shape::cylinder) {
    // A cylinder lies within the spheres of its radius around its end
    // points and the segment between: their screen boxes' union holds it
    // (projection keeps the segment inside the ends' hull).
    const Eigen::Vector3f axis = p.rotation.col(2) * p.half_height;
    const Rect a = sphere_bounds(p.centre - axis, p.radius * 1.4143f);
    const Rect b = sphere_bounds(p.centre + axis, p.radius * 1.4143f);
    if (a.empty() || b.empty()) return sphere_bounds(p.centre, p.bounding);
    return {std::min(a.u0, b.u0), std::max(a.u1, b.u1), std::min(a.v0, b.v0), std::max(a.v1, b.v1)};
  }
  return sphere_bounds(p.centre, p.bounding);
}

void Renderer::project_axis(Primitive& p) const noexcept {
  const Eigen::Vector3f half = p.rotation.col(2) * p.half_height;
  const Eigen::Vector3f a = p.centre - half, b = p.centre + half;
  const float zmin = std::min(a.z(), b.z()) - p.radius;
  if (zmin <= kNear) return;
  const CameraIntrinsics& k = model_.intrinsics;
  const float fx = static_cast<float>(k.fx), fy = static_cast<float>(k.fy);
  const float cx = static_cast<float>(k.cx), cy = static_cast<float>(k.cy);
  p.a0u = fx * a.x() / a.z() + cx;
  p.a0v = fy * a.y() / a.z() + cy;
  p.a1u = fx * b.x() / b.z() + cx;
  p.a1v = fy * b.y() / b.z() + cy;
  // A point within r of the axis projects within f r (1 + |(x, y) / z|) / z
  // of the axis' image; x/z and y/z along a segment are largest at its ends.
  const float ea = std::hypot(a.x() / a.z(), a.y() / a.z());
  const float eb = std::hypot(b.x() / b.z(), b.y() / b.z());
  p.spread = std::max(fx, fy) * p.radius * (1.0f + std::max(ea, eb)) / zmin + 2.0f;
  p.has_axis = true;
}

void Renderer::row_span(const Primitive& p, int v, int& u0, int& u1) const noexcept {
  if (!p.has_axis) return;
  // The stadium around the projected axis: two discs and the band between.
  const float y = static_cast<float>(v) + 0.5f;
  const float rho = p.spread;
  float lo = kInf, hi = -kInf;
  const float ends[2][2] = {{p.a0u, p.a0v}, {p.a1u, p.a1v}};
  for (const auto& e : ends) {
    const float eu = e[0], ev = e[1];
    const float dv = y - ev;
    if (std::fabs(dv) <= rho) {
      const float h = std::sqrt(rho * rho - dv * dv);
      lo = std::min(lo, eu - h);
      hi = std::max(hi, eu + h);
    }
  }
  const float du = p.a1u - p.a0u, dvv = p.a1v - p.a0v;
  const float len = std::hypot(du, dvv);
  if (len > 1e-6f) {
    const float nu = -dvv / len * rho, nv = du / len * rho;
    const float corners[4][2] = {{p.a0u + nu, p.a0v + nv}, {p.a1u + nu, p.a1v + nv},
                                 {p.a1u - nu, p.a1v - nv}, {p.a0u - nu, p.a0v - nv}};
    for (int i = 0; i < 4; ++i) {
      const float* c0 = corners[i];
      const float* c1 = corners[(i + 1) % 4];
      if ((y < c0[1] && y < c1[1]) || (y > c0[1] && y > c1[1])) continue;
      if (std::fabs(c1[1] - c0[1]) < 1e-6f) {
        lo = std::min({lo, c0[0], c1[0]});
        hi = std::max({hi, c0[0], c1[0]});
      } else {
        const float x = c0[0] + (y - c0[1]) * (c1[0] - c0[0]) / (c1[1] - c0[1]);
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
    }
  }
  if (!(lo <= hi)) {
    u1 = u0;  // the row misses it
    return;
  }
  u0 = std::max(u0, static_cast<int>(std::floor(lo)) - 1);
  u1 = std::min(u1, static_cast<int>(std::ceil(hi)) + 2);
}

void Renderer::draw(const Primitive& p, const Eigen::Vector3f& light, const Target& t) const noexcept {
  const Rect r = bounds(p);
  const int v0 = r.v0, v1 = r.v1;
  const float ambient = world_.ambient;
  for (int v = v0; v < v1; ++v) {
    const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(width_);
    int u0 = r.u0, u1 = r.u1;
    row_span(p, v, u0, u1);
    for (int u = u0; u < u1; ++u) {
      const Eigen::Vector3f d(ray_x_[u], ray_y_[v], 1.0f);
      Eigen::Vector3f n = Eigen::Vector3f::UnitZ();
      float z = kInf;
      switch (p.shape) {
        case Shape::sphere: z = hit_sphere(p.centre, p.radius, d, n); break;
        case Shape::box: z = hit_box(p.centre, p.rotation, p.half, d, n); break;
        case Shape::cylinder:
          z = hit_cylinder(p.centre, p.rotation.col(2), p.radius, p.half_height, d, n);
          break;
        case Shape::plane: z = hit_plane(p.centre, p.normal, d, n); break;
      }
      const std::size_t i = row + static_cast<std::size_t>(u);
      if (!(z < t.depth[i])) continue;
      t.depth[i] = z;
      const float lambert = std::max(0.0f, -n.dot(light));
      const float shade = ambient + (1.0f - ambient) * lambert;
      t.bgr[3 * i] = static_cast<std::uint8_t>(std::min(255.0f, p.colour[2] * shade * 255.0f));
      t.bgr[3 * i + 1] = static_cast<std::uint8_t>(std::min(255.0f, p.colour[1] * shade * 255.0f));
      t.bgr[3 * i + 2] = static_cast<std::uint8_t>(std::min(255.0f, p.colour[0] * shade * 255.0f));
      if (t.points != nullptr) {
        t.points[3 * i] = d.x() * z;
        t.points[3 * i + 1] = d.y() * z;
        t.points[3 * i + 2] = z;
      }
    }
  }
}

void Renderer::render(const SceneState& s, StereoFrame& frame) noexcept {
  const Eigen::Isometry3d left = left_camera_in_root(model_, s.pan, s.tilt);
  Eigen::Isometry3d right = left;
  right.translate(Eigen::Vector3d(model_.baseline, 0, 0));
  const Eigen::Isometry3d from_root[2] = {left.inverse(), right.inverse()};
  const std::size_t n = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  std::uint8_t* out_bgr[2] = {frame.left.data.data(), frame.right.data.data()};
  auto* points = reinterpret_cast<float*>(frame.points.data.data());

  if (!cache_valid_ || s.pan != cache_pan_ || s.tilt != cache_tilt_) {
    for (int c = 0; c < 2; ++c) {
      const Target t{cache_bgr_[c].data(), cache_depth_[c].data(),
                     c == 0 ? cache_points_.data() : nullptr};
      clear(t);
      prims_.clear();
      add_world(from_root[c], prims_);
      const Eigen::Vector3f light = f(from_root[c].linear() * world_.light_direction);
      for (const Primitive& p : prims_) draw(p, light, t);
    }
    cache_valid_ = true;
    cache_pan_ = s.pan;
    cache_tilt_ = s.tilt;
  }
  // Stereo depth noise along each ray: sigma_z = z^2 sigma_d / (f b), so a
  // point's scale is 1 + z sigma_d / (f b) n with n a unit normal deviate.
  const float k = static_cast<float>(options_.disparity_noise_px /
                                     (model_.intrinsics.fx * model_.baseline));
  const std::size_t mask = noise_.size() - 1;
  const std::size_t offset = static_cast<std::size_t>(s.sequence * 2654435761u);
  auto noisy = [&](const float* in, float* out, std::size_t i) {
    const float z = in[2];
    const float scale = z == z ? 1.0f + k * z * noise_[(i * 40503u + offset) & mask] : 1.0f;
    out[0] = in[0] * scale;
    out[1] = in[1] * scale;
    out[2] = in[2] * scale;
  };
  for (int c = 0; c < 2; ++c) {
    std::memcpy(out_bgr[c], cache_bgr_[c].data(), n * 3);
    if (c == 0) {
      // The world's points, copied and made noisy in one pass.
      const float* src = cache_points_.data();
      if (k > 0) {
        for (std::size_t i = 0; i < n; ++i) noisy(src + 3 * i, points + 3 * i, i);
      } else {
        std::memcpy(points, src, n * 3 * sizeof(float));
      }
    }
    prims_.clear();
    add_arm(s, from_root[c], prims_);
    // The z buffer needs the world's depth only where the arm may be drawn.
    for (const Primitive& p : prims_) {
      const Rect r = bounds(p);
      for (int v = r.v0; v < r.v1; ++v) {
        const std::size_t row = static_cast<std::size_t>(v) * static_cast<std::size_t>(width_);
        std::memcpy(depth_[c].data() + row + r.u0, cache_depth_[c].data() + row + r.u0,
                    static_cast<std::size_t>(r.u1 - r.u0) * sizeof(float));
      }
    }
    const Target t{out_bgr[c], depth_[c].data(), c == 0 ? points : nullptr};
    const Eigen::Vector3f light = f(from_root[c].linear() * world_.light_direction);
    for (const Primitive& p : prims_) draw(p, light, t);
    if (c == 0 && k > 0) {
      // Noise on the arm's own points: where the arm is nearer than the world.
      for (const Primitive& p : prims_) {
        const Rect r = bounds(p);
        for (int v = r.v0; v < r.v1; ++v) {
          for (int u = r.u0; u < r.u1; ++u) {
            const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(width_) +
                                  static_cast<std::size_t>(u);
            if (depth_[0][i] < cache_depth_[0][i] && depth_[0][i] == points[3 * i + 2]) {
              noisy(points + 3 * i, points + 3 * i, i);
            }
          }
        }
      }
    }
  }
  frame.sequence = s.sequence;
  frame.stamp_ns = s.stamp_ns;
  // The frame carries what the head's encoders said, never the truth.
  frame.head_pan = s.measured_pan;
  frame.head_tilt = s.measured_tilt;
  frame.has_points = true;
}

}  // namespace handeye::sim
