#include "daemon.hpp"

#include <algorithm>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "command_router.hpp"
#include "handeye/files.hpp"
#include "log.hpp"
#include "rt_setup.hpp"
#include "saccade_file.hpp"

namespace handeye {

namespace {

/// "[a, b] -> [c]": a map's inputs and outputs, for messages.
std::string shape_text(const std::vector<std::string>& inputs,
                       const std::vector<std::string>& outputs) {
  auto list = [](const std::vector<std::string>& names) {
    std::string out = "[";
    for (std::size_t i = 0; i < names.size(); ++i) out += (i > 0 ? ", " : "") + names[i];
    return out + "]";
  };
  return list(inputs) + " -> " + list(outputs);
}

/// Why a loaded model does not fit its network: both shapes.
std::string shape_mismatch(const MapShape& model, const std::vector<std::string>& inputs,
                           const std::vector<std::string>& outputs) {
  return "the model's inputs and outputs, " + shape_text(model.inputs, model.outputs) +
         ", are not the network's, " + shape_text(inputs, outputs);
}

}  // namespace

Daemon::Daemon(DaemonConfig config, std::vector<std::string> plugin_path)
    : config_(std::move(config)), plugin_path_(std::move(plugin_path)) {
  if (config_.time_scale == 1.0) {
    clock_ = std::make_unique<MonotonicClock>();
  } else {
    clock_ = std::make_unique<ScaledClock>(config_.time_scale);
  }
  executive_ = std::make_unique<Executive>(config_.period_ns, *clock_);
}

Daemon::~Daemon() {
  stop();
}

std::chrono::milliseconds Daemon::timeout() const {
  return std::chrono::milliseconds(std::llround(config_.transition_timeout_s * 1000.0));
}

ManagedComponent* Daemon::component(const std::string& name) noexcept {
  for (auto& c : components_) {
    if (c->name() == name) return c.get();
  }
  return nullptr;
}

Expected<Daemon::Created> Daemon::create_component(const ComponentSpec& spec,
                                                   const std::vector<std::string>& search_path) {
  const std::string who = spec.where + ": component '" + spec.name + "': ";
  auto file = find_plugin_file(spec.plugin, search_path);
  if (!file) return Error{who + file.error()};
  auto lib = PluginLibrary::open(file.value());
  if (!lib) return Error{who + lib.error()};
  const PluginInfo& info = lib.value()->info();
  if (info.name != spec.plugin) {
    return Error{who + "plugin " + info.path + " declares name '" + info.name + "', expected '" +
                 spec.plugin + "'"};
  }
  if (info.kind != spec.kind) {
    return Error{who + "plugin " + info.path + " is a " + to_string(info.kind) +
                 " plugin, configured as " + to_string(spec.kind)};
  }
  auto component = lib.value()->create();
  if (!component) return Error{who + component.error()};
  return Created{std::move(component.value()), info};
}

Result Daemon::load(const ComponentSpec& spec) {
  auto created = create_component(spec, plugin_path_);
  if (!created) return Result::failure(created.error());
  const PluginInfo info = created.value().info;
  components_.push_back(
      std::make_unique<ManagedComponent>(spec, std::move(created.value().component), timeout()));
  components_.back()->set_plugin(info);
  log::info("loaded ", spec.name, ": ", to_string(info.kind), " plugin ", info.name, " ",
            info.version, " from ", info.path);
  return Result::success();
}

std::vector<std::string> Daemon::hardware_names() const {
  std::vector<std::string> out;
  for (const auto& c : components_) {
    if (c->spec().kind == PluginKind::hardware) out.push_back(c->name());
  }
  return out;
}

// What the daemon runs beside a component of each kind. Hardware and
// behaviours live in the RT path's slots alone; an eye has a vision thread
// bound to a camera, a network a trainer and a model file.
const Daemon::KindHooks& Daemon::hooks(PluginKind kind) {
  static const KindHooks none{nullptr, nullptr, nullptr};
  static const KindHooks vision{&Daemon::prepare_eye, &Daemon::start_eye, &Daemon::stop_eye};
  static const KindHooks learner{&Daemon::prepare_network, &Daemon::start_network,
                                 &Daemon::stop_network};
  switch (kind) {
    case PluginKind::vision: return vision;
    case PluginKind::learner: return learner;
    case PluginKind::hardware:
    case PluginKind::behaviour: break;
  }
  return none;
}

Result Daemon::prepare(ManagedComponent& mc) {
  const KindHooks& h = hooks(mc.spec().kind);
  if (h.prepare == nullptr) return Result::success();
  Result r = (this->*h.prepare)(mc);
  if (!r) (void)mc.cleanup();
  return r;
}

bool Daemon::dependencies_active(const ManagedComponent& mc, std::string& why) const {
  for (const std::string& n : dependencies_of(mc.spec(), hardware_names())) {
    const ManagedComponent* d = nullptr;
    for (const auto& c : components_) {
      if (c->name() == n) d = c.get();
    }
    if (d == nullptr) {
      why = "depends on '" + n + "', which is not loaded";
      return false;
    }
    if (d->state() != LifecycleState::active) {
      why = "depends on '" + n + "', which is " + to_string(d->state());
      return false;
    }
  }
  return true;
}

Daemon::Network* Daemon::network(const std::string& name) noexcept {
  for (Network& n : networks_) {
    if (n.name == name) return &n;
  }
  return nullptr;
}

Trainer* Daemon::trainer(const std::string& name) noexcept {
  Network* n = network(name);
  return n != nullptr ? n->trainer.get() : nullptr;
}

Result Daemon::prepare_network(ManagedComponent& mc) {
  Learner* l = mc.component() != nullptr ? mc.component()->as_learner() : nullptr;
  if (l == nullptr) return Result::failure("component '" + mc.name() + "': not a learner");
  const ComponentSpec& spec = mc.spec();
  if (network(mc.name()) == nullptr)
    networks_.push_back({mc.name(), config_.state_dir + "/" + spec.model, true, nullptr});
  Network& n = *network(mc.name());
  const MapShape shape{spec.inputs, spec.outputs};
  if (Result r = l->reset(shape, nullptr); !r) {
    return Result::failure(spec.where + ": component '" + mc.name() + "': " + r.message());
  }
  std::error_code ec;
  if (!std::filesystem::exists(n.path, ec)) {
    log::info(mc.name(), ": no model in ", n.path, " yet: starting from an empty one");
    return Result::success();
  }
  // A file that cannot be read stays as it is: the network starts empty and
  // the file is not written over.
  if (Result r = l->load(n.path); !r) {
    n.may_save = false;
    (void)l->reset(shape, nullptr);
    log::error(mc.name(), ": ", r.message(),
               "; starting from an empty model and leaving the file alone");
    return Result::success();
  }
  const MapShape loaded = l->shape();
  if (loaded.inputs != shape.inputs || loaded.outputs != shape.outputs) {
    n.may_save = false;
    (void)l->reset(shape, nullptr);
    log::error(mc.name(), ": ", n.path, ": ", shape_mismatch(loaded, shape.inputs, shape.outputs),
               " (", spec.where, "); starting from an empty model and leaving the file alone");
    return Result::success();
  }
  n.may_save = true;
  const LearnerStats st = l->stats();
  log::info(mc.name(), ": model loaded from ", n.path, " (", st.samples, " samples)");
  return Result::success();
}

void Daemon::start_network(ManagedComponent& mc) {
  Network* n = network(mc.name());
  Learner* l = mc.component() != nullptr ? mc.component()->as_learner() : nullptr;
  if (n == nullptr || l == nullptr || n->trainer) return;
  TrainerOptions options;
  options.sample_file = config_.state_dir + "/" + n->name + ".samples";
  options.curve_file = config_.state_dir + "/" + n->name + ".curve.csv";
  options.online = mc.spec().online;
  options.replay = mc.spec().replay;
  n->trainer = std::make_unique<Trainer>(*l, options);
  if (const std::string note = n->trainer->storage_note(); !note.empty()) {
    log::warning(mc.name(), ": ", note);
  }
  n->trainer->start();
  if (loop_) loop_->set_network(n->name, n->trainer.get());
}

void Daemon::stop_network(const std::string& name) {
  Network* n = network(name);
  if (n == nullptr || !n->trainer) return;
  if (loop_) {
    loop_->set_network(name, nullptr);
    (void)loop_->quiesce(*executive_, timeout());
  }
  n->trainer->stop();
  // Snapshots hold the plugin's code: they go before the learner can.
  n->trainer.reset();
  if (Result r = save_model(name); !r) log::error(r.message());
}

Result Daemon::train(const std::string& name, const TrainingJob& job) {
  Network* n = network(name);
  if (n == nullptr) return Result::failure("no network named '" + name + "'");
  if (!n->trainer) return Result::failure(name + ": its learner is not active");
  if (!n->trainer->train(job)) return Result::failure(name + ": a training run is going on");
  return Result::success();
}

Result Daemon::load_model(const std::string& name, const std::string& file) {
  Network* n = network(name);
  ManagedComponent* mc = component(name);
  if (n == nullptr || mc == nullptr) return Result::failure("no network named '" + name + "'");
  Learner* l = mc->component() != nullptr ? mc->component()->as_learner() : nullptr;
  if (l == nullptr) return Result::failure(name + ": not loaded");
  auto where = state_file(n->path, file);
  if (!where) return Result::failure(name + ": " + where.error());
  const std::string& path = where.value();
  const bool was_running = static_cast<bool>(n->trainer);
  if (was_running) {
    loop_->set_network(name, nullptr);
    (void)loop_->quiesce(*executive_, timeout());
    n->trainer->stop();
    n->trainer.reset();
  }
  // On failure the learner keeps its model (Learner::load's contract).
  Result r = l->load(path);
  if (r) {
    const MapShape loaded = l->shape();
    if (loaded.inputs != mc->spec().inputs || loaded.outputs != mc->spec().outputs) {
      r = Result::failure(path + ": " +
                          shape_mismatch(loaded, mc->spec().inputs, mc->spec().outputs));
      (void)l->reset(MapShape{mc->spec().inputs, mc->spec().outputs}, nullptr);
    } else {
      n->may_save = true;
    }
  }
  if (was_running && mc->state() == LifecycleState::active) start_network(*mc);
  return r;
}

std::vector<Daemon::TrainingOutcome> Daemon::finished_training() {
  std::vector<TrainingOutcome> out;
  for (Network& n : networks_) {
    TrainingOutcome o;
    if (n.trainer && n.trainer->training_finished(o.message, o.ok)) {
      o.network = n.name;
      out.push_back(std::move(o));
    }
  }
  return out;
}

std::vector<std::string> Daemon::network_names() const {
  std::vector<std::string> out;
  for (const Network& n : networks_) out.push_back(n.name);
  return out;
}

Result Daemon::save_model(const std::string& name, const std::string& file) {
  Network* n = network(name);
  ManagedComponent* mc = component(name);
  Learner* l =
      mc != nullptr && mc->component() != nullptr ? mc->component()->as_learner() : nullptr;
  if (n == nullptr || l == nullptr) return Result::failure("no network named '" + name + "'");
  auto where = state_file(n->path, file);
  if (!where) return Result::failure(name + ": " + where.error());
  const std::string& path = where.value();
  if (!n->may_save && path == n->path) {
    return Result::failure(name + ": not saving over " + n->path + ", which could not be loaded");
  }
  std::error_code ec;
  std::filesystem::create_directories(config_.state_dir, ec);
  // While the network learns, its learner belongs to the trainer thread:
  // the save is a job there (Trainer::save). Otherwise the learner is ours.
  bool saved = false;
  const Result r = n->trainer ? n->trainer->save(path, timeout(), &saved)
                              : Trainer::save_learner(*l, path, saved);
  if (!r) return Result::failure(name + ": " + r.message());
  if (saved) log::info(name, ": model saved to ", path);
  return Result::success();
}

Expected<std::string> Daemon::state_file(const std::string& own, const std::string& file) const {
  if (file.empty()) return own;
  if (!is_state_file_name(file)) {
    return Error{"'" + file + "' is not a file name in the state directory (never a path)"};
  }
  return config_.state_dir + "/" + file;
}

namespace {

// "a; b; " for the reasons of several networks, from their results.
struct Outcomes {
  std::string done, failed;
  void add(const std::string& network, const Result& r) {
    (r ? done : failed) += (r ? network : r.message()) + "; ";
  }
};

}  // namespace

std::vector<std::string> Daemon::networks_named(const std::string& name) const {
  if (!name.empty()) return {name};
  return network_names();
}

Expected<std::string> Daemon::save_networks(const std::string& name, const std::string& file) {
  const std::vector<std::string> names = networks_named(name);
  if (names.empty()) return std::string("no networks to save");
  Outcomes o;
  for (const std::string& n : names) o.add(n, save_model(n, file));
  if (!o.failed.empty()) return Error{o.failed};
  return o.done;
}

Expected<std::string> Daemon::load_networks(const std::string& name, const std::string& file) {
  const std::vector<std::string> names = networks_named(name);
  if (names.empty()) return Error{"no networks"};
  Outcomes o;
  for (const std::string& n : names) o.add(n, load_model(n, file));
  if (!o.failed.empty()) return Error{o.failed};
  return o.done;
}

Expected<std::vector<std::string>> Daemon::train_networks(const std::string& name,
                                                          const TrainingJob& job,
                                                          std::string& refused) {
  std::vector<std::string> started;
  for (const std::string& n : networks_named(name)) {
    if (Result r = train(n, job); r) {
      started.push_back(n);
    } else {
      refused += r.message() + "; ";
    }
  }
  if (started.empty()) return Error{refused.empty() ? std::string("no networks") : refused};
  return started;
}

Expected<std::vector<std::string>> Daemon::cancel_training(const std::string& name) {
  std::vector<std::string> cancelled;
  for (const std::string& n : networks_named(name)) {
    Network* net = network(n);
    if (net == nullptr) {
      std::string known;
      for (const std::string& k : network_names()) known += (known.empty() ? "" : ", ") + k;
      return Error{"no network named '" + n + "' (" +
                   (known.empty() ? std::string("this daemon has none") : "the networks: " + known) + ")"};
    }
    if (net->trainer && net->trainer->cancel_training()) cancelled.push_back(n);
  }
  return cancelled;
}

Daemon::Eye* Daemon::eye(const std::string& name) noexcept {
  for (Eye& e : eyes_) {
    if (e.name == name) return &e;
  }
  return nullptr;
}

VisionRunner* Daemon::vision(const std::string& name) noexcept {
  Eye* e = eye(name);
  return e != nullptr ? e->runner.get() : nullptr;
}

ManagedComponent* Daemon::camera_hardware(const ManagedComponent* eye) const {
  for (const auto& c : components_) {
    if (c->spec().kind != PluginKind::hardware || c->component() == nullptr) continue;
    if (c->state() != LifecycleState::inactive && c->state() != LifecycleState::active) continue;
    if (eye != nullptr && eye->spec().depends_on_given) {
      const auto& deps = eye->spec().depends_on;
      if (std::find(deps.begin(), deps.end(), c->name()) == deps.end()) continue;
    }
    if (Hardware* h = c->component()->as_hardware(); h != nullptr && h->stereo_camera() != nullptr) {
      return c.get();
    }
  }
  return nullptr;
}

Result Daemon::prepare_eye(ManagedComponent& mc) {
  Vision* v = mc.component() != nullptr ? mc.component()->as_vision() : nullptr;
  if (v == nullptr) return Result::failure("component '" + mc.name() + "': not a vision component");
  ManagedComponent* source = camera_hardware(&mc);
  StereoCamera* camera = source != nullptr ? source->component()->as_hardware()->stereo_camera() : nullptr;
  const std::string from = source != nullptr ? source->name() : "";
  if (camera == nullptr) {
    return Result::failure(mc.spec().where + ": component '" + mc.name() + "': no hardware component" +
                           (mc.spec().depends_on_given ? " it depends on" : "") + " has a stereo camera");
  }
  if (Result r = v->bind_camera(camera->stereo_model()); !r) {
    return Result::failure(mc.spec().where + ": component '" + mc.name() + "': " + r.message());
  }
  if (eye(mc.name()) == nullptr) eyes_.push_back({mc.name(), nullptr, nullptr});
  eye(mc.name())->camera = camera;
  log::info(mc.name(), ": sees through ", from, "'s camera");
  use_learned_saccades(mc);
  return Result::success();
}

std::string Daemon::saccade_file(const std::string& eye) const {
  return config_.state_dir.empty() ? std::string() : config_.state_dir + "/" + eye + ".saccades";
}

void Daemon::use_learned_saccades(ManagedComponent& mc) {
  const std::string path = saccade_file(mc.name());
  std::error_code ec;
  if (path.empty() || !std::filesystem::exists(path, ec)) return;
  SaccadeMap map;
  if (Result r = read_saccade_map(path, map); !r) {
    log::error(mc.name(), ": ", r.message(), "; it uses its innate saccade map");
    return;
  }
  if (Result r = mc.component()->as_vision()->use_saccade_map(map); !r) {
    log::warning(mc.name(), ": the learned saccade map in ", path, " is not used: ", r.message());
    return;
  }
  log::info(mc.name(), ": uses the learned saccade map in ", path, " (", map.views, " views, rms ",
            map.rms_px, " px)");
}

void Daemon::store_learned_saccades() {
  SaccadeMap map;
  if (!loop_ || !loop_->learned_saccades().try_read(map)) return;
  // The behaviours see the first eye that runs; the map is theirs.
  if (eyes_.empty() || !eyes_.front().runner) {
    log::warning("a learned saccade map has no eye to go to; not kept");
    return;
  }
  const std::string name = eyes_.front().name;
  const std::string path = saccade_file(name);
  std::error_code ec;
  if (!path.empty()) std::filesystem::create_directories(config_.state_dir, ec);
  if (Result r = path.empty() ? Result::failure("no state_dir")
                              : write_file_atomically(path, format_saccade_map(map));
      !r) {
    log::error(name, ": the learned saccade map could not be kept: ", r.message());
    notice(EventKind::fault, name, "the learned saccade map could not be kept: " + r.message());
  } else {
    log::info(name, ": learned saccade map kept in ", path);
  }
  ManagedComponent* mc = component(name);
  if (mc == nullptr || mc->component() == nullptr) return;
  // The eye takes it between frames: its thread stops for the change.
  stop_eye(name);
  if (Result r = mc->component()->as_vision()->use_saccade_map(map); !r) {
    log::warning(name, ": the learned saccade map is not used: ", r.message());
  } else {
    log::info(name, ": uses the learned saccade map (", map.views, " views, rms ", map.rms_px, " px)");
  }
  start_eye(*mc);
}

void Daemon::start_eye(ManagedComponent& mc) {
  Eye* e = eye(mc.name());
  Vision* v = mc.component() != nullptr ? mc.component()->as_vision() : nullptr;
  if (e == nullptr || v == nullptr || e->camera == nullptr || e->runner) return;
  e->runner = std::make_unique<VisionRunner>(*v, *e->camera, loop_ ? loop_->head_history() : nullptr);
  // The behaviours, and the camera topic, see the first eye that runs.
  const bool first = &eyes_.front() == e;
  if (first) e->runner->set_images(&images_);
  e->runner->start();
  if (first) {
    loop_->set_percepts(&e->runner->rt_percepts());
    loop_->set_blind(nullptr);
  }
}

void Daemon::bind_stereo_model() {
  const ManagedComponent* source = camera_hardware(nullptr);
  const StereoModel* model =
      source != nullptr ? &source->component()->as_hardware()->stereo_camera()->stereo_model() : nullptr;
  if (loop_) loop_->set_stereo_model(model);
}

void Daemon::rebind_eyes() {
  for (auto& c : components_) {
    if (c->spec().kind != PluginKind::vision || c->state() != LifecycleState::active) continue;
    if (Result r = prepare_eye(*c); !r) {
      log::error(r.message());
      continue;
    }
    start_eye(*c);
  }
}

void Daemon::stop_eye(const std::string& name) {
  Eye* e = eye(name);
  if (e == nullptr || !e->runner) return;
  if (loop_) {
    loop_->set_percepts(nullptr);
    (void)loop_->quiesce(*executive_, timeout());
  }
  e->runner->stop();
  e->runner.reset();
}

Result Daemon::bring_up(ManagedComponent& mc) {
  std::string why;
  if (!dependencies_active(mc, why)) {
    return Result::failure("component '" + mc.name() + "' not activated: " + why);
  }
  Result r = mc.activate();
  if (!r) return r;
  if (auto slot = loop_->slot_of(mc.name())) loop_->enable(*slot);
  if (const KindHooks& h = hooks(mc.spec().kind); h.start != nullptr) (this->*h.start)(mc);
  log::info(mc.name(), ": active");
  return r;
}

Result Daemon::take_down(ManagedComponent& mc) {
  if (const KindHooks& h = hooks(mc.spec().kind); h.stop != nullptr) (this->*h.stop)(mc.name());
  if (auto slot = loop_->slot_of(mc.name())) {
    loop_->disable(*slot);
    if (!loop_->quiesce(*executive_, timeout())) {
      return Result::failure("component '" + mc.name() +
                             "': the RT thread did not complete a cycle in time");
    }
  }
  return mc.deactivate();
}

Result Daemon::prepare_state_dir() const {
  // Models, samples and learning curves live in state_dir: a daemon with
  // networks that could not keep them refuses to start, rather than learn
  // what it would lose.
  const bool networks = std::any_of(config_.components.begin(), config_.components.end(),
                                    [](const ComponentSpec& c) { return c.kind == PluginKind::learner; });
  if (config_.state_dir.empty() || !networks) return Result::success();
  std::error_code ec;
  std::filesystem::create_directories(config_.state_dir, ec);
  if (ec) {
    return Result::failure("state_dir " + config_.state_dir + ": " + ec.message() +
                           " (daemon.state_dir or --state-dir): models and samples could not be kept");
  }
  const std::string probe = config_.state_dir + "/.handeyed-write-test";
  if (Result r = write_file_atomically(probe, "handeyed\n"); !r) {
    return Result::failure("state_dir " + config_.state_dir + " is not writable: " + r.message() +
                           " (daemon.state_dir or --state-dir)");
  }
  std::filesystem::remove(probe, ec);
  // What a save interrupted by a crash left: write_file_atomically's
  // temporary files (the model itself is the old one or the new one).
  int stale = 0;
  for (const auto& e : std::filesystem::directory_iterator(config_.state_dir, ec)) {
    const std::string name = e.path().filename().string();
    const auto at = name.rfind(".tmp.");
    if (at == std::string::npos || at + 5 >= name.size()) continue;
    if (name.find_first_not_of("0123456789", at + 5) != std::string::npos) continue;
    std::error_code rm;
    if (std::filesystem::remove(e.path(), rm)) ++stale;
  }
  if (stale > 0) log::info("state_dir: removed ", stale, " temporary file(s) of an interrupted save");
  return Result::success();
}

Result Daemon::start() {
  if (started_) return Result::failure("already started");
  std::vector<std::string> required_failures;
  if (Result r = prepare_state_dir(); !r) return r;
  for (const ComponentSpec& spec : config_.components) {
    Result r = load(spec);
    if (!r) {
      log::error(r.message());
      if (spec.required) required_failures.push_back(r.message());
    }
  }
  auto configure_kind = [&](PluginKind kind) {
    for (auto& c : components_) {
      if (c->spec().kind != kind) continue;
      Result r = c->configure();
      if (!r) {
        log::error(c->spec().where, ": ", r.message());
        if (c->spec().required) required_failures.push_back(r.message());
        continue;
      }
      if (r = prepare(*c); !r) {  // its messages name where
        log::error(r.message());
        if (c->spec().required) required_failures.push_back(r.message());
      }
    }
  };
  configure_kind(PluginKind::hardware);

  std::vector<ManagedComponent*> hardware, behaviours;
  for (auto& c : components_) {
    if (c->spec().kind == PluginKind::hardware) hardware.push_back(c.get());
    if (c->spec().kind == PluginKind::behaviour) behaviours.push_back(c.get());
  }
  std::vector<ControlLoop::NetworkSpec> network_list;
  for (const ComponentSpec& spec : config_.components) {
    if (spec.kind == PluginKind::learner) {
      network_list.push_back({spec.name, static_cast<int>(spec.inputs.size()),
                              static_cast<int>(spec.outputs.size())});
    }
  }
  auto loop = ControlLoop::build(hardware, behaviours, network_list);
  if (!loop) {
    stop();
    return Result::failure(loop.error());
  }
  loop_ = std::move(loop.value());
  for (ManagedComponent* b : behaviours) {
    b->set_layout(&loop_->layout());
    b->set_host(&loop_->host(*loop_->slot_of(b->name())));
  }
  bind_stereo_model();
  configure_kind(PluginKind::vision);
  configure_kind(PluginKind::learner);
  configure_kind(PluginKind::behaviour);
  if (!required_failures.empty()) {
    stop();
    return Result::failure(std::to_string(required_failures.size()) +
                           " required component(s) failed");
  }

  loop_->attach(*executive_);
  std::vector<std::string> warnings;
  if (config_.lock_memory) lock_memory(warnings);
  for (const std::string& w : executive_->start({config_.priority, config_.cpu})) {
    warnings.push_back(w);
  }
  for (const std::string& w : warnings) log::warning(w);
  started_ = true;

  for (PluginKind kind :
       {PluginKind::hardware, PluginKind::vision, PluginKind::learner, PluginKind::behaviour}) {
    for (auto& c : components_) {
      if (c->spec().kind != kind || c->state() != LifecycleState::inactive) continue;
      Result r = bring_up(*c);
      if (!r) {
        log::error(r.message());
        if (c->spec().required) required_failures.push_back(r.message());
      }
    }
  }
  if (!required_failures.empty()) {
    stop();
    return Result::failure(std::to_string(required_failures.size()) +
                           " required component(s) failed to activate");
  }
  log::info("running: ", components_.size(), " component(s), period ",
            static_cast<double>(config_.period_ns) / 1e6, " ms");
  return Result::success();
}

void Daemon::poll() {
  if (!loop_) return;
  store_learned_saccades();
  for (const Fault& f : loop_->take_faults()) {
    ManagedComponent& mc = loop_->slot_component(f.slot);
    switch (f.reason) {
      case FaultReason::failed: {
        // A driver says what went wrong (the port, the timeouts); the log,
        // the latched status and an event carry it.
        std::string why;
        if (Component* c = mc.component(); c != nullptr && c->as_hardware() != nullptr) {
          why = c->as_hardware()->fault();
        }
        if (why.empty()) why = "an RT call returned error";
        log::error(mc.name(), ": RT call failed: ", why, "; deactivated with its dependents");
        StereoCamera* camera = nullptr;
        if (Component* c = mc.component(); c != nullptr && c->as_hardware() != nullptr) {
          camera = c->as_hardware()->stereo_camera();
        }
        mc.fail(why);
        notice(EventKind::fault, mc.name(), why);
        if (camera != nullptr) blind(mc.name(), camera, why);
        break;
      }
      case FaultReason::requested_deactivate: {
        log::warning(mc.name(), ": asked to be deactivated");
        Result r = mc.deactivate();
        if (!r) log::error(r.message());
        break;
      }
      case FaultReason::dependency: {
        const std::string cause = loop_->slot_component(f.cause).name();
        log::warning(mc.name(), ": deactivated because '", cause, "' stopped");
        Result r = mc.deactivate();
        if (!r) log::error(r.message());
        if (std::find(deactivated_by_dependency_.begin(), deactivated_by_dependency_.end(),
                      mc.name()) == deactivated_by_dependency_.end()) {
          deactivated_by_dependency_.push_back(mc.name());
        }
        break;
      }
      case FaultReason::none: break;
    }
  }
}

void Daemon::blind(const std::string& hardware, const StereoCamera* camera, const std::string& why) {
  // The eyes that saw through it stop (their percepts with them) until the
  // camera is recovered; the behaviours give up what needs vision.
  for (Eye& e : eyes_) {
    if (e.camera != camera || !e.runner) continue;
    const bool behaviours_eye = &e == &eyes_.front();
    stop_eye(e.name);
    const std::string text = hardware + ": " + why;
    log::error(e.name, ": blind: ", text);
    notice(EventKind::fault, e.name, "blind: " + text);
    if (behaviours_eye && loop_) loop_->set_blind(text.c_str());
  }
}

void Daemon::notice(EventKind kind, const std::string& source, const std::string& text) {
  Event e;
  e.kind = kind;
  e.set_text(text);
  const std::size_t n = std::min(source.size(), sizeof e.source - 1);
  std::memcpy(e.source, source.data(), n);
  e.source[n] = '\0';
  e.stamp_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                   std::chrono::steady_clock::now().time_since_epoch())
                   .count();
  if (!notices_.try_push(e)) log::warning("events: a notice of ", source, " was dropped (256 wait): ", text);
}

