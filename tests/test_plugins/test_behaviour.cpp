// A behaviour that misbehaves on request, to test that the host isolates it.
//
// params:
//   fail_configure: bool        on_configure fails
//   throw_configure: bool       on_configure throws
//   configure_sleep_s: s        on_configure sleeps this long first
//   fail_after_updates: N       update() returns error on its N-th call
//   stall_after_updates: N      update() sleeps stall_s on its N-th call
//   stall_s: s
//   allocate: bool              update() allocates (the allocation guard's
//                               positive control)
#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <thread>

#include "handeye/plugin.hpp"

namespace {

class TestBehaviour final : public handeye::Behaviour {
 public:
  handeye::Result on_configure(handeye::Params& p) override {
    const bool fail = p.boolean("fail_configure", false);
    const bool throws = p.boolean("throw_configure", false);
    const double sleep_s = p.number("configure_sleep_s", 0.0, 0.0, 3600.0);
    fail_after_ = p.integer("fail_after_updates", -1, -1);
    stall_after_ = p.integer("stall_after_updates", -1, -1);
    stall_s_ = p.number("stall_s", 0.0, 0.0, 3600.0);
    allocate_ = p.boolean("allocate", false);
    if (handeye::Result r = p.finish(); !r) return r;
    if (sleep_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(sleep_s));
    if (throws) throw std::runtime_error("configure exploded");
    if (fail) return handeye::Result::failure("asked to fail");
    return handeye::Result::success();
  }
  handeye::Result on_activate() override {
    updates_ = 0;
    return handeye::Result::success();
  }
  handeye::Result bind(const handeye::JointLayout&) override { return handeye::Result::success(); }
  void reseed(std::span<const handeye::JointState>) noexcept override {}
  handeye::ReturnType update(const handeye::CycleContext&, std::span<const handeye::JointState>,
                             std::span<double>) noexcept override {
    ++updates_;
    if (allocate_) {
      auto p = std::make_unique<volatile int>(1);
      sink_ = sink_ + *p;
    }
    if (updates_ == stall_after_) {
      std::this_thread::sleep_for(std::chrono::duration<double>(stall_s_));
    }
    if (updates_ == fail_after_) return handeye::ReturnType::error;
    return handeye::ReturnType::ok;
  }

 private:
  std::int64_t fail_after_ = -1, stall_after_ = -1, updates_ = 0;
  double stall_s_ = 0;
  bool allocate_ = false;
  volatile int sink_ = 0;
};

}  // namespace

HANDEYE_PLUGIN(behaviour, TestBehaviour, "test_behaviour", "0.1.0")
