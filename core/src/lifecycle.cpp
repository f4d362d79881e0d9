#include "lifecycle.hpp"

#include <condition_variable>
#include <mutex>
#include <thread>

#include "log.hpp"

namespace handeye {

const char* to_string(LifecycleState s) noexcept {
  switch (s) {
    case LifecycleState::unconfigured: return "unconfigured";
    case LifecycleState::inactive: return "inactive";
    case LifecycleState::active: return "active";
    case LifecycleState::finalized: return "finalized";
    case LifecycleState::error: return "error";
  }
  return "unknown";
}

ManagedComponent::ManagedComponent(ComponentSpec spec, ComponentPtr component,
                                   std::chrono::milliseconds timeout)
    : spec_(std::move(spec)), component_(std::move(component)), timeout_(timeout) {}

ManagedComponent::~ManagedComponent() { shutdown(); }

std::vector<std::string> dependencies_of(const ComponentSpec& spec,
                                         const std::vector<std::string>& hardware) {
  if (spec.depends_on_given || spec.kind != PluginKind::behaviour) return spec.depends_on;
  return hardware;
}

Result ManagedComponent::wrong_state(const char* transition) const {
  return Result::failure("component '" + spec_.name + "': cannot " + transition + " while " +
                         to_string(state()));
}

Result ManagedComponent::run_bounded(const char* callback,
                                     std::function<Result(Component&)> fn) {
  if (hung_ || !component_) {
    return Result::failure("component '" + spec_.name + "': " + callback +
                           " not run: an earlier callback never returned");
  }
  struct Shared {
    std::mutex m;
    std::condition_variable cv;
    bool done = false;
    Result result;
  };
  auto shared = std::make_shared<Shared>();
  // The worker holds its own reference to the component (and so to its
  // plugin), so a callback that never returns never runs on a destroyed one.
  std::thread([shared, component = component_, fn = std::move(fn), callback,
               name = spec_.name]() mutable {
    Result r;
    try {
      r = fn(*component);
    } catch (const std::exception& e) {
      r = Result::failure(std::string(callback) + " threw: " + e.what());
    } catch (...) {
      r = Result::failure(std::string(callback) + " threw");
    }
    // Let go of the component before reporting: once the manager hears back,
    // it may drop its own reference and expect the plugin to be unloaded
    // (a reload opens the file anew).
    component.reset();
    std::lock_guard<std::mutex> lock(shared->m);
    shared->result = std::move(r);
    shared->done = true;
    shared->cv.notify_all();
  }).detach();

  std::unique_lock<std::mutex> lock(shared->m);
  if (!shared->cv.wait_for(lock, timeout_, [&] { return shared->done; })) {
    hung_ = true;
    return Result::failure("component '" + spec_.name + "': " + callback + " did not return within " +
                           std::to_string(timeout_.count()) + " ms");
  }
  if (!shared->result.ok()) {
    return Result::failure("component '" + spec_.name + "': " + callback + ": " +
                           shared->result.message());
  }
  return Result::success();
}

Result ManagedComponent::configure() {
  if (state() != LifecycleState::unconfigured) return wrong_state("configure");
  Params params = spec_.params;  // a fresh copy: unknown-key tracking starts anew
  const JointLayout* layout = layout_;
  BehaviourHost* host = host_;
  Result r = run_bounded("on_configure", [params, layout, host](Component& c) mutable {
    Result rc = c.on_configure(params);
    if (!rc) return rc;
    if (Behaviour* b = c.as_behaviour()) {
      if (layout == nullptr) return Result::failure("no joint layout to bind to");
      Result rb = b->bind(*layout);
      if (!rb) {
        (void)c.on_cleanup();
        return Result::failure("bind: " + rb.message());
      }
      if (host != nullptr) {
        Result ra = b->attach(*host);
        if (!ra) {
          (void)c.on_cleanup();
          return ra;
        }
      }
    }
    return rc;
  });
  if (!r) {
    last_error_ = r.message();
    if (hung_) state_.store(LifecycleState::error);
    return r;
  }
  state_.store(LifecycleState::inactive, std::memory_order_release);
  return r;
}

Result ManagedComponent::activate() {
  if (state() != LifecycleState::inactive) return wrong_state("activate");
  Result r = run_bounded("on_activate", [](Component& c) { return c.on_activate(); });
  if (!r) {
    last_error_ = r.message();
    if (hung_) state_.store(LifecycleState::error);
    return r;
  }
  state_.store(LifecycleState::active, std::memory_order_release);
  return r;
}

Result ManagedComponent::deactivate() {
  if (state() != LifecycleState::active) return wrong_state("deactivate");
  Result r = run_bounded("on_deactivate", [](Component& c) { return c.on_deactivate(); });
  if (!r) {
    last_error_ = r.message();
    state_.store(LifecycleState::error);
    return r;
  }
  state_.store(LifecycleState::inactive, std::memory_order_release);
  return r;
}

Result ManagedComponent::cleanup() {
  if (state() != LifecycleState::inactive) return wrong_state("clean up");
  Result r = run_bounded("on_cleanup", [](Component& c) { return c.on_cleanup(); });
  if (!r) {
    last_error_ = r.message();
    state_.store(LifecycleState::error);
    return r;
  }
  state_.store(LifecycleState::unconfigured, std::memory_order_release);
  return r;
}

Result ManagedComponent::recover() {
  if (state() != LifecycleState::error) return wrong_state("recover");
  if (hung_) {
    return Result::failure("component '" + spec_.name +
                           "': cannot recover: a callback never returned; reload the plugin");
  }
  Result r = run_bounded("on_cleanup", [](Component& c) { return c.on_cleanup(); });
  if (!r) {
    last_error_ = r.message();
    return r;
  }
  state_.store(LifecycleState::unconfigured, std::memory_order_release);
  return r;
}

void ManagedComponent::fail(const std::string& why) {
  last_error_ = why;
  const LifecycleState s = state();
  if (s == LifecycleState::active && !hung_) {
    Result r = run_bounded("on_deactivate", [](Component& c) { return c.on_deactivate(); });
    if (!r) last_error_ += "; " + r.message();
  }
  if (s != LifecycleState::finalized) state_.store(LifecycleState::error);
}

Result ManagedComponent::replace(ComponentPtr component) {
  if (state() != LifecycleState::unconfigured && !(state() == LifecycleState::error && hung_)) {
    return wrong_state("be replaced");
  }
  component_ = std::move(component);
  hung_ = false;
  last_error_.clear();
  state_.store(LifecycleState::unconfigured, std::memory_order_release);
  return Result::success();
}

void ManagedComponent::shutdown() {
  if (state() == LifecycleState::finalized) return;
  if (!hung_) {
    if (state() == LifecycleState::active) {
      Result r = deactivate();
      if (!r) log::warning(r.message());
    }
    if (state() == LifecycleState::inactive) {
      Result r = cleanup();
      if (!r) log::warning(r.message());
    }
    if (state() == LifecycleState::error) {
      Result r = run_bounded("on_cleanup", [](Component& c) { return c.on_cleanup(); });
      if (!r) log::warning(r.message());
    }
  }
  state_.store(LifecycleState::finalized, std::memory_order_release);
}

}  // namespace handeye
