#include "dds_bridge.hpp"

#include <dds/dds.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <iterator>
#include <type_traits>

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
  dds_entity_t events_writer = 0, behaviours_writer = 0, percepts_writer = 0,
               learners_writer = 0, executive_writer = 0, obstacles_writer = 0, camera_writer = 0;
  dds_entity_t waitset = 0;
  dds_entity_t participants_reader = 0;  // DCPSParticipant: who else is on the domain
};

namespace {

// What the RT side keeps in fixed sizes must fit the IDL's, and match where
// it is copied whole.
template <typename A>
constexpr std::size_t kCount = std::extent_v<A>;
static_assert(JointSnapshot::kMax == kCount<decltype(handeye_JointStates::position)>);
static_assert(BehaviourReport::kMax == kCount<decltype(handeye_BehaviourStatus::entries)>);
static_assert(sizeof(BehaviourReport::Entry::name) == sizeof(handeye_BehaviourEntry::name));
static_assert(sizeof(BehaviourReport::Entry::phase) == sizeof(handeye_BehaviourEntry::phase));
static_assert(PerceptSet::kMax == static_cast<int>(kCount<decltype(handeye_Percepts::items)>));
static_assert(sizeof(Event::source) == sizeof(handeye_Event::source));
static_assert(sizeof(Event::text) <= sizeof(handeye_Event::text));
static_assert(sizeof(GoalTicket::client) == sizeof(handeye_Event::client));

std::string error_of(const char* what, dds_return_t rc) {
  return std::string("dds: ") + what + ": " + dds_strretcode(rc);
}

}  // namespace

DdsBridge::DdsBridge(Daemon& daemon, DdsOptions options, std::string status_components,
                     std::string config_digest)
    : daemon_(daemon),
      options_(std::move(options)),
      components_(std::move(status_components)),
      digest_(std::move(config_digest)) {
  limits_.workspace_radius_m = options_.workspace_radius_m;
}

// What the router asks of the daemon, answered by the command handler.
class DdsBridge::View final : public RouterView {
 public:
  explicit View(DdsBridge& b) : b_(b) {}
  bool has_loop() const noexcept override { return b_.daemon_.loop() != nullptr; }
  bool handles(GoalKind kind) const noexcept override {
    ControlLoop* loop = b_.daemon_.loop();
    return loop != nullptr && loop->handles(kind);
  }
  std::string status_text() const override {
    const std::lock_guard<std::mutex> lock(b_.components_mutex_);
    return b_.components_;
  }
  std::optional<Joint> joint(std::string_view name) const override {
    ControlLoop* loop = b_.daemon_.loop();
    if (loop == nullptr) return std::nullopt;
    const auto i = loop->layout().index_of(name);
    if (!i) return std::nullopt;
    const JointInfo& j = loop->layout().joints()[*i];
    return Joint{static_cast<std::uint32_t>(*i), j.min_position, j.max_position};
  }

 private:
  DdsBridge& b_;
};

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
  e->participant = ddsmodel::participant(options_.domain, options_.identity);
  if (e->participant < 0) {
    return fail(options_.identity.empty()
                    ? "create participant"
                    : "create participant (DDS Security refused the identity: check its files and "
                      "that its certificate and permissions are valid now)",
                e->participant);
  }
  namespace m = ddsmodel;
  e_ = e;
  e->publisher = m::publisher(e->participant, options_.partition);
  // Commands arrive in the partition and in every client's own
  // (P.client.NAME, see ddsmodel::command_partition).
  e->subscriber = m::subscriber(e->participant, options_.partition,
                                m::client_partition_prefix(options_.partition) + "*");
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
  {
    dds_qos_t* q = m::qos(m::Topic::reply);
    dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, 0);  // a writer's own: not matched on
    e->reply_writer = dds_create_writer(e->publisher, e->reply_topic, q, nullptr);
    dds_delete_qos(q);
  }
  for (auto [t, w] : {std::pair{m::Topic::events, &e->events_writer},
                      std::pair{m::Topic::behaviours, &e->behaviours_writer},
                      std::pair{m::Topic::percepts, &e->percepts_writer},
                      std::pair{m::Topic::learners, &e->learners_writer},
                      std::pair{m::Topic::executive, &e->executive_writer}}) {
    const dds_entity_t topic = m::create_topic(e->participant, t);
    if (topic < 0) return fail("create topic", topic);
    *w = m::writer(e->publisher, topic, t);
    if (*w < 0) return fail("create writer", *w);
  }
  // Topics that came after the first identities were made (the obstacle
  // map's with data model 7, the camera's with 8): an identity made before
  // may not publish them. Then the daemon goes on without, and the log says
  // how to remake the identity.
  auto optional_writer = [&](m::Topic t, const char* without) {
    const dds_entity_t topic = m::create_topic(e->participant, t);
    const dds_entity_t w = topic < 0 ? topic : m::writer(e->publisher, topic, t);
    if (w < 0) {
      log::warning("dds: ", m::name(t), " cannot be published (", dds_strretcode(w),
                   options_.identity.empty()
                       ? std::string(")")
                       : "): identity " + options_.identity.name +
                             "'s permissions predate it; make it again with handeye-security identity",
                   without);
    }
    return w;
  };
  e->obstacles_writer = optional_writer(m::Topic::obstacles, "; the obstacle map is kept and saved, not published");
  e->camera_writer = optional_writer(m::Topic::camera, "");
  // Commands are taken in a listener, on Cyclone's receive thread, where
  // they arrive: a thread of our own adds its wake-up to every round trip
  // (16 us p50 here). A reply written there must never wait for the
  // readers' acknowledgements, which that thread receives: the reply
  // writer's max_blocking_time is 0 (see write_reply).
  dds_listener_t* on_data = dds_create_listener(this);
  dds_lset_data_available(on_data, [](dds_entity_t, void* self) {
    static_cast<DdsBridge*>(self)->on_command_data();
  });
  e->command_reader = m::reader(e->subscriber, e->command_topic, m::Topic::command, on_data);
  dds_delete_listener(on_data);
  if (e->status_writer < 0 || e->joints_writer < 0 || e->reply_writer < 0 ||
      e->command_reader < 0) {
    return fail("create readers and writers",
                e->command_reader < 0 ? e->command_reader : e->status_writer);
  }
  // Other participants, to tell of one that matches nothing of ours (its
  // types refused: see check_strangers). Without it, nothing is told.
  e->participants_reader =
      dds_create_reader(e->participant, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, nullptr, nullptr);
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
  load_obstacles();
  serve_obstacles(true);
  running_.store(true, std::memory_order_release);
  thread_ = std::thread([this] { run(); });
  log::info("dds: domain ", options_.domain, ", partition '", options_.partition, "'",
            options_.identity.empty() ? std::string(", no DDS Security")
                                      : ", DDS Security as " + options_.identity.dir + "/" +
                                            options_.identity.name);
  return Result::success();
}

