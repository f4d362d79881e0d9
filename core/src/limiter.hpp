// The safety limiter: the last word on every joint command, every cycle.
//
// A pure function of its arguments (no state of its own), so that it can be
// tested by itself and reasoned about as the one place that keeps a command
// inside the joint's limits. RT-safe: no allocation, lock or syscall.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

namespace handeye {

/// How many joint commands the limiter changed, by reason.
struct LimitCounts {
  std::uint64_t position = 0;  ///< targets outside [min, max]
  std::uint64_t velocity = 0;  ///< steps larger than max_velocity * dt
  LimitCounts& operator+=(const LimitCounts& o) noexcept {
    position += o.position;
    velocity += o.velocity;
    return *this;
  }
};

/// Moves each `command[j]` (rad; the last cycle's command on entry) toward
/// `target[j]`: the target is clamped to [min[j], max[j]], then the step to
/// at most max_velocity[j] * dt_s. A NaN target holds the last command.
/// All spans have the same size. A command that starts outside its limits
/// (a joint seeded where it stood) comes back inside at the velocity limit.
inline LimitCounts limit(std::span<const double> target, std::span<const double> min,
                         std::span<const double> max, std::span<const double> max_velocity,
                         double dt_s, std::span<double> command) noexcept {
  LimitCounts counts;
  for (std::size_t j = 0; j < command.size(); ++j) {
    double t = target[j];
    if (t != t) t = command[j];  // NaN from a behaviour: hold
    const double clamped = std::clamp(t, min[j], max[j]);
    if (clamped != t) ++counts.position;
    const double step = max_velocity[j] * dt_s;
    const double limited = std::clamp(clamped, command[j] - step, command[j] + step);
    if (limited != clamped) ++counts.velocity;
    command[j] = limited;
  }
  return counts;
}

}  // namespace handeye