std::vector<Event> Daemon::take_notices() {
  std::vector<Event> out;
  Event e;
  while (notices_.try_pop(e)) out.push_back(e);
  return out;
}

void Daemon::retry_reconnects() {
  const auto now = std::chrono::steady_clock::now();
  for (auto& c : components_) {
    Hardware* hw = c->component() != nullptr ? c->component()->as_hardware() : nullptr;
    const double after = hw != nullptr ? hw->reconnect_after_s() : 0.0;
    auto it = reconnects_.find(c->name());
    // In error, or left unconfigured by a failed try: it is still away.
    const bool away = c->state() == LifecycleState::error ||
                      (it != reconnects_.end() && c->state() == LifecycleState::unconfigured);
    if (!away || after <= 0) {
      if (it != reconnects_.end()) reconnects_.erase(it);
      continue;
    }
    if (it == reconnects_.end()) {
      // The first try `after` seconds after the fault, then doubling to 8x.
      reconnects_[c->name()] = {now + std::chrono::milliseconds(static_cast<long>(after * 1000)), after};
      continue;
    }
    if (now < it->second.next) continue;
    const std::string name = c->name();
    log::info(name, ": reconnecting (reconnect_s ", after, ")");
    if (Result r = recover(name); r) {
      log::info(name, ": reconnected");
      notice(EventKind::fault, name, "reconnected");
      reconnects_.erase(name);
    } else {
      Reconnect& rc = reconnects_[name];
      rc.delay_s = std::min(rc.delay_s * 2, 8 * after);
      rc.next = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long>(rc.delay_s * 1000));
      log::warning(name, ": reconnect failed (", r.message(), "); next try in ", rc.delay_s, " s");
    }
    return;  // one at a time: recover() changes components_
  }
}