void DdsBridge::stop() {
  if (running_.exchange(false)) {
    if (e_ != nullptr) {
      dds_waitset_set_trigger(e_->waitset, true);
    }
    if (thread_.joinable()) thread_.join();
  }
  if (arrival_hop_.count() > 0) {
    const LatencySummary a = arrival_hop_.summary(), h = handling_hop_.summary();
    char line[256];
    std::snprintf(line, sizeof line,
                  "dds: command hops over %llu commands: arrival to the take p50 %.1f us "
                  "p99 %.1f us; handling p50 %.1f us p99 %.1f us",
                  static_cast<unsigned long long>(a.count), a.p50_us, a.p99_us, h.p50_us, h.p99_us);
    log::info(line);
  }
  if (e_ != nullptr) {
    (void)write_status("stopping");
    dds_delete(e_->domain);
    delete e_;
    e_ = nullptr;
  }
}

dds_return_t DdsBridge::write_status(const char* state) {
  const std::lock_guard<std::mutex> serial(status_mutex_);
  handeye_DaemonStatus st{};
  st.data_model_version = handeye_CURRENT_DATA_MODEL;
  ddsmodel::copy(st.version, HANDEYE_VERSION);
  ddsmodel::copy(st.state, state);
  {
    const std::lock_guard<std::mutex> lock(components_mutex_);
    ddsmodel::copy(st.components, components_);
  }
  ddsmodel::copy(st.config_digest, digest_);
  ddsmodel::copy(st.state_dir, options_.state_dir);
  st.started_ns = started_ns_;
  ControlLoop* loop = daemon_.loop();
  st.estopped = loop != nullptr && loop->estopped();
  if (loop != nullptr) {
    const auto& joints = loop->layout().joints();
    st.joint_count = static_cast<std::uint32_t>(std::min<std::size_t>(joints.size(), 16));
    for (std::uint32_t i = 0; i < st.joint_count; ++i) {
      ddsmodel::copy(st.joint_names[i], joints[i].name);
      st.joint_min[i] = joints[i].min_position;
      st.joint_max[i] = joints[i].max_position;
    }
  }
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

dds_guid_t DdsBridge::sender_of(dds_instance_handle_t publication, const char*& identity) noexcept {
  identity = "";
  for (const SenderEntry& e : senders_) {
    if (e.publication == publication && publication != 0) {
      identity = e.identity;
      return e.participant;
    }
  }
  dds_guid_t guid{};
  if (dds_builtintopic_endpoint_t* ep =
          dds_get_matched_publication_data(e_->command_reader, publication)) {
    guid = ep->participant_key;
    SenderEntry& entry = senders_[senders_next_];
    entry = {publication, guid, {}};
    // A writer in P.client.NAME: with DDS Security only NAME's permissions
    // (signed by the CA, bound to its certificate's subject) allow it.
    const std::string prefix = ddsmodel::client_partition_prefix(options_.partition);
    uint32_t n = 0;
    char** parts = nullptr;
    if (ep->qos != nullptr && dds_qget_partition(ep->qos, &n, &parts)) {
      for (uint32_t i = 0; i < n; ++i) {
        if (std::strncmp(parts[i], prefix.c_str(), prefix.size()) == 0 && entry.identity[0] == '\0')
          ddsmodel::copy(entry.identity, parts[i] + prefix.size());
        dds_free(parts[i]);
      }
      dds_free(parts);
    }
    dds_builtintopic_free_endpoint(ep);
    senders_next_ = (senders_next_ + 1) % kCache;
    identity = entry.identity;
  }
  return guid;
}

namespace {

std::string guid_text(const dds_guid_t& g) {
  char out[2 * sizeof g.v + 1];
  for (std::size_t i = 0; i < sizeof g.v; ++i) std::snprintf(out + 2 * i, 3, "%02x", g.v[i]);
  return out;
}

}  // namespace

void DdsBridge::check_strangers() {
  // Bridge thread, once a second. A participant that has been on the domain
  // for kStrangerGrace with none of its endpoints matched to ours, or with a
  // command writer matched but no reply reader, is told of once: a client
  // whose types Cyclone refused looks like that (Cyclone 0.10 drops the
  // readers of a participant whose type information it cannot take, such as
  // Fast DDS's type objects, logging only "Invalid ...BuiltinTopicData"),
  // while that client sees all its own endpoints matched.
  if (e_->participants_reader <= 0) return;
  dds_guid_t self{};
  (void)dds_get_guid(e_->participant, &self);
  const auto now = std::chrono::steady_clock::now();
  void* samples[8] = {};
  dds_sample_info_t info[8];
  for (;;) {
    const dds_return_t n = dds_take(e_->participants_reader, samples, info, 8, 8);
    if (n <= 0) break;
    for (dds_return_t i = 0; i < n; ++i) {
      const auto* p = static_cast<const dds_builtintopic_participant_t*>(samples[i]);
      if (info[i].instance_state != DDS_IST_ALIVE) {  // gone: forget it
        for (auto it = strangers_.begin(); it != strangers_.end(); ++it) {
          if (it->instance == info[i].instance_handle) {
            strangers_.erase(it);
            break;
          }
        }
        continue;
      }
      if (!info[i].valid_data || std::memcmp(&p->key, &self, sizeof self) == 0) continue;
      bool known = false;
      for (const Stranger& s : strangers_) known = known || s.instance == info[i].instance_handle;
      if (known) continue;
      Stranger s;
      s.instance = info[i].instance_handle;
      s.key = p->key;
      s.seen = now;
      char* name = nullptr;
      if (p->qos != nullptr && dds_qget_entity_name(p->qos, &name) && name != nullptr) {
        s.name = name;
        dds_free(name);
      }
      if (strangers_.size() >= kCache) strangers_.erase(strangers_.begin());
      strangers_.push_back(std::move(s));
    }
    (void)dds_return_loan(e_->participants_reader, samples, n);
  }
  // Who matched what: any of our writers, the reply writer, the command reader.
  bool gathered = false;
  std::vector<dds_guid_t> readers, reply_readers, command_writers;
  const auto has = [](const std::vector<dds_guid_t>& v, const dds_guid_t& k) {
    for (const dds_guid_t& g : v) {
      if (std::memcmp(&g, &k, sizeof g) == 0) return true;
    }
    return false;
  };
  for (Stranger& s : strangers_) {
    if (s.checked || now - s.seen < kStrangerGrace) continue;
    s.checked = true;
    if (!gathered) {
      gathered = true;
      dds_instance_handle_t handles[256];
      for (const dds_entity_t w : {e_->reply_writer, e_->status_writer, e_->joints_writer, e_->events_writer,
                                   e_->behaviours_writer, e_->percepts_writer, e_->learners_writer,
                                   e_->executive_writer}) {
        const dds_return_t k = dds_get_matched_subscriptions(w, handles, 256);
        for (dds_return_t j = 0; j < std::min<dds_return_t>(k, 256); ++j) {
          if (dds_builtintopic_endpoint_t* ep = dds_get_matched_subscription_data(w, handles[j])) {
            readers.push_back(ep->participant_key);
            if (w == e_->reply_writer) reply_readers.push_back(ep->participant_key);
            dds_builtintopic_free_endpoint(ep);
          }
        }
      }
      const dds_return_t k = dds_get_matched_publications(e_->command_reader, handles, 256);
      for (dds_return_t j = 0; j < std::min<dds_return_t>(k, 256); ++j) {
        if (dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(e_->command_reader, handles[j])) {
          command_writers.push_back(ep->participant_key);
          dds_builtintopic_free_endpoint(ep);
        }
      }
    }
    const bool commands = has(command_writers, s.key), reads = has(readers, s.key);
    const char* what = !commands && !reads ? "no endpoint matched to the daemon's"
                       : commands && !has(reply_readers, s.key)
                           ? "a command writer matched but no reply reader: it cannot hear the replies"
                           : nullptr;
    if (what != nullptr) {
      log::warning("dds: participant ", s.name.empty() ? std::string("(unnamed)") : "'" + s.name + "'",
                   " ", guid_text(s.key), " has been on the domain for ",
                   std::chrono::duration_cast<std::chrono::seconds>(kStrangerGrace).count(), " s with ",
                   what, ": if it is a client, its types or QoS are not handeye.idl's (Cyclone's "
                   "\"Invalid ...BuiltinTopicData\" above says which; a Fast DDS client: types "
                   "generated without -typeobject; docs/architecture.md, \"Other vendors\")");
    }
  }
}

bool DdsBridge::known_reply_reader(const dds_guid_t& participant) noexcept {
  const std::lock_guard<std::mutex> lock(matched_mutex_);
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
  backlogged_.store(false, std::memory_order_release);  // write_reply sets it again
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (known_reply_reader(it->participant) && write_reply(it->reply)) {
      it = pending_.erase(it);
    } else if (now > it->deadline) {
      log::warning("dds: the reply to ", it->reply.client, " request ", it->reply.request_id,
                   " dropped after 10 s: its reader was not matched, or did not acknowledge");
      it = pending_.erase(it);
    } else {
      ++it;
    }
  }
  have_pending_.store(!pending_.empty(), std::memory_order_release);
}

