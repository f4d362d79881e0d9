// What the hand-eye behaviours (babble, reach, gaze, explore, grasp,
// stop_to_fixate) share: their phases' names, the arm and head joints found
// by their roles, minimum-jerk motion in joint space, the gaze's fixation of
// a point, the networks' gaze-space coordinates, and a small random
// generator. Header-only and RT-safe
// (fixed-size, no allocation) except where marked.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "handeye/arm_model.hpp"
#include "handeye/behaviour.hpp"
#include "handeye/component.hpp"
#include "handeye/devices.hpp"
#include "handeye/learner.hpp"
#include "handeye/percepts.hpp"
#include "handeye/stereo_geometry.hpp"

namespace handeye::coordination {

/// A behaviour's phase by name, from its table of names in the enum's
/// order (the status's phase: a static string).
template <typename Phase, std::size_t N>
constexpr const char* phase_name(Phase p, const std::array<const char*, N>& names) noexcept {
  const auto i = static_cast<std::size_t>(p);
  return i < N ? names[i] : "?";
}

inline constexpr int kArm = 3;  ///< paper A's arm: J1-J3

/// Minimum-jerk motion (Flash & Hogan 1985) of up to 8 joints from one
/// position to another in `duration` seconds: x = x0 + D (10 s^3 - 15 s^4 +
/// 6 s^5), s = t / T.
class MinJerk {
 public:
  static constexpr int kMax = 8;
  void start(const double* from, const double* to, int n, double duration) noexcept {
    n_ = n < kMax ? n : kMax;
    for (int i = 0; i < n_; ++i) {
      // The analyzer loses track of the callers' arrays, each filled for
      // all n joints before the call; it reports them as uninitialised.
      from_[static_cast<std::size_t>(i)] = from[i];  // NOLINT(clang-analyzer-core.uninitialized.Assign)
      to_[static_cast<std::size_t>(i)] = to[i];      // NOLINT(clang-analyzer-core.uninitialized.Assign)
    }
    duration_ = duration > 1e-3 ? duration : 1e-3;
    t_ = 0;
    active_ = true;
  }
  /// Advances by dt and writes the positions; true when it has arrived.
  bool step(double dt, double* out) noexcept {
    t_ += dt;
    const double s = t_ >= duration_ ? 1.0 : t_ / duration_;
    const double shape = s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
    for (int i = 0; i < n_; ++i) {
      const auto k = static_cast<std::size_t>(i);
      out[i] = from_[k] + (to_[k] - from_[k]) * shape;
    }
    if (s >= 1.0) active_ = false;
    return s >= 1.0;
  }
  bool active() const noexcept { return active_; }
  void stop() noexcept { active_ = false; }
  double progress() const noexcept { return t_ >= duration_ ? 1.0 : t_ / duration_; }
  const double* goal() const noexcept { return to_.data(); }

 private:
  std::array<double, kMax> from_{}, to_{};
  double duration_ = 1, t_ = 0;
  int n_ = 0;
  bool active_ = false;
};

/// The joints a hand-eye behaviour moves, found by role (lifecycle).
struct ArmHead {
  std::array<std::size_t, kArm> arm{};
  std::size_t pan = 0, tilt = 0;
  std::array<double, kArm> arm_min{}, arm_max{};
  std::array<std::array<char, 33>, kArm> arm_name{};  ///< for what a behaviour says
  double pan_min = 0, pan_max = 0, tilt_min = 0, tilt_max = 0;

  Result bind(const JointLayout& layout) {
    int n = 0;
    bool has_pan = false, has_tilt = false;
    for (std::size_t i = 0; i < layout.size(); ++i) {
      const JointInfo& j = layout.joints()[i];
      if (j.role == JointRole::arm && n < kArm) {
        arm[static_cast<std::size_t>(n)] = i;
        arm_min[static_cast<std::size_t>(n)] = j.min_position;
        arm_max[static_cast<std::size_t>(n)] = j.max_position;
        auto& name = arm_name[static_cast<std::size_t>(n)];
        const std::size_t len = std::min(j.name.size(), name.size() - 1);
        std::copy_n(j.name.data(), len, name.data());
        name[len] = '\0';
        ++n;
      } else if (j.role == JointRole::head_pan && !has_pan) {
        pan = i;
        pan_min = j.min_position;
        pan_max = j.max_position;
        has_pan = true;
      } else if (j.role == JointRole::head_tilt && !has_tilt) {
        tilt = i;
        tilt_min = j.min_position;
        tilt_max = j.max_position;
        has_tilt = true;
      }
    }
    if (n != kArm)
      return Result::failure("needs " + std::to_string(kArm) + " arm joints, the hardware has " +
                             std::to_string(n));
    if (!has_pan || !has_tilt) return Result::failure("needs a pan/tilt head");
    return Result::success();
  }