Result Daemon::recover(const std::string& name) {
  ManagedComponent* mc = component(name);
  if (mc == nullptr) return Result::failure("no component named '" + name + "'");
  poll();
  if (mc->state() != LifecycleState::active) {
    if (const KindHooks& h = hooks(mc->spec().kind); h.stop != nullptr) (this->*h.stop)(name);
  }
  // A hardware component's camera goes with its cleanup: the eyes stop
  // first and are bound again after.
  const bool hardware = mc->spec().kind == PluginKind::hardware;
  if (hardware) {
    for (Eye& e : eyes_) stop_eye(e.name);
  }
  if (mc->state() == LifecycleState::error) {
    Result r = mc->recover();
    if (!r) return r;
  }
  if (mc->state() == LifecycleState::unconfigured) {
    Result r = mc->configure();
    if (!r) return r;
    if (r = prepare(*mc); !r) return r;
  }
  if (auto slot = loop_->slot_of(name)) {
    Result r = loop_->rebind(*slot);
    if (!r) {
      (void)mc->cleanup();
      return Result::failure("component '" + name + "': " + r.message());
    }
  }
  if (mc->state() == LifecycleState::inactive) {
    Result r = bring_up(*mc);
    if (!r) return r;
  }
  // Bring back what stopped because this one did.
  std::vector<std::string> pending;
  pending.swap(deactivated_by_dependency_);
  for (const std::string& n : pending) {
    ManagedComponent* d = component(n);
    if (d == nullptr || d->state() != LifecycleState::inactive) continue;
    std::string why;
    if (!dependencies_active(*d, why)) {
      deactivated_by_dependency_.push_back(n);
      continue;
    }
    Result r = bring_up(*d);
    if (!r) log::error(r.message());
  }
  if (hardware) {
    bind_stereo_model();
    rebind_eyes();
  }
  log::info(name, ": recovered");
  return Result::success();
}

