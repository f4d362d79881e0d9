// The host: loads the configured plugins, drives their lifecycles, builds the
// control loop on the executive and recovers components at run time.
//
// Thread contract: one manager thread (the daemon's main thread) calls every
// method but three, which the DDS bridge's threads call too: loop() (the
// pointer is set in start() and reset in stop(), both while the bridge is
// stopped), images() (an ImageExchange: its own lock) and take_notices()
// (the bridge thread, the one consumer of the manager's notices queue). The
// executive's RT thread runs the control loop.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "demand.hpp"
#include "config.hpp"
#include "control_loop.hpp"
#include "executive.hpp"
#include "lifecycle.hpp"
#include "plugin_loader.hpp"
#include "trainer.hpp"
#include "vision_runner.hpp"

namespace handeye {

class Daemon {
 public:
  Daemon(DaemonConfig config, std::vector<std::string> plugin_path);
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  /// Loads, configures and activates every component and starts the RT
  /// thread. A failure of a required component fails start (after undoing
  /// what was done); any other failure is logged and the daemon carries on.
  Result start();
  /// Manager duties: turns faults the RT side reported into lifecycle
  /// transitions. Call regularly (the main loop does, every few ms).
  void poll();
  /// error -> cleanup -> configure -> activate, then reactivates components
  /// that were deactivated because this one failed.
  Result recover(const std::string& name);
  /// Recovers every component in the error state (SIGHUP).
  void recover_all();
  /// Unloads and reloads the component's plugin from disk, and brings the
  /// new instance up in the old one's place. Its joints must not change.
  Result reload(const std::string& name);
  /// Switches network `name` to learner plugin `plugin` with that plugin's
  /// default parameters: the component is reloaded onto it and its network
  /// starts empty (a model file of the old plugin is left alone and not
  /// written over); `train` learns the stored samples again. On failure the
  /// old plugin is brought back.
  Result set_learner(const std::string& name, const std::string& plugin);
  /// Deactivates, stops the RT thread, cleans up, finalizes. Idempotent.
  void stop();
  /// Called on the RT thread before its first cycle and after its last
  /// (instrumentation and tests). Demands that it is called before start().
  void set_rt_thread_hooks(std::function<void()> on_start, std::function<void()> on_stop) {
    HANDEYE_DEMAND(!executive_->running(), "the RT thread's hooks are set before start()");
    executive_->set_thread_hooks(std::move(on_start), std::move(on_stop));
  }

  const Executive& executive() const noexcept { return *executive_; }
  ControlLoop* loop() noexcept { return loop_.get(); }
  /// The camera topic's images (the first eye draws them while wanted).
  ImageExchange& images() noexcept { return images_; }
  ManagedComponent* component(const std::string& name) noexcept;
  /// The trainer of the network learner `name` learns while it is active,
  /// else null.
  Trainer* trainer(const std::string& name) noexcept;
  /// Saves the model of learner `name` to its file in state_dir (or to
  /// `file`, a file name in state_dir), atomically; while it learns, on its
  /// trainer's thread. A model that has learned nothing is not written.
  Result save_model(const std::string& name, const std::string& file = {});
  /// Starts an offline training run of network `name` on its stored
  /// samples (on its trainer thread; finished_training() tells the end).
  Result train(const std::string& name, const TrainingJob& job);
  struct TrainingOutcome {
    std::string network, message;
    bool ok = false;
  };
  /// The runs that have finished since the last call.
  std::vector<TrainingOutcome> finished_training();
  /// Replaces network `name`'s model by the one in `file`, a file name in
  /// state_dir (empty: its own model file; never a path). On failure it
  /// keeps its model and the error names the file.
  Result load_model(const std::string& name, const std::string& file);

  // The networks' commands, on one network (`name`) or, with `name` empty,
  // on every one; what was done, or an error with each network's reason.
  Expected<std::string> save_networks(const std::string& name, const std::string& file);
  Expected<std::string> load_networks(const std::string& name, const std::string& file);
  /// Starts training runs: the networks that started; `refused` says why
  /// others did not. An error when none started.
  Expected<std::vector<std::string>> train_networks(const std::string& name,
                                                    const TrainingJob& job, std::string& refused);
  /// Ends the training runs going on of network `name` (empty: every
  /// network; they finish as failed, "cancelled"): the networks whose run
  /// was cancelled, or an error when no network has that name.
  Expected<std::vector<std::string>> cancel_training(const std::string& name);
  /// The names of the networks (learner components), in configuration order.
  std::vector<std::string> network_names() const;
  /// The vision thread of vision component `name` while it is active, else
  /// null: its newest percepts and counters.
  VisionRunner* vision(const std::string& name) noexcept;
  /// One "name kind plugin version state" line per component, in
  /// configuration order (the latched DDS status).
  std::string components_summary() const;
  /// A component of `spec`'s plugin, found on `search_path`, whose descriptor
  /// has the configured name and kind (errors name the entry's file:line).
  struct Created {
    ComponentPtr component;
    PluginInfo info;
  };
  static Expected<Created> create_component(const ComponentSpec& spec,
                                            const std::vector<std::string>& search_path);
  /// One line of executive statistics for the log.
  std::string stats_line() const;
  /// Manager thread: recovers hardware in error whose driver asks for it
  /// (reconnect_after_s), with back-off; call after poll().
  void retry_reconnects();
  /// What the daemon itself has to say (a driver's fault, a reconnection)
  /// since the last call, for the events topic; one consumer thread (the
  /// DDS bridge's). Past 256 untaken, new notices are dropped (counted in
  /// the log).
  std::vector<Event> take_notices();