  /// RT: the measured arm joints.
  void arm_now(std::span<const JointState> state, double* q) const noexcept {
    for (int i = 0; i < kArm; ++i) q[i] = state[arm[static_cast<std::size_t>(i)]].position;
  }
  /// RT: writes the arm joints' targets.
  void set_arm(std::span<double> target, const double* q) const noexcept {
    for (int i = 0; i < kArm; ++i) target[arm[static_cast<std::size_t>(i)]] = q[i];
  }
  /// RT: clamps arm joints to their limits.
  void clamp_arm(double* q) const noexcept {
    for (int i = 0; i < kArm; ++i) {
      const auto k = static_cast<std::size_t>(i);
      q[i] = std::clamp(q[i], arm_min[k], arm_max[k]);
    }
  }
  /// RT: whether (pan, tilt) is within the head's limits.
  bool head_reaches(double to_pan, double to_tilt) const noexcept {
    return to_pan >= pan_min && to_pan <= pan_max && to_tilt >= tilt_min && to_tilt <= tilt_max;
  }
  /// RT: starts a minimum-jerk head move from the measured head to (pan,
  /// tilt), clamped to the head's limits.
  void move_head(MinJerk& motion, std::span<const JointState> state, double to_pan,
                 double to_tilt, double duration) const noexcept {
    const double from[2] = {state[pan].position, state[tilt].position};
    const double to[2] = {std::clamp(to_pan, pan_min, pan_max),
                          std::clamp(to_tilt, tilt_min, tilt_max)};
    motion.start(from, to, 2, duration);
  }
  /// RT: steps a head move and writes the head's targets; true on arrival.
  bool step_head(MinJerk& motion, double dt, std::span<double> target) const noexcept {
    double h[2] = {0, 0};
    const bool arrived = motion.step(dt, h);
    target[pan] = h[0];
    target[tilt] = h[1];
    return arrived;
  }
};

/// Lifecycle: the index of the network `name` that parameter `key` names,
/// or an error saying so.
inline Result network_of(const BehaviourHost& host, const char* key, const std::string& name,
                         int& index) {
  index = host.find_network(name);
  if (index < 0) return Result::failure(std::string(key) + ": no network named '" + name + "'");
  return Result::success();
}

/// Lifecycle: a copy of the host's stereo head model, or an error when it
/// has no camera.
inline Result stereo_model_of(const BehaviourHost& host, StereoModel& model) {
  if (host.stereo_model() == nullptr) return Result::failure("needs a stereo camera");
  model = *host.stereo_model();
  return Result::success();
}

/// xorshift64*: the same numbers on every platform, RT-safe.
class Rng {
 public:
  explicit Rng(std::uint64_t seed = 1) noexcept : s_(seed != 0 ? seed : 0x9E3779B97F4A7C15ull) {}
  double uniform(double lo, double hi) noexcept {
    s_ ^= s_ >> 12;
    s_ ^= s_ << 25;
    s_ ^= s_ >> 27;
    const std::uint64_t r = s_ * 0x2545F4914F6CDD1Dull;
    return lo + (hi - lo) * static_cast<double>(r >> 11) * 0x1.0p-53;
  }

