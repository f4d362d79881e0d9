// The lifecycle of one component: unconfigured -> inactive -> active ->
// finalized, plus error.
//
//   configure:  unconfigured -> inactive   (failure: stays unconfigured)
//   activate:   inactive -> active         (failure: stays inactive)
//   deactivate: active -> inactive
//   cleanup:    inactive -> unconfigured
//   recover:    error -> unconfigured      (runs on_cleanup)
//   shutdown:   any -> finalized           (deactivates and cleans up first)
//   fail:       active or inactive -> error (after an RT failure, or a
//               callback that timed out or threw)
//
// Each callback runs on a worker thread under a timeout, never on the RT
// thread. A callback that does not return in time leaves the component in
// error; the component and its plugin are then kept alive for as long as that
// callback runs (they are never destroyed under it).
//
// Thread contract: one manager thread drives a ManagedComponent; state() may
// be read from any thread.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "handeye/component.hpp"
#include "handeye/plugin.hpp"
#include "plugin_loader.hpp"

namespace handeye {

enum class LifecycleState : int { unconfigured, inactive, active, finalized, error };
const char* to_string(LifecycleState s) noexcept;

/// A component's entry in the configuration.
struct ComponentSpec {
  std::string name;    ///< instance name, unique in the daemon
  std::string plugin;  ///< plugin name: <plugin>.so on the search path
  PluginKind kind = PluginKind::hardware;
  bool required = true;
  std::uint32_t every = 1;              ///< behaviours: run every N base periods
  std::vector<std::string> depends_on;  ///< names of components it needs active
  bool depends_on_given = false;        ///< false: the kind's default applies
  Params params;
  std::string where;  ///< "file:line" of the entry
  /// Learners: the network it learns (names of its inputs and outputs) and
  /// its model file, relative to the daemon's state_dir.
  std::vector<std::string> inputs, outputs;
  std::string model;
  /// Learners: each sample is learned as it comes (and stored); false:
  /// only stored, for offline training to learn (paper A's protocol).
  bool online = true;
  /// Learners, online: updates on earlier online samples after each new one
  /// (experience replay, TrainerOptions::replay); 0: none.
  std::uint32_t replay = 0;
};

/// The names of the components `spec` depends on: its depends_on, or, for a
/// behaviour without one, every hardware component (`hardware`, in
/// configuration order). The one place this rule lives: the daemon's
/// activation order and the RT path's fault cascade both take it from here.
std::vector<std::string> dependencies_of(const ComponentSpec& spec,
                                         const std::vector<std::string>& hardware);

class ManagedComponent {
 public:
  ManagedComponent(ComponentSpec spec, ComponentPtr component,
                   std::chrono::milliseconds timeout);
  ~ManagedComponent();
  ManagedComponent(const ManagedComponent&) = delete;
  ManagedComponent& operator=(const ManagedComponent&) = delete;

  const std::string& name() const noexcept { return spec_.name; }
  const ComponentSpec& spec() const noexcept { return spec_; }
  LifecycleState state() const noexcept { return state_.load(std::memory_order_acquire); }
  const std::string& last_error() const noexcept { return last_error_; }
  Component* component() const noexcept { return component_.get(); }
  /// The plugin the component was created from.
  const PluginInfo& plugin() const noexcept { return plugin_; }
  void set_plugin(PluginInfo info) { plugin_ = std::move(info); }

  /// Behaviours bind to this layout as part of configure.
  void set_layout(const JointLayout* layout) noexcept { layout_ = layout; }
  /// Behaviours attach to this host after binding (null: they are not
  /// attached, for tests that run a behaviour without one).
  void set_host(BehaviourHost* host) noexcept { host_ = host; }

  Result configure();
  Result activate();
  Result deactivate();
  Result cleanup();
  Result recover();
  void shutdown();
  /// Enters error after the component was stopped by the RT side (its
  /// on_deactivate is run first, as for any deactivation).
  void fail(const std::string& why);
  /// Makes the next replace()/configure use another plugin with these
  /// parameters (switching a network's learner). Taken by the next
  /// replace(), which refuses a component that is not unconfigured.
  void set_plugin_spec(std::string plugin, Params params) {
    spec_.plugin = std::move(plugin);
    spec_.params = std::move(params);
  }
  /// Swaps in a new instance (plugin reload). @pre state is unconfigured.
  Result replace(ComponentPtr component);

 private:
  Result run_bounded(const char* callback, std::function<Result(Component&)> fn);
  Result wrong_state(const char* transition) const;

  ComponentSpec spec_;
  ComponentPtr component_;
  PluginInfo plugin_;
  std::chrono::milliseconds timeout_;
  const JointLayout* layout_ = nullptr;
  BehaviourHost* host_ = nullptr;
  std::atomic<LifecycleState> state_{LifecycleState::unconfigured};
  std::string last_error_;
  bool hung_ = false;
};

}  // namespace handeye