void Daemon::recover_all() {
  poll();
  for (auto& c : components_) {
    if (c->state() != LifecycleState::error) continue;
    Result r = recover(c->name());
    if (!r) log::error(r.message());
  }
}

Result Daemon::set_learner(const std::string& name, const std::string& plugin) {
  ManagedComponent* mc = component(name);
  if (mc == nullptr || mc->spec().kind != PluginKind::learner)
    return Result::failure("no network named '" + name + "'");
  if (plugin == mc->spec().plugin) return Result::failure(name + " already learns with " + plugin);
  auto file = find_plugin_file(plugin, plugin_path_);
  if (!file) return Result::failure("plugin '" + plugin + "': " + file.error());
  {
    auto lib = PluginLibrary::open(file.value());
    if (!lib) return Result::failure("plugin '" + plugin + "': " + lib.error());
    if (lib.value()->info().kind != PluginKind::learner)
      return Result::failure("plugin '" + plugin + "' is not a learner");
  }
  const std::string old_plugin = mc->spec().plugin;
  const Params old_params = mc->spec().params;
  // Down first: the trainer stops and the model is saved (it is the old
  // plugin's, in its file).
  if (mc->state() == LifecycleState::active) {
    if (Result r = take_down(*mc); !r) return r;
  }
  if (mc->state() == LifecycleState::inactive) {
    if (Result r = mc->cleanup(); !r) return r;
  }
  mc->set_plugin_spec(plugin, Params(name + ".params", mc->spec().where));
  Result r = reload(name);
  if (!r) {
    log::error(name, ": switching to ", plugin, " failed: ", r.message(), "; back to ", old_plugin);
    if (mc->state() == LifecycleState::active) (void)take_down(*mc);
    if (mc->state() == LifecycleState::inactive) (void)mc->cleanup();
    mc->set_plugin_spec(old_plugin, old_params);
    if (Result back = reload(name); !back) log::error(name, ": ", back.message());
    return r;
  }
  return Result::success();
}