 private:
  /// Creates state_dir, checks it can be written (when there are networks)
  /// and removes what an interrupted save left there.
  Result prepare_state_dir() const;
  Result load(const ComponentSpec& spec);
  Result bring_up(ManagedComponent& mc);
  Result take_down(ManagedComponent& mc);
  bool dependencies_active(const ManagedComponent& mc, std::string& why) const;
  std::vector<std::string> hardware_names() const;
  /// What the daemon runs beside a component, by its kind: after configure
  /// (prepare), after activate (start), before deactivate (stop). Null where
  /// a kind needs nothing (hardware and behaviours live in the RT path).
  struct KindHooks {
    Result (Daemon::*prepare)(ManagedComponent&);
    void (Daemon::*start)(ManagedComponent&);
    void (Daemon::*stop)(const std::string&);
  };
  static const KindHooks& hooks(PluginKind kind);
  /// The kind's prepare after a configure; cleans up when it fails.
  Result prepare(ManagedComponent& mc);
  /// The hardware whose camera an eye sees through: of those it depends on,
  /// or (no depends_on, or `eye` null: the behaviours' stereo model) the
  /// first configured hardware with a stereo camera. Null if none.
  ManagedComponent* camera_hardware(const ManagedComponent* eye) const;
  // Networks: after a learner's configure, an empty model of the network's
  // shape, or the one in its file; while it is active, its trainer.
  struct Network {
    std::string name;
    std::string path;      // the model file
    bool may_save = true;  // false when the file on disk could not be read
    std::unique_ptr<Trainer> trainer;
  };
  Network* network(const std::string& name) noexcept;
  /// `name` alone, or with `name` empty every network.
  std::vector<std::string> networks_named(const std::string& name) const;
  /// `file` (a file name) in state_dir, or `own` when it is empty.
  Expected<std::string> state_file(const std::string& own, const std::string& file) const;
  Result prepare_network(ManagedComponent& mc);
  void start_network(ManagedComponent& mc);
  void stop_network(const std::string& name);
  // Eyes: a vision component bound to a hardware component's camera; while
  // it is active, its vision thread.
  ImageExchange images_;
  struct Eye {
    std::string name;
    StereoCamera* camera = nullptr;
    std::unique_ptr<VisionRunner> runner;
  };
  Eye* eye(const std::string& name) noexcept;
  Result prepare_eye(ManagedComponent& mc);
  void start_eye(ManagedComponent& mc);
  void stop_eye(const std::string& name);
  /// A hardware component with a camera failed: the eyes seeing through it
  /// stop and say they are blind (log, event), and the behaviours' eye's
  /// blindness reaches the control loop.
  void blind(const std::string& hardware, const StereoCamera* camera, const std::string& why);
  void rebind_eyes();
  /// `<eye>.saccades` in state_dir: the eye's learned saccade map.
  std::string saccade_file(const std::string& eye) const;
  /// After bind_camera: the learned map in the eye's file, when there is
  /// one that can be read and fits the camera (else the innate map, logged).
  void use_learned_saccades(ManagedComponent& mc);
  /// A map a behaviour learned: kept in the behaviours' eye's file and
  /// handed to that eye.
  void store_learned_saccades();
  /// Tells the behaviours' host the stereo head's model (the first camera).
  void bind_stereo_model();
  std::chrono::milliseconds timeout() const;

  DaemonConfig config_;
  std::vector<std::string> plugin_path_;
  std::unique_ptr<Clock> clock_;
  std::unique_ptr<Executive> executive_;
  std::vector<std::unique_ptr<ManagedComponent>> components_;  // configuration order
  std::unique_ptr<ControlLoop> loop_;
  std::vector<std::string> deactivated_by_dependency_;
  void notice(EventKind kind, const std::string& source, const std::string& text);
  SpscQueue<Event, 256> notices_;  // manager -> the bridge thread
  struct Reconnect {
    std::chrono::steady_clock::time_point next;
    double delay_s = 0;
  };
  std::map<std::string, Reconnect> reconnects_;
  std::vector<Network> networks_;
  std::vector<Eye> eyes_;
  bool started_ = false;
};

}  // namespace handeye
