#include "dds_bridge.hpp"

#include <dds/dds.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>

#include "daemon.hpp"
#include "handeye.h"
#include "handeye/files.hpp"
#include "handeye_dds.hpp"
#include "log.hpp"

namespace handeye {

Expected<std::string> read_dds_config(const std::string& path) {
  std::string text;
  if (const Result r = read_file(path, text); !r) return Error{r.message()};
  if (text.find("CycloneDDS") == std::string::npos)
    return Error{path + ": not a Cyclone DDS configuration"};
  return text;
}

struct DdsBridge::Entities {
  dds_entity_t domain = 0, participant = 0, publisher = 0, subscriber = 0;
  dds_entity_t status_topic = 0, joints_topic = 0, command_topic = 0, reply_topic = 0;
  dds_entity_t status_writer = 0, joints_writer = 0, reply_writer = 0, command_reader = 0;
  dds_entity_t waitset = 0, command_ready = 0;
};

namespace {

std::string error_of(const char* what, dds_return_t rc) {
  return std::string("dds: ") + what + ": " + dds_strretcode(rc);
}

const char* kind_name(handeye_CommandKind k) {
  switch (k) {
    case handeye_CMD_STATUS: return "status";
    case handeye_CMD_REACH: return "reach";
    case handeye_CMD_REACH_OBJECT: return "reach the salient object";
    case handeye_CMD_BABBLE: return "babble";
    case handeye_CMD_TRAIN: return "train";
    case handeye_CMD_SAVE: return "save";
    case handeye_CMD_LOAD: return "load";
    case handeye_CMD_EXPLORE: return "explore";
    case handeye_CMD_CONFIRM: return "confirm";
    case handeye_CMD_REJECT: return "reject";
    case handeye_CMD_GRASP: return "grasp";
    case handeye_CMD_RELEASE: return "release";
    case handeye_CMD_HOME: return "home";
    case handeye_CMD_STOP: return "stop";
    case handeye_CMD_ESTOP: return "estop";
    case handeye_CMD_ESTOP_RELEASE: return "estop release";
    case handeye_CMD_RELOAD: return "reload";
    case handeye_CMD_SET_LEARNER: return "learner set";
  }
  return nullptr;
}

}  // namespace

DdsBridge::DdsBridge(Daemon& daemon, DdsOptions options, std::string status_components,
                     std::string config_digest)
    : daemon_(daemon),
      options_(std::move(options)),
      components_(std::move(status_components)),
      digest_(std::move(config_digest)) {}

DdsBridge::~DdsBridge() {
  stop();
}

Result DdsBridge::start() {
  auto* e = new Entities;
  auto fail = [&](const char* what, dds_return_t rc) {
    if (e->domain > 0) dds_delete(e->domain);
    e_ = nullptr;
    delete e;
    return Result::failure(error_of(what, rc));
  };
  e->domain = dds_create_domain(options_.domain, options_.config_xml.c_str());
  if (e->domain < 0) return fail("create domain (check the configuration file)", e->domain);
  e->participant = dds_create_participant(options_.domain, nullptr, nullptr);
  if (e->participant < 0) return fail("create participant", e->participant);
  namespace m = ddsmodel;
  e_ = e;  // the command listener uses it from the first sample
  e->publisher = m::publisher(e->participant, options_.partition);
  e->subscriber = m::subscriber(e->participant, options_.partition);
  if (e->publisher < 0 || e->subscriber < 0)
    return fail("create publisher/subscriber", e->publisher);
  e->status_topic = m::create_topic(e->participant, m::Topic::status);
  e->joints_topic = m::create_topic(e->participant, m::Topic::joints);
  e->command_topic = m::create_topic(e->participant, m::Topic::command);
  e->reply_topic = m::create_topic(e->participant, m::Topic::reply);
  if (e->status_topic < 0 || e->joints_topic < 0 || e->command_topic < 0 || e->reply_topic < 0) {
    return fail("create topics", e->status_topic < 0 ? e->status_topic : e->command_topic);
  }
  e->status_writer = m::writer(e->publisher, e->status_topic, m::Topic::status);
  e->joints_writer = m::writer(e->publisher, e->joints_topic, m::Topic::joints);
  e->reply_writer = m::writer(e->publisher, e->reply_topic, m::Topic::reply);
  dds_listener_t* listener = dds_create_listener(this);
  dds_lset_data_available(
      listener, [](dds_entity_t, void* self) { static_cast<DdsBridge*>(self)->on_commands(); });
  e->command_reader = m::reader(e->subscriber, e->command_topic, m::Topic::command, listener);
  dds_delete_listener(listener);
  if (e->status_writer < 0 || e->joints_writer < 0 || e->reply_writer < 0 ||
      e->command_reader < 0) {
    return fail("create readers and writers",
                e->command_reader < 0 ? e->command_reader : e->status_writer);
  }
  // The bridge thread's timer; stop() triggers it. A waitset with nothing
  // attached returns at once, so it watches its own trigger.
  e->waitset = dds_create_waitset(e->participant);
  if (e->waitset < 0) return fail("create waitset", e->waitset);
  if (const dds_return_t rc = dds_waitset_attach(e->waitset, e->waitset, 0); rc < 0)
    return fail("attach waitset", rc);

  started_ns_ = static_cast<std::int64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                              std::chrono::system_clock::now().time_since_epoch())
                                              .count());
  if (const dds_return_t rc = write_status("running"); rc < 0) return fail("write status", rc);
  running_.store(true, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
  log::info("dds: domain ", options_.domain, ", partition '", options_.partition, "'");
  return Result::success();
}