Result Daemon::reload(const std::string& name) {
  ManagedComponent* mc = component(name);
  if (mc == nullptr) return Result::failure("no component named '" + name + "'");
  poll();
  if (mc->spec().kind == PluginKind::hardware) {
    for (Eye& e : eyes_) stop_eye(e.name);
  }
  if (mc->state() == LifecycleState::active) {
    // Dependents first: they must not run against a component being replaced.
    if (auto slot = loop_->slot_of(name)) {
      for (std::size_t d : loop_->dependents_of(*slot)) {
        ManagedComponent& dep = loop_->slot_component(d);
        if (dep.state() != LifecycleState::active) continue;
        Result r = take_down(dep);
        if (!r) return r;
        deactivated_by_dependency_.push_back(dep.name());
      }
    }
    Result r = take_down(*mc);
    if (!r) return r;
  }
  if (mc->state() == LifecycleState::inactive) {
    Result r = mc->cleanup();
    if (!r) return r;
  }
  if (mc->state() == LifecycleState::error) {
    Result r = mc->recover();
    if (!r) log::warning(r.message());
  }
  // Drop the old instance before opening the file again, so that the new
  // code is really loaded and not the still-mapped old object.
  Result dropped = mc->replace(nullptr);
  if (!dropped) return dropped;
  auto file = find_plugin_file(mc->spec().plugin, plugin_path_);
  if (!file) return Result::failure("component '" + name + "': " + file.error());
  auto lib = PluginLibrary::open(file.value());
  if (!lib) return Result::failure("component '" + name + "': " + lib.error());
  if (lib.value()->info().kind != mc->spec().kind ||
      lib.value()->info().name != mc->spec().plugin) {
    return Result::failure("component '" + name + "': reloaded plugin is a different plugin");
  }
  auto created = lib.value()->create();
  if (!created) return Result::failure("component '" + name + "': " + created.error());
  Result r = mc->replace(std::move(created.value()));
  if (!r) return r;
  mc->set_plugin(lib.value()->info());
  log::info(name, ": reloaded ", mc->plugin().name, " ", mc->plugin().version, " from ",
            file.value());
  return recover(name);
}

