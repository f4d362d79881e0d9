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
//   throw_in, fail_in, hang_in: [callbacks]   on_activate, on_deactivate or
//                               on_cleanup (names: activate, deactivate,
//                               cleanup) throws, fails or sleeps hang_s
//   hang_s: s                   (default 3600: longer than any timeout)
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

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
    throw_in_ = p.strings("throw_in", {});
    fail_in_ = p.strings("fail_in", {});
    hang_in_ = p.strings("hang_in", {});
    hang_s_ = p.number("hang_s", 3600.0, 0.0, 86400.0);
    if (handeye::Result r = p.finish(); !r) return r;
    if (sleep_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(sleep_s));
    if (throws) throw std::runtime_error("configure exploded");
    if (fail) return handeye::Result::failure("asked to fail");
    return handeye::Result::success();
  }
  handeye::Result on_activate() override {
    updates_ = 0;
    return misbehave("activate");
  }
  handeye::Result on_deactivate() override { return misbehave("deactivate"); }
  handeye::Result on_cleanup() override { return misbehave("cleanup"); }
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
  static bool has(const std::vector<std::string>& list, const char* name) {
    return std::find(list.begin(), list.end(), name) != list.end();
  }
  handeye::Result misbehave(const char* callback) {
    if (has(hang_in_, callback)) std::this_thread::sleep_for(std::chrono::duration<double>(hang_s_));
    if (has(throw_in_, callback)) throw std::runtime_error(std::string(callback) + " exploded");
    if (has(fail_in_, callback)) return handeye::Result::failure(std::string("asked to fail in ") + callback);
    return handeye::Result::success();
  }

  std::vector<std::string> throw_in_, fail_in_, hang_in_;
  double hang_s_ = 3600;
  std::int64_t fail_after_ = -1, stall_after_ = -1, updates_ = 0;
  double stall_s_ = 0;
  bool allocate_ = false;
  volatile int sink_ = 0;
};

}  // namespace

HANDEYE_PLUGIN(behaviour, TestBehaviour, "test_behaviour", "0.1.0")