bool DdsBridge::write_reply(const handeye_Reply& reply) {
  const dds_return_t rc = dds_write(e_->reply_writer, &reply);
  if (rc >= 0) {
    replies_.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  // The writer's history is full of replies the readers have not
  // acknowledged yet (a burst, a slow client). It never waits for them (its
  // max_blocking_time is 0: on Cyclone's receive thread, which takes the
  // commands, waiting would hold up the very acknowledgements it waits
  // for): the reply waits in the pending list, and commands wait in the
  // reader until the backlog is gone.
  if (rc == DDS_RETCODE_TIMEOUT) {
    backlogged_.store(true, std::memory_order_release);
    return false;
  }
  log::warning("dds: the reply to ", reply.client, " request ", reply.request_id,
               " was not sent: ", dds_strretcode(rc));
  return true;
}

void DdsBridge::reply_to(const handeye_Command& c, const dds_guid_t& sender, handeye_ReplyKind kind,
                         const std::string& reason) {
  handeye_Reply reply{};
  // A client name the router refused (not text: an embedded NUL) is not
  // echoed: cut at its NUL it would be another client's name.
  if (!text_problem(c.client, sizeof c.client)) ddsmodel::copy(reply.client, c.client);
  reply.request_id = c.request_id;
  reply.kind = kind;
  ddsmodel::copy(reply.reason, reason);
  // At once when nothing waits before it: a reply never overtakes an
  // earlier one to the same client.
  if (!backlogged_.load(std::memory_order_acquire) && !pending_for(sender) &&
      known_reply_reader(sender) && write_reply(reply))
    return;
  const std::lock_guard<std::mutex> lock(pending_mutex_);
  if (pending_.size() >= kPendingMax) {
    log::warning("dds: ", pending_.size(), " replies wait for their clients' readers; reply ",
                 pending_.front().reply.request_id, " to ", pending_.front().reply.client,
                 " dropped");
    pending_.erase(pending_.begin());
  }
  pending_.push_back({reply, sender, std::chrono::steady_clock::now() + std::chrono::seconds(10)});
  have_pending_.store(true, std::memory_order_release);
}

bool DdsBridge::pending_for(const dds_guid_t& participant) {
  if (!have_pending_.load(std::memory_order_acquire)) return false;
  const std::lock_guard<std::mutex> lock(pending_mutex_);
  for (const Pending& p : pending_) {
    if (std::memcmp(&p.participant, &participant, sizeof participant) == 0) return true;
  }
  return false;
}

bool DdsBridge::push_to_manager(const ManagerCommand& m) noexcept {
  // The command handler is the only producer; the lock keeps the queue
  // single-producer whatever calls it.
  const std::lock_guard<std::mutex> lock(manager_push_mutex_);
  return to_manager_.try_push(m);
}

void DdsBridge::serve_training() {
  for (const Daemon::TrainingOutcome& o : daemon_.finished_training()) {
    for (auto it = training_.begin(); it != training_.end();) {
      auto& names = it->waiting;
      const auto n = std::find(names.begin(), names.end(), o.network);
      if (n == names.end()) {
        ++it;
        continue;
      }
      names.erase(n);
      (o.ok ? it->done : it->failed) += o.network + ": " + o.message + "; ";
      if (names.empty()) {
        (void)in_flight_.sender(it->cmd.client, it->cmd.request_id, true);
        reply_to(it->cmd, it->sender, it->failed.empty() ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
                 "train: " + (it->failed.empty() ? it->done : it->failed));
        it = training_.erase(it);
      } else {
        reply_to(it->cmd, it->sender, handeye_REPLY_ACCEPTED, "train: " + it->done);
        ++it;
      }
    }
  }
}

void DdsBridge::serve_manager() {
  const auto now = std::chrono::steady_clock::now();
  if (e_ != nullptr && now >= next_slow_) {
    next_slow_ = now + std::chrono::seconds(1);
    write_learners();
    write_executive();
  }
  if (e_ != nullptr && now >= next_components_) {
    // The latched status follows the components' states (faults, recovery).
    next_components_ = now + std::chrono::milliseconds(100);
    std::string summary = daemon_.components_summary();
    bool changed = false;
    {
      const std::lock_guard<std::mutex> lock(components_mutex_);
      changed = summary != components_;
      if (changed) components_ = std::move(summary);
    }
    if (changed) (void)write_status("running");
  }
  serve_training();
  serve_obstacles(false);
  ManagerCommand m;
  while (e_ != nullptr && to_manager_.try_pop(m)) {
    const handeye_Command& c = m.cmd;
    auto reply = [&](handeye_ReplyKind kind, const std::string& reason) {
      if (!m.reply) return;  // a stop's cancellation: the stop is in flight, and answers
      (void)in_flight_.sender(c.client, c.request_id, true);
      reply_to(c, m.sender, kind, reason);
    };
    switch (c.kind) {
      case handeye_CMD_TRAIN: {
        TrainingJob job;
        if (c.count > 0) job.iterations = c.count;
        job.test = c.test;
        job.newest = c.samples;
        std::string refused;
        auto started = daemon_.train_networks(c.name, job, refused);
        if (!started) {
          reply(handeye_REPLY_FAILED, "train: " + started.error());
          break;
        }
        reply_to(c, m.sender, handeye_REPLY_ACCEPTED,
                 "train: " + std::to_string(job.iterations) + " iterations started on " +
                     std::to_string(started.value().size()) + " network(s)");
        training_.push_back({c, m.sender, started.value(), "", refused});
        break;
      }
      case handeye_CMD_TRAIN_CANCEL: {
        const std::vector<std::string> cancelled = daemon_.cancel_training(c.name);
        std::string names;
        for (const std::string& n : cancelled) names += (names.empty() ? "" : ", ") + n;
        reply(handeye_REPLY_DONE, cancelled.empty() ? "train cancel: no training run is going on"
                                                    : "train cancel: cancelled on " + names);
        break;
      }
      case handeye_CMD_LOAD: {
        auto r = daemon_.load_networks(c.name, c.value);
        reply(r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
              "load: " + (r ? r.value() : r.error()));
        break;
      }
      case handeye_CMD_SAVE: {
        auto r = daemon_.save_networks(c.name, c.value);
        reply(r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
              "save: " + (r ? r.value() : r.error()));
        break;
      }
      case handeye_CMD_SET_LEARNER:
      case handeye_CMD_RELOAD: {
        const Result r = c.kind == handeye_CMD_RELOAD ? daemon_.reload(c.name)
                                                      : daemon_.set_learner(c.name, c.value);
        // The components changed: the latched status says so.
        {
          const std::lock_guard<std::mutex> lock(components_mutex_);
          components_ = daemon_.components_summary();
        }
        (void)write_status("running");
        if (c.kind == handeye_CMD_RELOAD) {
          reply(r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
                r ? std::string("reload: ") + c.name + " reloaded" : "reload: " + r.message());
        } else {
          reply(r ? handeye_REPLY_DONE : handeye_REPLY_FAILED,
                r ? std::string("learner set: ") + c.name + " learns with " + c.value +
                        " (default parameters), from an empty model; train learns the stored "
                        "samples"
                  : "learner set: " + r.message());
        }
        break;
      }
      case handeye_CMD_CLEAR_OBSTACLES: {
        std::size_t n = 0;
        {
          const std::lock_guard<std::mutex> lock(obstacles_mutex_);
          n = obstacles_.estimates().size();
          obstacles_.clear();
        }
        serve_obstacles(false);
        log::info("obstacles: cleared ", n, " estimate(s), by ", c.client);
        reply(obstacles_dirty_file_ ? handeye_REPLY_FAILED : handeye_REPLY_DONE,
              obstacles_dirty_file_ ? "obstacles clear: cleared, but the map's file could not be written (the journal says why)"
                                    : "obstacles clear: " + std::to_string(n) + " estimate(s) cleared");
        break;
      }
      default:
        reply(handeye_REPLY_FAILED, "not a manager command");
        break;
    }
  }
}

void DdsBridge::load_obstacles() {
  // Manager thread, at start. A file that does not parse is kept aside
  // (never overwritten) and the map starts empty.
  if (options_.state_dir.empty()) return;
  const std::string path = options_.state_dir + "/obstacles";
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return;
  ObstacleMap read;
  if (const Result r = read_obstacles(path, read); !r) {
    const std::string aside = path + ".bad";
    std::filesystem::rename(path, aside, ec);
    log::error("obstacles: ", r.message(), "; the map starts empty",
               ec ? " (and the file could not be moved aside: " + ec.message() + ")"
                  : " (the file is kept as " + aside + ")");
    return;
  }
  const std::lock_guard<std::mutex> lock(obstacles_mutex_);
  obstacles_.assign(read.estimates());
  obstacles_saved_ = obstacles_.revision();
  log::info("obstacles: ", obstacles_.estimates().size(), " estimate(s) from ", path);
}

void DdsBridge::serve_obstacles(bool force) {
  // Manager thread: the map's file and topic follow its changes.
  handeye_Obstacles out{};
  std::string text;
  std::uint64_t revision = 0;
  ControlLoop* loop = daemon_.loop();
  {
    const std::lock_guard<std::mutex> lock(obstacles_mutex_);
    revision = obstacles_.revision();
    const bool retry = obstacles_dirty_file_ && std::chrono::steady_clock::now() >= next_obstacles_try_;
    const bool to_loop = loop != nullptr && (loop != obstacles_loop_ || revision != obstacles_in_loop_);
    if (!force && revision == obstacles_saved_ && revision == obstacles_published_ && !retry && !to_loop)
      return;
    if (to_loop) {
      // The behaviours' copy (reach plans around it), from the next cycle.
      ObstacleSet set;
      set.revision = revision;
      for (const ObstacleEstimate& e : obstacles_.estimates()) {
        if (set.count >= ObstacleSet::kMax) break;
        ObstacleSet::Capsule& c = set.items[set.count++];
        for (int k = 0; k < 3; ++k) {
          c.a[k] = e.a[static_cast<std::size_t>(k)];
          c.b[k] = e.b[static_cast<std::size_t>(k)];
        }
        c.radius = e.radius;
      }
      loop->set_obstacles(set);
      obstacles_loop_ = loop;
      obstacles_in_loop_ = revision;
    }
    if (revision != obstacles_saved_ || retry) text = format_obstacles(obstacles_);
    out.revision = revision;
    const auto& es = obstacles_.estimates();
    out.count = static_cast<std::uint32_t>(std::min<std::size_t>(es.size(), kCount<decltype(out.items)>));
    for (std::uint32_t i = 0; i < out.count; ++i) {
      const ObstacleEstimate& e = es[i];
      handeye_ObstacleEstimate& o = out.items[i];
      ddsmodel::copy(o.kind, e.kind);
      o.contacts = e.contacts;
      for (int k = 0; k < 3; ++k) {
        o.a[k] = e.a[static_cast<std::size_t>(k)];
        o.b[k] = e.b[static_cast<std::size_t>(k)];
      }
      o.radius = e.radius;
      o.first_ns = e.first_ns;
      o.last_ns = e.last_ns;
    }
  }
  if (!text.empty() && !options_.state_dir.empty()) {
    const std::string path = options_.state_dir + "/obstacles";
    if (const Result r = write_file_atomically(path, text); !r) {
      if (!obstacles_dirty_file_) log::error("obstacles: ", path, ": ", r.message(), "; tried again each second");
      obstacles_dirty_file_ = true;
      next_obstacles_try_ = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    } else {
      obstacles_dirty_file_ = false;
    }
  }
  obstacles_saved_ = revision;
  if (force || revision != obstacles_published_) {
    if (e_->obstacles_writer > 0) (void)dds_write(e_->obstacles_writer, &out);
    obstacles_published_ = revision;
  }
}

void DdsBridge::answer_now(const handeye_Command& c, handeye_ReplyKind kind,
                           const std::string& reason) noexcept {
  try {
    reply_to(c, sender_of_current_, kind, reason);
  } catch (...) {
    log::error("dds: out of memory for a reply to ", c.client);
  }
}

void DdsBridge::on_command_data() noexcept {
  // Cyclone's receive thread (the listener) or the bridge's (a backlog
  // gone, or the 100 ms check): one at a time, and a call that finds
  // another running has it take once more.
  if (!running_.load(std::memory_order_acquire)) return;
  if (command_calls_.fetch_add(1, std::memory_order_acq_rel) != 0) return;
  do {
    on_commands();
  } while (command_calls_.fetch_sub(1, std::memory_order_acq_rel) != 1);
}

void DdsBridge::on_commands() noexcept {
  // Every command is checked here at once (see on_command_data). What acts on the robot goes to the RT thread as a
  // goal (answered through its events) or sets atomics it reads; what
  // changes components goes to the manager thread.
  handeye_Command cmd;
  void* samples[1] = {&cmd};
  dds_sample_info_t info[1];
  try {
    flush_command_log();  // the count of a burst's unlogged commands, within 0.1 s of its second
  } catch (...) {
  }
  for (;;) {
    // Zeroed before each take: a bounded string is copied with its wire
    // length, so a byte after its first NUL came from the client (an
    // embedded NUL, which the router refuses).
    std::memset(&cmd, 0, sizeof cmd);
    // While replies wait for acknowledgements, commands wait in the
    // reader (keep-all, bounded: its senders are throttled).
    if (backlogged_.load(std::memory_order_acquire)) {
      commands_held_.store(true, std::memory_order_release);
      break;
    }
    if (dds_take(e_->command_reader, samples, info, 1, 1) <= 0) break;
    if (!info[0].valid_data) continue;
    const auto taken = std::chrono::steady_clock::now();
    const std::int64_t arrival = dds_time() - info[0].source_timestamp;
    if (arrival >= 0) arrival_hop_.record(arrival);
    commands_.fetch_add(1, std::memory_order_relaxed);
    try {
      const char* identity = "";
      const dds_guid_t sender = sender_of(info[0].publication_handle, identity);
      log_command(cmd, identity);
      handle(cmd, sender);
      handling_hop_.record(std::chrono::duration_cast<std::chrono::nanoseconds>(
                               std::chrono::steady_clock::now() - taken)
                               .count());
    } catch (...) {
      log::error("dds: out of memory for a command of ", cmd.client);
    }
  }
}

void DdsBridge::flush_command_log() {
  const auto now = std::chrono::steady_clock::now();
  if (now - log_window_ < std::chrono::seconds(1)) return;
  if (log_skipped_ > 0)
    log::info("dds: ", log_skipped_, " more command(s) in the last second, not logged one by one");
  log_window_ = now;
  log_lines_ = 0;
  log_skipped_ = 0;
}

void DdsBridge::log_command(const handeye_Command& cmd, const char* identity) {
  // Who asked what, for the journal: the identity access control
  // authenticated when security is on, else the client's own word. At most
  // kLoggedPerSecond lines a second; a burst beyond it is counted, and the
  // count logged when the next second begins, so that a flood of commands
  // cannot flood the journal (or block this thread on a full log pipe).
  flush_command_log();
  if (log_lines_ >= kLoggedPerSecond) {
    ++log_skipped_;
    return;
  }
  ++log_lines_;
  const char* name = command_name(kind_of(cmd));
  char client[sizeof cmd.client + 1];
  std::memcpy(client, cmd.client, sizeof cmd.client);
  client[sizeof cmd.client] = '\0';
  for (char* c = client; *c != '\0'; ++c) {
    if (static_cast<unsigned char>(*c) < 0x20 || *c == 0x7f) *c = '?';
  }
  if (!options_.identity.empty()) {
    log::info("dds: ", name != nullptr ? name : "unknown command", " request ", cmd.request_id,
              " from ", identity[0] != '\0' ? std::string("identity CN=") + identity + ",O=handeye"
                                             : std::string("an identity without a client partition"),
              " (client '", client, "')");
  } else {
    log::info("dds: ", name != nullptr ? name : "unknown command", " request ", cmd.request_id,
              " from client '", client, "' (unauthenticated: no dds.security)");
  }
}

void DdsBridge::handle(const handeye_Command& cmd, const dds_guid_t& sender) {
  sender_of_current_ = sender;
  const char* name = command_name(kind_of(cmd));
  const std::string what = name != nullptr ? name : "command";
  // A request id in flight is refused, whatever the new command is: its
  // reply would be taken for the first one's.
  if (name != nullptr && !text_problem(cmd.client, sizeof cmd.client)) {
    const std::string busy = in_flight_.in_flight_as(cmd.client, cmd.request_id);
    if (!busy.empty()) {
      answer_now(cmd, handeye_REPLY_REJECTED,
                 what + ": request id " + std::to_string(cmd.request_id) +
                     " is still in flight (" + busy + "); this one was not carried out");
      return;
    }
  }
  Routed r = route(cmd, limits_, View(*this));
  ControlLoop* loop = daemon_.loop();
  SenderId id;
  std::memcpy(id.bytes.data(), &sender, id.bytes.size());
  switch (r.route) {
    case Route::reply: answer_now(cmd, r.reply, r.reason); return;
    case Route::estop:
    case Route::estop_release:
      if (loop != nullptr) loop->estop(r.route == Route::estop);
      (void)write_status("running");  // the latched status shows the e-stop
      answer_now(cmd, r.reply, r.reason);
      return;
    case Route::manager:
      (void)in_flight_.begin(cmd.client, cmd.request_id, id, what);
      if (!push_to_manager({cmd, sender, true})) {
        (void)in_flight_.sender(cmd.client, cmd.request_id, true);
        answer_now(cmd, handeye_REPLY_REJECTED, what + ": busy, try again");
      }
      return;
    case Route::goal:
      // Every goal in flight will put events on the RT thread's queue (512):
      // past kMaxGoalsInFlight a burst is refused, so that no final event
      // (and so no reply) can be lost to a full queue.
      if (in_flight_.size() >= kMaxGoalsInFlight) {
        answer_now(cmd, handeye_REPLY_REJECTED,
                   what + ": busy (" + std::to_string(kMaxGoalsInFlight) +
                       " requests in flight), try again");
        return;
      }
      if (in_flight_.begin(cmd.client, cmd.request_id, id, what) == RequestTracker::Begin::evicted)
        log::warning("dds: more than 4096 requests in flight; the oldest is forgotten");
      if (loop == nullptr || !loop->push_goal(r.goal)) {
        (void)in_flight_.sender(cmd.client, cmd.request_id, true);
        answer_now(cmd, handeye_REPLY_REJECTED, what + ": busy, try again");
        return;
      }
      // The goal's first event comes within a cycle or two: the bridge's
      // thread looks for it at once and then often, not at its own rate.
      goal_pushed_ns_.store(std::chrono::steady_clock::now().time_since_epoch().count(),
                            std::memory_order_release);
      (void)dds_waitset_set_trigger(e_->waitset, true);
      if (r.goal.kind == GoalKind::stop) {
        // stop ends training runs too; the runs' own replies say so.
        handeye_Command cancel = cmd;
        cancel.kind = handeye_CMD_TRAIN_CANCEL;
        cancel.name[0] = '\0';
        (void)push_to_manager({cancel, sender, false});
      }
      return;
  }
}

bool DdsBridge::drain_events(int max) {
  // The daemon's own notices (a driver's fault, a reconnection) first.
  for (const Event& n : daemon_.take_notices()) {
    handeye_Event out{};
    out.kind = static_cast<handeye_EventKind>(static_cast<int>(n.kind));
    out.stamp_ns = n.stamp_ns;
    ddsmodel::copy(out.source, std::string(n.source));
    ddsmodel::copy(out.text, std::string(n.text));
    (void)dds_write(e_->events_writer, &out);
  }
  ControlLoop* loop = daemon_.loop();
  if (loop == nullptr) return false;
  Event ev;
  for (int taken = 0; taken < max; ++taken) {
    if (!loop->pop_event(ev)) return false;
    handeye_Event out{};
    ddsmodel::copy(out.client, std::string(ev.ticket.client));
    out.request_id = ev.ticket.request_id;
    out.kind = static_cast<handeye_EventKind>(static_cast<int>(ev.kind));
    out.stamp_ns = ev.stamp_ns;
    ddsmodel::copy(out.source, std::string(ev.source));
    for (int i = 0; i < 3; ++i) out.position[i] = ev.position[i];
    out.value = ev.value;
    ddsmodel::copy(out.text, std::string(ev.text));
    (void)dds_write(e_->events_writer, &out);
    if (ev.kind == EventKind::touch) contact_kind_ = "touch";
    if (ev.kind == EventKind::stall) contact_kind_ = "stall";
    if (ev.kind == EventKind::obstacle) {
      const std::lock_guard<std::mutex> lock(obstacles_mutex_);
      const std::array<double, 3> a{ev.position[0], ev.position[1], ev.position[2]};
      const std::array<double, 3> b = ev.has_end ? std::array<double, 3>{ev.end[0], ev.end[1], ev.end[2]} : a;
      const int i = obstacles_.add_segment(a, b, ev.stamp_ns, contact_kind_);
      if (i >= 0) {
        const ObstacleEstimate& o = obstacles_.estimates()[static_cast<std::size_t>(i)];
        const std::string at = log::cat("(", a[0], ", ", a[1], ", ", a[2], ")");
        const std::string where =
            ev.has_end ? log::cat(" along ", at, "-(", b[0], ", ", b[1], ", ", b[2], ")") : " at " + at;
        log::info("obstacles: a ", contact_kind_, where, " m: estimate ", i + 1, " of ",
                  obstacles_.estimates().size(), ", ", o.contacts, " contact(s), radius ", o.radius, " m");
      }
    }
    if (ev.ticket.client[0] == '\0') continue;
    // A goal's event answers its command.
    handeye_ReplyKind kind = handeye_REPLY_ACCEPTED;
    bool final = true;
    switch (ev.kind) {
      case EventKind::goal_accepted:
      case EventKind::progress: final = false; break;
      case EventKind::goal_rejected: kind = handeye_REPLY_REJECTED; break;
      case EventKind::goal_done: kind = handeye_REPLY_DONE; break;
      case EventKind::goal_failed: kind = handeye_REPLY_FAILED; break;
      default: continue;
    }
    const auto sender = in_flight_.sender(ev.ticket.client, ev.ticket.request_id, final);
    if (!sender) continue;  // not sent over DDS
    dds_guid_t guid;
    std::memcpy(&guid, sender->bytes.data(), sizeof guid);
    handeye_Command c{};
    std::memcpy(c.client, ev.ticket.client, sizeof c.client);
    c.request_id = ev.ticket.request_id;
    reply_to(c, guid, kind, ev.text);
  }
  return true;
}

void DdsBridge::write_joints() {
  ControlLoop* loop = daemon_.loop();
  JointSnapshot snap;
  if (loop == nullptr || !loop->joint_states().try_read(snap)) return;
  handeye_JointStates js{};
  js.cycle = snap.cycle;
  js.stamp_ns = snap.stamp_ns;
  js.count = std::min<std::uint32_t>(snap.count, std::size(js.position));
  for (std::uint32_t j = 0; j < js.count; ++j) {
    js.position[j] = snap.position[j];
    js.velocity[j] = snap.velocity[j];
    js.command[j] = snap.command[j];
  }
  js.estopped = snap.estopped;
  (void)dds_write(e_->joints_writer, &js);
}

void DdsBridge::write_behaviours() {
  ControlLoop* loop = daemon_.loop();
  BehaviourReport r;
  if (loop == nullptr || !loop->behaviour_report().try_read(r)) return;
  handeye_BehaviourStatus out{};
  out.cycle = r.cycle;
  out.count = std::min<std::uint32_t>(r.count, std::size(out.entries));
  for (std::uint32_t i = 0; i < out.count; ++i) {
    const BehaviourReport::Entry& e = r.entries[i];
    handeye_BehaviourEntry& o = out.entries[i];
    ddsmodel::copy(o.name, std::string(e.name));
    ddsmodel::copy(o.phase, std::string(e.phase));
    o.enabled = e.enabled;
    o.busy = e.busy;
    o.reflex = e.reflex;
    o.suspended = e.suspended;
    o.progress = e.progress;
  }
  (void)dds_write(e_->behaviours_writer, &out);
}

void DdsBridge::write_percepts() {
  ControlLoop* loop = daemon_.loop();
  PerceptSet p;
  if (loop == nullptr || !loop->percepts_out().try_read(p)) return;
  handeye_Percepts out{};
  out.frame = p.sequence;
  out.stamp_ns = p.stamp_ns;
  out.head[0] = p.head_pan;
  out.head[1] = p.head_tilt;
  out.count = static_cast<std::uint32_t>(std::clamp(p.count, 0, PerceptSet::kMax));
  out.fixated = -1;
  for (std::uint32_t i = 0; i < out.count; ++i) {
    const Percept& s = p.items[i];
    handeye_Percept& o = out.items[i];
    o.u = s.u;
    o.v = s.v;
    o.size_px = s.size_px;
    o.colour = s.colour;
    o.area = static_cast<handeye_RetinaArea>(static_cast<int>(s.area));
    o.cell = s.cell;
    o.saccade[0] = s.saccade_pan;
    o.saccade[1] = s.saccade_tilt;
    o.has_position = s.has_position;
    for (int k = 0; k < 3; ++k) {
      o.position[k] = s.position[k];
      o.position_root[k] = s.position_root[k];
    }
    o.size_m = s.size_m;
    if (s.area == RetinaArea::central && out.fixated < 0) out.fixated = static_cast<std::int32_t>(i);
  }
  if (out.count > 0) {
    out.saccade[0] = p.items[0].saccade_pan;
    out.saccade[1] = p.items[0].saccade_tilt;
  }
  out.hand_found = p.hand.found;
  out.hand[0] = p.hand.u;
  out.hand[1] = p.hand.v;
  (void)dds_write(e_->percepts_writer, &out);
}

void DdsBridge::write_camera() {
  if (e_->camera_writer <= 0 || options_.image_rate_hz <= 0) return;
  const auto now = std::chrono::steady_clock::now();
  if (now >= next_camera_check_) {
    // Drawn only while someone looks: a matched reader.
    next_camera_check_ = now + std::chrono::milliseconds(200);
    dds_publication_matched_status_t st{};
    const bool wanted = dds_get_publication_matched_status(e_->camera_writer, &st) == DDS_RETCODE_OK &&
                        st.current_count > 0;
    if (wanted != image_wanted_) {
      image_wanted_ = wanted;
      daemon_.images().want(wanted ? 1.0 / options_.image_rate_hz : 0.0, options_.image_quality);
    }
  }
  if (!image_wanted_ || !daemon_.images().take(image_, image_.sequence)) return;
  handeye_CameraImage out{};
  out.frame = image_.frame;
  out.stamp_ns = image_.stamp_ns;
  out.head[0] = image_.head_pan;
  out.head[1] = image_.head_tilt;
  out.width = static_cast<std::uint32_t>(image_.width);
  out.height = static_cast<std::uint32_t>(image_.height);
  ddsmodel::copy(out.encoding, "jpeg");
  out.draw_us = image_.draw_us;
  for (int i = 0; i < 12; ++i) out.camera_in_root[i] = image_.camera_in_root[static_cast<std::size_t>(i)];
  for (int i = 0; i < 4; ++i) out.intrinsics[i] = image_.intrinsics[static_cast<std::size_t>(i)];
  if (image_.jpeg.size() > 4194304) return;  // beyond the IDL's bound: never at 1024 x 768
  out.data._buffer = image_.jpeg.data();
  out.data._length = static_cast<std::uint32_t>(image_.jpeg.size());
  out.data._maximum = out.data._length;
  out.data._release = false;
  (void)dds_write(e_->camera_writer, &out);
}

void DdsBridge::write_learners() {
  const auto now_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                          std::chrono::steady_clock::now().time_since_epoch())
                          .count();
  for (const std::string& name : daemon_.network_names()) {
    handeye_LearnerStatus out{};
    ddsmodel::copy(out.network, name);
    if (ManagedComponent* mc = daemon_.component(name)) {
      ddsmodel::copy(out.plugin, mc->spec().plugin);
    }
    out.stamp_ns = now_ns;
    if (Trainer* t = daemon_.trainer(name)) {
      out.active = true;
      const TrainerCounters c = t->counters();
      out.trained = c.updated;
      out.dropped = c.dropped;
      out.recent_error = t->recent_error();
      out.stored = t->stored();
      out.training_progress = t->training_progress();
      if (const auto map = t->latest()) {
        const LearnerStats st = map->stats();
        out.samples = st.samples;
        out.outputs = static_cast<std::uint32_t>(
            std::min<std::size_t>(st.local_models.size(), std::size(out.local_models)));
        for (std::uint32_t i = 0; i < out.outputs; ++i) out.local_models[i] =
            static_cast<std::uint32_t>(st.local_models[i]);
      }
    }
    (void)dds_write(e_->learners_writer, &out);
  }
}