void DdsBridge::stop() {
  if (running_.exchange(false)) {
    if (e_ != nullptr) dds_waitset_set_trigger(e_->waitset, true);
    if (thread_.joinable()) thread_.join();
  }
  if (e_ != nullptr) {
    (void)write_status("stopping");
    dds_delete(e_->domain);
    delete e_;
    e_ = nullptr;
  }
}

dds_return_t DdsBridge::write_status(const char* state) {
  handeye_DaemonStatus st{};
  st.data_model_version = handeye_DATA_MODEL_VERSION;
  ddsmodel::copy(st.version, HANDEYE_VERSION);
  ddsmodel::copy(st.state, state);
  ddsmodel::copy(st.components, components_);
  ddsmodel::copy(st.config_digest, digest_);
  st.started_ns = started_ns_;
  return dds_write(e_->status_writer, &st);
}

bool DdsBridge::reply_reader_of(const dds_guid_t& participant) noexcept {
  dds_instance_handle_t handles[64];
  const dds_return_t n = dds_get_matched_subscriptions(e_->reply_writer, handles, 64);
  for (dds_return_t i = 0; i < n && i < 64; ++i) {
    dds_builtintopic_endpoint_t* ep =
        dds_get_matched_subscription_data(e_->reply_writer, handles[i]);
    if (ep == nullptr) continue;
    const bool same = std::memcmp(&ep->participant_key, &participant, sizeof participant) == 0;
    dds_builtintopic_free_endpoint(ep);
    if (same) return true;
  }
  return false;
}

dds_guid_t DdsBridge::sender_of(dds_instance_handle_t publication) noexcept {
  for (const SenderEntry& e : senders_) {
    if (e.publication == publication && publication != 0) return e.participant;
  }
  dds_guid_t guid{};
  if (dds_builtintopic_endpoint_t* ep =
          dds_get_matched_publication_data(e_->command_reader, publication)) {
    guid = ep->participant_key;
    dds_builtintopic_free_endpoint(ep);
    senders_[senders_next_] = {publication, guid};
    senders_next_ = (senders_next_ + 1) % kCache;
  }
  return guid;
}

bool DdsBridge::known_reply_reader(const dds_guid_t& participant) noexcept {
  for (std::size_t i = 0; i < matched_count_; ++i) {
    if (std::memcmp(&matched_[i], &participant, sizeof participant) == 0) return true;
  }
  if (!reply_reader_of(participant)) return false;
  matched_[matched_next_] = participant;
  matched_next_ = (matched_next_ + 1) % kCache;
  matched_count_ = std::min(matched_count_ + 1, kCache);
  return true;
}