void Daemon::stop() {
  for (Network& n : networks_) stop_network(n.name);
  for (Eye& e : eyes_) stop_eye(e.name);
  if (loop_) {
    // Behaviours first, then hardware: nothing commands a device being shut.
    for (std::size_t i = loop_->slot_count(); i-- > 0;) loop_->disable(i);
    if (!loop_->quiesce(*executive_, timeout())) {
      log::error("the RT thread did not complete a cycle in time during shutdown");
    }
  }
  executive_->stop();
  for (auto it = components_.rbegin(); it != components_.rend(); ++it) {
    if ((*it)->state() != LifecycleState::finalized) {
      (*it)->shutdown();
      log::info((*it)->name(), ": finalized");
    }
  }
  started_ = false;
}

std::string Daemon::components_summary() const {
  std::string out;
  for (const auto& c : components_) {
    out += c->name() + " " + to_string(c->spec().kind) + " " + c->spec().plugin + " " +
           c->plugin().version + " " + to_string(c->state());
    if (c->state() == LifecycleState::error && !c->last_error().empty()) {
      // Why, on the same line: its first line, at most 160 characters.
      std::string why = c->last_error().substr(0, c->last_error().find('\n'));
      if (why.size() > 160) why = why.substr(0, 157) + "...";
      out += ": " + why;
    }
    out += "\n";
  }
  return out;
}