 private:
  std::uint64_t s_;
};

/// Gaze space, the forward network's (paper A: the salience's 3-D position
/// as the eye gives it): the left camera's optical frame at the current
/// head.
inline Eigen::Vector3d to_gaze(const StereoModel& m, double pan, double tilt,
                               const Eigen::Vector3d& root) noexcept {
  return left_camera_in_root(m, pan, tilt).inverse() * root;
}
inline Eigen::Vector3d to_root(const StereoModel& m, double pan, double tilt,
                               const Eigen::Vector3d& gaze) noexcept {
  return left_camera_in_root(m, pan, tilt) * gaze;
}

/// Visual space, the reverse network's: the left camera's optical frame
/// with the head at home (pan = tilt = 0). The hand's place in it depends
/// on the arm alone, so the network learns it from the arm's joints and
/// knows it from any head: fixated samples, whose head is a function of the
/// arm, would teach a network that also took the head only what the head
/// does along that one path. `gaze_to_visual` carries a point the eye sees
/// with the head at (pan, tilt) into it.
inline Eigen::Isometry3d visual_in_gaze(const StereoModel& m, double pan, double tilt) noexcept {
  return left_camera_in_root(m, pan, tilt).inverse() * left_camera_in_root(m, 0, 0);
}
inline Eigen::Vector3d gaze_to_visual(const StereoModel& m, double pan, double tilt,
                                      const Eigen::Vector3d& gaze) noexcept {
  return visual_in_gaze(m, pan, tilt).inverse() * gaze;
}

/// The reverse network's inputs and outputs: the arm's joints, the hand's
/// 3-D position in visual space.
inline constexpr int kReverseInputs = kArm;
inline constexpr int kReverseOutputs = 3;

/// Lifecycle: the index of the reverse network `name` (parameter "reverse"),
/// or an error when there is none or the configuration gives it another
/// shape.
inline Result reverse_network_of(const BehaviourHost& host, const std::string& name,
                                 int& index) {
  if (Result r = network_of(host, "reverse", name, index); !r) return r;
  int in = 0, out = 0;
  if (host.network_shape(index, in, out) && (in != kReverseInputs || out != kReverseOutputs)) {
    return Result::failure("reverse: network '" + name + "' has " + std::to_string(in) +
                           " inputs and " + std::to_string(out) +
                           " outputs; the reverse network takes the arm's joints [j1, j2, j3] "
                           "and gives the hand in visual space [x, y, z] (the head is not an "
                           "input: visual space is the eye's frame with the head at home)");
  }
  return Result::success();
}

/// The reverse network's prediction of where the hand is, in gaze space at
/// the head (pan, tilt), for these arm joints. jacobian: d gaze / d arm,
/// 3 x 3 column-major (9 values); conf: the network's three confidence
/// bounds (m, along visual space's axes). False without a model.
inline bool predict_hand(const LearnedMap* reverse, const StereoModel& m, const double* arm,
                         double pan, double tilt, Eigen::Vector3d& gaze,
                         double* jacobian = nullptr, double* conf = nullptr) noexcept {
  if (reverse == nullptr || reverse->inputs() != kReverseInputs ||
      reverse->outputs() != kReverseOutputs)
    return false;
  double y[3] = {0, 0, 0};
  double dv[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
  const bool covered = reverse->predict(arm, y, conf, jacobian != nullptr ? dv : nullptr);
  const Eigen::Isometry3d v = visual_in_gaze(m, pan, tilt);
  gaze = v * Eigen::Vector3d(y[0], y[1], y[2]);
  if (jacobian != nullptr) {
    Eigen::Map<Eigen::Matrix3d> out(jacobian);
    out = v.linear() * Eigen::Map<const Eigen::Matrix3d>(dv);
  }
  return covered && gaze.allFinite();
}

/// The forward network's arm joints for a target (gaze space) and head;
/// false without a model or outside what it knows.
inline bool predict_arm(const LearnedMap* forward, const Eigen::Vector3d& gaze, double pan,
                        double tilt, double* arm) noexcept {
  if (forward == nullptr || forward->inputs() != 5 || forward->outputs() != kArm) return false;
  const double x[5] = {gaze.x(), gaze.y(), gaze.z(), pan, tilt};
  const bool covered = forward->predict(x, arm, nullptr, nullptr);
  return covered && std::isfinite(arm[0]) && std::isfinite(arm[1]) && std::isfinite(arm[2]);
}

/// The percept that is the hand: the one nearest to where the reverse
/// network puts it (`predicted`, gaze space). A percept with a 3-D position
/// is compared in 3-D (within radius_m); one without, in the image (within
/// radius_px, taken to metres at the predicted depth). In 3-D an object the
/// hand is above or beside is told apart from the hand even where the two
/// are near in the image. -1 when none is near enough.
inline int find_hand(const PerceptSet& p, const StereoModel& m, const Eigen::Vector3d& predicted,
                     double radius_px, double radius_m) noexcept {
  double u = 0, v = 0;
  if (!project(m.intrinsics, predicted, u, v)) return -1;
  const double metres_per_px = predicted.z() / m.intrinsics.fx;
  int best = -1;
  double best_d = 1e300;
  for (int i = 0; i < p.count && i < PerceptSet::kMax; ++i) {
    const Percept& q = p.items[static_cast<std::size_t>(i)];
    double d = 0;
    if (q.has_position) {
      d = (Eigen::Vector3d(q.position[0], q.position[1], q.position[2]) - predicted).norm();
      if (d > radius_m) continue;
    } else {
      const double px = std::hypot(q.u - u, q.v - v);
      if (px > radius_px) continue;
      d = px * metres_per_px;
    }
    if (d < best_d) {
      best_d = d;
      best = i;
    }
  }
  return best;
}

/// An event about a goal, for its ticket: text "<goal>: <why>", and the
/// position when given (RT-safe).
inline Event goal_event(EventKind kind, const GoalTicket& ticket, GoalKind goal, const char* why,
                        const double* position = nullptr) noexcept {
  Event e;
  e.kind = kind;
  e.ticket = ticket;
  e.set_text(goal_name(goal));
  e.add_text(": ");
  e.add_text(why);
  if (position != nullptr) {
    for (int i = 0; i < 3; ++i) e.position[i] = position[i];
  }
  return e;
}

/// Copies a literal into an event's text and emits it.
inline void emit(BehaviourHost& host, EventKind kind, const GoalTicket& ticket,
                 const char* text, double value = 0, const double* position = nullptr) noexcept {
  Event e;
  e.kind = kind;
  e.ticket = ticket;
  e.value = value;
  e.set_text(text);
  if (position != nullptr) {
    for (int i = 0; i < 3; ++i) e.position[i] = position[i];
  }
  (void)host.emit(e);
}

/// Writes a number into a small buffer (RT-safe: no locale, no allocation).
inline void append_number(Event& e, double v, int decimals) noexcept {
  char buf[32];
  int n = 0;
  if (!std::isfinite(v)) {
    e.add_text("nan");
    return;
  }
  if (v < 0) {
    buf[n++] = '-';
    v = -v;
  }
  double scale = 1;
  for (int i = 0; i < decimals; ++i) scale *= 10;
  const auto fixed = static_cast<std::uint64_t>(std::llround(v * scale));
  const std::uint64_t whole = fixed / static_cast<std::uint64_t>(scale);
  std::uint64_t frac = fixed % static_cast<std::uint64_t>(scale);
  char digits[24];
  int d = 0;
  std::uint64_t w = whole;
  do {
    digits[d++] = static_cast<char>('0' + w % 10);
    w /= 10;
  } while (w != 0 && d < 20);
  while (d > 0) buf[n++] = digits[--d];
  if (decimals > 0) {
    buf[n++] = '.';
    for (int i = decimals - 1; i >= 0; --i) {
      buf[n + i] = static_cast<char>('0' + frac % 10);
      frac /= 10;
    }
    n += decimals;
  }
  buf[n] = '\0';
  e.add_text(buf);
}

/// RT: appends `text`, then the count `n`.
inline void add_count(Event& e, const char* text, std::uint32_t n) noexcept {
  e.add_text(text);
  append_number(e, static_cast<double>(n), 0);
}

/// The robot's description of its arm from `arm.{shoulder_height,
/// upper_arm, forearm, link_radius, hand_radius}` (m; paper A's arm where
/// not given), as reach and stop_to_fixate take it.
inline ArmModel arm_of(Params& p) {
  ArmModel m;
  m.shoulder.z() = p.number("arm.shoulder_height", m.shoulder.z(), -10, 10);
  m.upper_arm = p.number("arm.upper_arm", m.upper_arm, 0.001, 10);
  m.forearm = p.number("arm.forearm", m.forearm, 0.001, 10);
  m.link_radius = p.number("arm.link_radius", m.link_radius, 0, 1);
  m.hand_radius = p.number("arm.hand_radius", m.hand_radius, 0, 1);
  return m;
}

}  // namespace handeye::coordination