void DdsBridge::send_pending() {
  const std::lock_guard<std::mutex> lock(pending_mutex_);
  const auto now = std::chrono::steady_clock::now();
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (reply_reader_of(it->participant)) {
      if (dds_write(e_->reply_writer, &it->reply) >= 0)
        replies_.fetch_add(1, std::memory_order_relaxed);
      it = pending_.erase(it);
    } else if (now > it->deadline) {
      log::warning("dds: client ", it->reply.client, " never matched the reply topic; reply ",
                   it->reply.request_id, " dropped");
      it = pending_.erase(it);
    } else {
      ++it;
    }
  }
  have_pending_.store(!pending_.empty(), std::memory_order_release);
}

void DdsBridge::reply_to(const handeye_Command& c, const dds_guid_t& sender, handeye_ReplyKind kind,
                         const std::string& reason, bool in_listener) {
  handeye_Reply reply{};
  ddsmodel::copy(reply.client, c.client);
  reply.request_id = c.request_id;
  reply.kind = kind;
  ddsmodel::copy(reply.reason, reason);
  if (in_listener ? known_reply_reader(sender) : reply_reader_of(sender)) {
    if (dds_write(e_->reply_writer, &reply) >= 0) replies_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const std::lock_guard<std::mutex> lock(pending_mutex_);
  pending_.push_back({reply, sender, std::chrono::steady_clock::now() + std::chrono::seconds(10)});
  have_pending_.store(true, std::memory_order_release);
}

bool DdsBridge::push_to_manager(const ManagerCommand& m) noexcept {
  // Listener calls are the only producers; the lock keeps the queue
  // single-producer even if Cyclone ever called them concurrently.
  const std::lock_guard<std::mutex> lock(manager_push_mutex_);
  return to_manager_.try_push(m);
}

void DdsBridge::serve_manager() {
  ManagerCommand m;
  while (e_ != nullptr && to_manager_.try_pop(m)) {
    const handeye_Command& c = m.cmd;
    if (c.kind == handeye_CMD_RELOAD) {
      const Result r = daemon_.reload(c.name);
      reply_to(c, m.sender, r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
               r ? std::string("reload: ") + c.name + " reloaded" : "reload: " + r.message());
    } else if (c.kind == handeye_CMD_SAVE) {
      std::vector<std::string> names = daemon_.network_names();
      if (c.value[0] != '\0') names = {c.value};
      if (names.empty()) {
        reply_to(c, m.sender, handeye_REPLY_DONE, "save: no networks to save");
        continue;
      }
      std::string done, failed;
      for (const std::string& n : names) {
        const Result r = daemon_.save_model(n);
        (r ? done : failed) += (r ? n : r.message()) + "; ";
      }
      reply_to(c, m.sender, failed.empty() ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
               failed.empty() ? "save: " + done : "save: " + failed);
    }
  }
}

void DdsBridge::on_commands() noexcept {
  // On Cyclone's receive thread: every command is checked and answered here
  // at once, without blocking (what acts on the robot only sets atomics the
  // RT thread reads), so that receiving is never held up.
  handeye_Command cmd{};
  void* samples[1] = {&cmd};
  dds_sample_info_t info[1];
  dds_guid_t sender{};
  // A client's reply reader may not be matched by our reply writer yet when
  // its command arrives (discovery runs both ways): such a reply waits on
  // the bridge's thread until it is, so that every command gets its reply.
  auto answer = [&](const handeye_Command& c, handeye_ReplyKind kind, const std::string& reason) {
    try {
      reply_to(c, sender, kind, reason, true);
    } catch (...) {
      log::error("dds: out of memory for a reply to ", c.client);
    }
  };
  while (dds_take(e_->command_reader, samples, info, 1, 1) > 0) {
    if (!info[0].valid_data) continue;
    sender = sender_of(info[0].publication_handle);
    commands_.fetch_add(1, std::memory_order_relaxed);
    const char* what = kind_name(cmd.kind);
    if (what == nullptr) {
      answer(cmd, handeye_REPLY_REJECTED,
             "unknown command " + std::to_string(static_cast<int>(cmd.kind)));
      continue;
    }
    ControlLoop* loop = daemon_.loop();
    switch (cmd.kind) {
      case handeye_CMD_STATUS: answer(cmd, handeye_REPLY_DONE, components_); break;
      case handeye_CMD_ESTOP:
        if (loop == nullptr) {
          answer(cmd, handeye_REPLY_FAILED, "estop: no control loop");
        } else {
          loop->estop(true);
          answer(cmd, handeye_REPLY_DONE, "estop: every joint holds; estop release ends it");
        }
        break;
      case handeye_CMD_ESTOP_RELEASE:
        if (loop != nullptr) loop->estop(false);
        answer(cmd, handeye_REPLY_DONE, "estop released");
        break;
      case handeye_CMD_REACH: {
        const double* t = cmd.target;
        if (!(std::isfinite(t[0]) && std::isfinite(t[1]) && std::isfinite(t[2]))) {
          answer(cmd, handeye_REPLY_REJECTED, "reach: the target is not finite");
        } else if (std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) >
                   options_.workspace_radius_m) {
          answer(cmd, handeye_REPLY_REJECTED,
                 "reach: the target is outside the workspace (more than " +
                     std::to_string(options_.workspace_radius_m) + " m from the root)");
        } else if (!(std::isfinite(cmd.tolerance) && cmd.tolerance >= 0 &&
                     std::isfinite(cmd.timeout_s) && cmd.timeout_s >= 0)) {
          answer(cmd, handeye_REPLY_REJECTED,
                 "reach: tolerance and timeout must be finite and >= 0");
        } else {
          answer(cmd, handeye_REPLY_REJECTED, "reach: no reaching behaviour is loaded");
        }
        break;
      }
      case handeye_CMD_RELOAD:
      case handeye_CMD_SAVE:
        // Component changes belong to the manager thread.
        if (cmd.kind == handeye_CMD_RELOAD && cmd.name[0] == '\0') {
          answer(cmd, handeye_REPLY_REJECTED, "reload: which component?");
        } else if (!push_to_manager({cmd, sender})) {
          answer(cmd, handeye_REPLY_REJECTED, std::string(what) + ": busy, try again");
        }
        break;
      default:
        answer(cmd, handeye_REPLY_REJECTED,
               std::string(what) + ": no component that does it is loaded");
        break;
    }
  }
}

