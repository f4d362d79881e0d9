// mock_hardware: joints whose measured position follows the commanded one,
// for running and testing the whole host without a robot.
//
// params:
//   joints:            [names]
//   min_position:      [rad]    one per joint
//   max_position:      [rad]    one per joint
//   max_velocity:      [rad/s]  one per joint
//   initial_position:  [rad]    one per joint (default: 0 clamped to limits)
//   fault_after_reads: N        read() reports error on its N-th call after
//                               activation (fault injection); -1 never
#include <algorithm>
#include <cstdint>
#include <string>
#include <vector>

#include "handeye/plugin.hpp"

namespace {

class MockHardware final : public handeye::Hardware {
 public:
  handeye::Result on_configure(handeye::Params& p) override {
    const auto names = p.strings("joints", {});
    const auto mins = p.numbers("min_position", {});
    const auto maxs = p.numbers("max_position", {});
    const auto vels = p.numbers("max_velocity", {}, 0.0);
    auto initial = p.numbers("initial_position", {});
    fault_after_reads_ = p.integer("fault_after_reads", -1, -1);
    if (names.empty()) p.fail("joints", "at least one joint is needed");
    const std::size_t n = names.size();
    if (mins.size() != n) p.fail("min_position", "needs one value per joint (" + std::to_string(n) + ")");
    if (maxs.size() != n) p.fail("max_position", "needs one value per joint (" + std::to_string(n) + ")");
    if (vels.size() != n) p.fail("max_velocity", "needs one value per joint (" + std::to_string(n) + ")");
    if (!initial.empty() && initial.size() != n) {
      p.fail("initial_position", "needs one value per joint (" + std::to_string(n) + ")");
    }
    if (handeye::Result r = p.finish(); !r) return r;
    joints_.clear();
    for (std::size_t i = 0; i < n; ++i) {
      if (!(maxs[i] >= mins[i])) {
        return handeye::Result::failure("joint " + names[i] + ": max_position below min_position");
      }
      if (!(vels[i] > 0)) {
        return handeye::Result::failure("joint " + names[i] + ": max_velocity must be > 0");
      }
      joints_.push_back({names[i], mins[i], maxs[i], vels[i]});
    }
    if (initial.empty()) initial.assign(n, 0.0);
    position_.resize(n);
    previous_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      position_[i] = std::clamp(initial[i], mins[i], maxs[i]);
    }
    previous_ = position_;
    return handeye::Result::success();
  }

  handeye::Result on_activate() override {
    reads_ = 0;
    return handeye::Result::success();
  }

  std::span<const handeye::JointInfo> joints() const noexcept override { return joints_; }

  handeye::ReturnType read(const handeye::CycleContext& ctx,
                           std::span<handeye::JointState> state) noexcept override {
    ++reads_;
    if (fault_after_reads_ >= 0 && reads_ == fault_after_reads_) {
      return handeye::ReturnType::error;
    }
    const double dt = static_cast<double>(ctx.period_ns) * 1e-9;
    for (std::size_t i = 0; i < state.size() && i < position_.size(); ++i) {
      state[i].position = position_[i];
      state[i].velocity = dt > 0 ? (position_[i] - previous_[i]) / dt : 0.0;
      previous_[i] = position_[i];
    }
    return handeye::ReturnType::ok;
  }

  handeye::ReturnType write(const handeye::CycleContext&,
                            std::span<const double> target) noexcept override {
    for (std::size_t i = 0; i < target.size() && i < position_.size(); ++i) {
      position_[i] = std::clamp(target[i], joints_[i].min_position, joints_[i].max_position);
    }
    return handeye::ReturnType::ok;
  }

 private:
  std::vector<handeye::JointInfo> joints_;
  std::vector<double> position_, previous_;
  std::int64_t fault_after_reads_ = -1;
  std::int64_t reads_ = 0;
};

}  // namespace

HANDEYE_PLUGIN(hardware, MockHardware, "mock_hardware", "0.1.0")