std::string Daemon::stats_line() const {
  const LatencySummary w = executive_->wake_latency().summary();
  const LatencySummary x = executive_->cycle_time().summary();
  std::ostringstream s;
  s << "cycles " << executive_->cycles() << ", overruns " << executive_->overruns()
    << ", wake latency us p50/p99/max " << w.p50_us << "/" << w.p99_us << "/" << w.max_us
    << ", cycle us p50/p99/max " << x.p50_us << "/" << x.p99_us << "/" << x.max_us;
  for (const auto& c : components_) {
    Hardware* hw = c->component() != nullptr ? c->component()->as_hardware() : nullptr;
    if (hw == nullptr) continue;
    const Hardware::Counters n = hw->counters();
    if (n.exchanges == 0 && n.clamps == 0 && n.timeouts == 0 && n.bad_replies == 0) continue;
    s << "; " << c->name() << ": " << n.exchanges << " device cycles, " << n.clamps
      << " clamped targets, " << n.timeouts << " timeouts, " << n.bad_replies << " bad replies";
  }
  for (const Eye& e : eyes_) {
    if (!e.runner) continue;
    s << "; " << e.name << ": " << e.runner->frames() << " frames, slowest "
      << static_cast<double>(e.runner->max_process_ns()) / 1e6 << " ms";
    if (&e == &eyes_.front()) {
      const std::uint64_t n = images_.images();
      s << ", " << n << " images";
      if (n > 0)
        s << " (drawn and encoded in " << static_cast<double>(images_.ns_total()) / 1e6 / static_cast<double>(n)
          << " ms each, slowest " << static_cast<double>(images_.ns_max()) / 1e6 << " ms)";
    }
  }
  for (const Network& n : networks_) {
    if (!n.trainer) continue;
    const TrainerCounters c = n.trainer->counters();
    s << "; " << n.name << ": " << c.updated << " samples trained, " << c.dropped << " dropped";
    if (const auto map = n.trainer->latest()) {
      s << ", local models";
      for (std::size_t m : map->stats().local_models) s << " " << m;
    }
  }
  return s.str();
}

}  // namespace handeye