void DdsBridge::run() {
  using clock = std::chrono::steady_clock;
  const auto joint_period =
      options_.joint_rate_hz > 0
          ? std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / options_.joint_rate_hz))
          : std::chrono::nanoseconds(0);
  auto next_joints = clock::now();
  while (running_.load(std::memory_order_acquire)) {
    const dds_duration_t wait =
        joint_period.count() > 0
            ? std::max<dds_duration_t>(0, std::chrono::duration_cast<std::chrono::nanoseconds>(
                                              next_joints - clock::now())
                                              .count())
            : DDS_MSECS(100);
    dds_attach_t fired[1];
    (void)dds_waitset_wait(e_->waitset, fired, 1, wait);
    if (joint_period.count() > 0 && clock::now() >= next_joints) {
      next_joints += joint_period;
      if (clock::now() > next_joints)
        next_joints = clock::now() + joint_period;  // no bursts after a stall
      ControlLoop* loop = daemon_.loop();
      JointSnapshot snap;
      if (loop != nullptr && loop->joint_states().try_read(snap)) {
        handeye_JointStates js{};
        js.cycle = snap.cycle;
        js.stamp_ns = snap.stamp_ns;
        js.count = snap.count;
        for (std::uint32_t j = 0; j < snap.count && j < 16; ++j) {
          js.position[j] = snap.position[j];
          js.velocity[j] = snap.velocity[j];
          js.command[j] = snap.command[j];
        }
        js.estopped = snap.estopped;
        (void)dds_write(e_->joints_writer, &js);
      }
    }
  }
}

}  // namespace handeye