void DdsBridge::write_executive() {
  const Executive& x = daemon_.executive();
  handeye_ExecutiveStats out{};
  out.cycles = x.cycles();
  out.overruns = x.overruns();
  out.missed_deadlines = x.missed_deadlines();
  out.period_us = static_cast<double>(x.period_ns()) / 1e3;
  auto three = [](const Histogram& h, double (&dst)[3]) {
    const LatencySummary s = h.summary();
    dst[0] = s.p50_us;
    dst[1] = s.p99_us;
    dst[2] = s.max_us;
  };
  three(x.period_seen(), out.period_seen_us);
  three(x.wake_latency(), out.wake_latency_us);
  three(x.cycle_time(), out.cycle_us);
  out.count = static_cast<std::uint32_t>(std::min<std::size_t>(x.task_count(), std::size(out.tasks)));
  for (std::uint32_t i = 0; i < out.count; ++i) {
    ddsmodel::copy(out.tasks[i].name, x.task_name(i));
    out.tasks[i].every = x.task_every(i);
    out.tasks[i].runs = x.task_runs(i);
    three(x.task_exec_time(i), out.tasks[i].exec_us);
  }
  (void)dds_write(e_->executive_writer, &out);
}

void DdsBridge::run() {
  using clock = std::chrono::steady_clock;
  const auto joint_period =
      options_.joint_rate_hz > 0
          ? std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / options_.joint_rate_hz))
          : std::chrono::nanoseconds(0);
  auto next_joints = clock::now();
  auto next_behaviours = clock::now();
  auto next_strangers = clock::now();
  auto next_commands = clock::now();
  bool backlog = false;
  while (running_.load(std::memory_order_acquire)) {
    // With events left over, no wait: only as long as the joint states allow.
    dds_duration_t wait = DDS_MSECS(10);
    if (backlog) wait = 0;
    if (joint_period.count() > 0) {
      wait = std::min<dds_duration_t>(
          wait, std::max<dds_duration_t>(
                    0, std::chrono::duration_cast<std::chrono::nanoseconds>(next_joints - clock::now())
                           .count()));
    }
    // For a while after a goal went to the RT thread, its events are looked
    // for every kGoalPoll (the RT thread makes no system call to say so).
    const auto since_goal = std::chrono::nanoseconds(
        clock::now().time_since_epoch().count() - goal_pushed_ns_.load(std::memory_order_acquire));
    if (since_goal < kGoalWatch) wait = std::min<dds_duration_t>(wait, kGoalPoll.count());
    // A backlog of replies is sent again every millisecond.
    if (backlogged_.load(std::memory_order_acquire)) wait = std::min<dds_duration_t>(wait, DDS_MSECS(1));
    dds_attach_t fired[1];
    if (wait > 0) (void)dds_waitset_wait(e_->waitset, fired, 1, wait);
    if (running_.load(std::memory_order_acquire)) (void)dds_waitset_set_trigger(e_->waitset, false);
    // The state topics first, at their rates, whatever the commands do: a
    // burst of goals is answered in batches between them.
    if (joint_period.count() > 0 && clock::now() >= next_joints) {
      next_joints += joint_period;
      if (clock::now() > next_joints)
        next_joints = clock::now() + joint_period;  // no bursts after a stall
      write_joints();
    }
    // Replies whose client's reader had not been matched yet.
    if (have_pending_.load(std::memory_order_acquire)) send_pending();
    // Commands left in the reader behind a backlog now gone; and every
    // 100 ms, any that came before the listener could take them.
    if (!backlogged_.load(std::memory_order_acquire) &&
        (commands_held_.exchange(false, std::memory_order_acq_rel) || clock::now() >= next_commands)) {
      next_commands = clock::now() + std::chrono::milliseconds(100);
      on_command_data();
    }
    backlog = drain_events(64);
    write_percepts();
    write_camera();
    if (clock::now() >= next_behaviours) {
      next_behaviours = clock::now() + std::chrono::milliseconds(100);
      write_behaviours();
    }
    if (clock::now() >= next_strangers) {
      next_strangers = clock::now() + std::chrono::seconds(1);
      try {
        check_strangers();
      } catch (...) {
      }
    }
  }
}

}  // namespace handeye
