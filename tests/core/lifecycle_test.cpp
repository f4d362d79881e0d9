#include "lifecycle.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <thread>

namespace handeye {
namespace {

struct Calls {
  std::atomic<int> configure{0}, activate{0}, deactivate{0}, cleanup{0};
};

class Fake final : public Hardware {
 public:
  explicit Fake(Calls& c) : calls_(c) {}
  Result on_configure(Params& p) override {
    ++calls_.configure;
    if (sleep_ms > 0) std::this_thread::sleep_for(std::chrono::milliseconds(sleep_ms));
    if (throws) throw std::runtime_error("boom");
    if (fail_configure) return Result::failure("bad port");
    return p.finish();
  }
  Result on_activate() override {
    ++calls_.activate;
    return fail_activate ? Result::failure("device busy") : Result::success();
  }
  Result on_deactivate() override {
    ++calls_.deactivate;
    return Result::success();
  }
  Result on_cleanup() override {
    ++calls_.cleanup;
    return Result::success();
  }
  std::span<const JointInfo> joints() const noexcept override { return {}; }
  ReturnType read(const CycleContext&, std::span<JointState>) noexcept override {
    return ReturnType::ok;
  }
  ReturnType write(const CycleContext&, std::span<const double>) noexcept override {
    return ReturnType::ok;
  }
  int sleep_ms = 0;
  bool throws = false, fail_configure = false, fail_activate = false;

 private:
  Calls& calls_;
};

struct Rig {
  Calls calls;
  Fake* fake = nullptr;
  std::unique_ptr<ManagedComponent> mc;
  explicit Rig(std::chrono::milliseconds timeout = std::chrono::milliseconds(2000)) {
    auto f = std::make_shared<Fake>(calls);
    fake = f.get();
    ComponentSpec spec;
    spec.name = "arm";
    mc = std::make_unique<ManagedComponent>(spec, f, timeout);
  }
};

TEST(Lifecycle, FullCycleOfTransitions) {
  Rig r;
  EXPECT_EQ(r.mc->state(), LifecycleState::unconfigured);
  ASSERT_TRUE(r.mc->configure().ok());
  EXPECT_EQ(r.mc->state(), LifecycleState::inactive);
  ASSERT_TRUE(r.mc->activate().ok());
  EXPECT_EQ(r.mc->state(), LifecycleState::active);
  ASSERT_TRUE(r.mc->deactivate().ok());
  EXPECT_EQ(r.mc->state(), LifecycleState::inactive);
  ASSERT_TRUE(r.mc->cleanup().ok());
  EXPECT_EQ(r.mc->state(), LifecycleState::unconfigured);
  r.mc->shutdown();
  EXPECT_EQ(r.mc->state(), LifecycleState::finalized);
  EXPECT_EQ(r.calls.configure, 1);
  EXPECT_EQ(r.calls.activate, 1);
  EXPECT_EQ(r.calls.deactivate, 1);
  EXPECT_EQ(r.calls.cleanup, 1);
}

TEST(Lifecycle, WrongTransitionsAreRefusedWithoutCallingThePlugin) {
  Rig r;
  Result a = r.mc->activate();
  ASSERT_FALSE(a.ok());
  EXPECT_EQ(a.message(), "component 'arm': cannot activate while unconfigured");
  EXPECT_FALSE(r.mc->deactivate().ok());
  EXPECT_FALSE(r.mc->cleanup().ok());
  EXPECT_FALSE(r.mc->recover().ok());
  EXPECT_EQ(r.calls.activate, 0);
  ASSERT_TRUE(r.mc->configure().ok());
  EXPECT_FALSE(r.mc->configure().ok());
  EXPECT_EQ(r.calls.configure, 1);
}

TEST(Lifecycle, FailedCallbacksLeaveTheStateAndSayWhy) {
  Rig r;
  r.fake->fail_configure = true;
  Result c = r.mc->configure();
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.message(), "component 'arm': on_configure: bad port");
  EXPECT_EQ(r.mc->state(), LifecycleState::unconfigured);
  r.fake->fail_configure = false;
  ASSERT_TRUE(r.mc->configure().ok());
  r.fake->fail_activate = true;
  EXPECT_FALSE(r.mc->activate().ok());
  EXPECT_EQ(r.mc->state(), LifecycleState::inactive);
  r.fake->fail_activate = false;
  EXPECT_TRUE(r.mc->activate().ok());
}

TEST(Lifecycle, ThrowingCallbackIsAFailureNotACrash) {
  Rig r;
  r.fake->throws = true;
  Result c = r.mc->configure();
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.message(), "component 'arm': on_configure: on_configure threw: boom");
}

TEST(Lifecycle, TimeoutPutsComponentInErrorAndKeepsItAlive) {
  Rig r(std::chrono::milliseconds(50));
  r.fake->sleep_ms = 400;
  Result c = r.mc->configure();
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.message(), "component 'arm': on_configure did not return within 50 ms");
  EXPECT_EQ(r.mc->state(), LifecycleState::error);
  Result rec = r.mc->recover();
  EXPECT_FALSE(rec.ok()) << "a hung component cannot be recovered in place";
  EXPECT_NE(rec.message().find("reload the plugin"), std::string::npos);
  r.mc.reset();  // destroying the manager must not destroy the component under its callback
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(r.calls.configure, 1);
}

TEST(Lifecycle, ErrorRecoveryWithoutRestart) {
  Rig r;
  ASSERT_TRUE(r.mc->configure().ok());
  ASSERT_TRUE(r.mc->activate().ok());
  r.mc->fail("an RT call returned error");
  EXPECT_EQ(r.mc->state(), LifecycleState::error);
  EXPECT_EQ(r.calls.deactivate, 1) << "fail() deactivates first";
  EXPECT_EQ(r.mc->last_error(), "an RT call returned error");
  ASSERT_TRUE(r.mc->recover().ok());
  EXPECT_EQ(r.mc->state(), LifecycleState::unconfigured);
  EXPECT_EQ(r.calls.cleanup, 1);
  ASSERT_TRUE(r.mc->configure().ok());
  ASSERT_TRUE(r.mc->activate().ok());
  EXPECT_EQ(r.calls.activate, 2);
}

TEST(Lifecycle, ShutdownFromActiveDeactivatesAndCleansUp) {
  Rig r;
  ASSERT_TRUE(r.mc->configure().ok());
  ASSERT_TRUE(r.mc->activate().ok());
  r.mc->shutdown();
  EXPECT_EQ(r.mc->state(), LifecycleState::finalized);
  EXPECT_EQ(r.calls.deactivate, 1);
  EXPECT_EQ(r.calls.cleanup, 1);
  r.mc->shutdown();
  EXPECT_EQ(r.calls.cleanup, 1) << "shutdown is idempotent";
}

TEST(Lifecycle, ReplaceOnlyWhenUnconfigured) {
  Calls other;  // outlives the rig, whose shutdown cleans the replacement up
  Rig r;
  ASSERT_TRUE(r.mc->configure().ok());
  EXPECT_FALSE(r.mc->replace(std::make_shared<Fake>(other)).ok());
  ASSERT_TRUE(r.mc->cleanup().ok());
  ASSERT_TRUE(r.mc->replace(std::make_shared<Fake>(other)).ok());
  ASSERT_TRUE(r.mc->configure().ok());
  EXPECT_EQ(other.configure, 1);
}

}  // namespace
}  // namespace handeye
