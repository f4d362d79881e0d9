// handeye::client on Cyclone DDS: one participant, the data model's readers
// and writer (idl/handeye_dds.hpp), and a thread of the client's own that
// takes replies, events, joint states and percepts from one waitset, sends
// the commands whose daemon has been discovered, and ends those whose
// first reply did not come in time.
#include "handeye/client.hpp"

#include <dds/dds.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "handeye.h"
#include "handeye_dds.hpp"

namespace handeye::client {

namespace m = ddsmodel;
using Clock = std::chrono::steady_clock;

Command Command::reach(double x, double y, double z, double tolerance_m, double timeout_s) {
  Command c;
  c.kind = Kind::reach;
  c.target = {x, y, z};
  c.tolerance = tolerance_m;
  c.timeout_s = timeout_s;
  return c;
}

Command Command::move(std::vector<std::pair<std::string, double>> joints, double timeout_s) {
  Command c;
  c.kind = Kind::move;
  c.joints = std::move(joints);
  c.timeout_s = timeout_s;
  return c;
}

Command Command::simple(Kind kind) {
  Command c;
  c.kind = kind;
  return c;
}

Command Command::babble(std::uint32_t movements, std::uint64_t seed, bool fixations_only) {
  Command c;
  c.kind = Kind::babble;
  c.count = movements;
  c.seed = seed;
  c.fixations_only = fixations_only;
  return c;
}

namespace {

constexpr const char* kAreas[] = {"central", "inner", "outer", "outside"};

std::string default_config() {
  if (const char* e = std::getenv("HANDEYE_DDS_CONFIG")) return e;
  return HANDEYE_CLIENT_SYSCONF_DIR "/cyclonedds.xml";
}

bool read_text(const std::string& path, std::string& out) {
  std::ifstream f(path);
  if (!f) return false;
  std::ostringstream s;
  s << f.rdbuf();
  out = s.str();
  return true;
}

handeye_Command to_idl(const Command& c) {
  handeye_Command out{};
  out.kind = static_cast<handeye_CommandKind>(static_cast<int>(c.kind));
  for (int i = 0; i < 3; ++i) out.target[i] = c.target[static_cast<std::size_t>(i)];
  out.tolerance = c.tolerance;
  out.timeout_s = c.timeout_s;
  out.count = c.count;
  out.test = c.test;
  out.samples = c.samples;
  m::copy(out.name, c.name);
  m::copy(out.value, c.value);
  out.joint_count = static_cast<std::uint32_t>(c.joints.size());  // the daemon refuses > 8
  for (std::size_t i = 0; i < c.joints.size() && i < 8; ++i) {
    m::copy(out.joints[i], c.joints[i].first);
    out.positions[i] = c.joints[i].second;
  }
  out.seed = c.seed;
  out.fixations_only = c.fixations_only;
  return out;
}

Event from_idl(const handeye_Event& e) {
  Event out;
  out.kind = static_cast<Event::Kind>(static_cast<int>(e.kind));
  out.client = e.client;
  out.source = e.source;
  out.text = e.text;
  out.request_id = e.request_id;
  out.stamp_ns = e.stamp_ns;
  out.position = {e.position[0], e.position[1], e.position[2]};
  out.value = e.value;
  return out;
}

JointStates from_idl(const handeye_JointStates& j) {
  JointStates out;
  out.cycle = j.cycle;
  out.stamp_ns = j.stamp_ns;
  const std::size_t n = std::min<std::size_t>(j.count, 16);
  out.position.assign(j.position, j.position + n);
  out.velocity.assign(j.velocity, j.velocity + n);
  out.command.assign(j.command, j.command + n);
  out.estopped = j.estopped;
  return out;
}

Behaviours from_idl(const handeye_BehaviourStatus& s) {
  Behaviours out;
  out.cycle = s.cycle;
  for (std::uint32_t i = 0; i < s.count && i < 16; ++i) {
    const handeye_BehaviourEntry& e = s.entries[i];
    out.entries.push_back({std::string(e.name, strnlen(e.name, sizeof e.name)),
                           std::string(e.phase, strnlen(e.phase, sizeof e.phase)), e.enabled, e.busy, e.reflex,
                           e.suspended, e.progress});
  }
  return out;
}

Learner from_idl(const handeye_LearnerStatus& s) {
  Learner out;
  out.network = std::string(s.network, strnlen(s.network, sizeof s.network));
  out.plugin = std::string(s.plugin, strnlen(s.plugin, sizeof s.plugin));
  out.active = s.active;
  out.samples = s.samples;
  out.trained = s.trained;
  out.dropped = s.dropped;
  out.stored = s.stored;
  for (std::uint32_t i = 0; i < s.outputs && i < 8; ++i) out.local_models.push_back(s.local_models[i]);
  out.recent_error = s.recent_error;
  out.training_progress = s.training_progress;
  out.stamp_ns = s.stamp_ns;
  return out;
}

Percepts from_idl(const handeye_Percepts& p) {
  Percepts out;
  out.frame = p.frame;
  out.stamp_ns = p.stamp_ns;
  out.head = {p.head[0], p.head[1]};
  for (std::uint32_t i = 0; i < p.count && i < 8; ++i) {
    const handeye_Percept& q = p.items[i];
    Percepts::Item it;
    it.u = q.u;
    it.v = q.v;
    it.size_px = q.size_px;
    it.size_m = q.size_m;
    it.colour = q.colour;
    const int a = static_cast<int>(q.area);
    it.area = a >= 0 && a < 4 ? kAreas[a] : "?";
    it.cell = q.cell;
    it.saccade = {q.saccade[0], q.saccade[1]};
    it.has_position = q.has_position;
    it.position = {q.position[0], q.position[1], q.position[2]};
    it.position_root = {q.position_root[0], q.position_root[1], q.position_root[2]};
    out.items.push_back(it);
  }
  out.fixated = p.fixated;
  out.saccade = {p.saccade[0], p.saccade[1]};
  out.hand_found = p.hand_found;
  out.hand = {p.hand[0], p.hand[1]};
  return out;
}

}  // namespace

struct Client::Impl {
  Options options;
  m::Identity identity;
  std::string error, name;
  Client::Failure failure = Client::Failure::none;
  dds_entity_t domain = 0, participant = 0, command_writer = 0, reply_reader = 0,
               status_reader = 0, joints_reader = 0, events_reader = 0, percepts_reader = 0,
               obstacles_reader = 0, waitset = 0, subscriber = 0, behaviours_reader = 0,
               learners_reader = 0;
  dds_entity_t camera_reader = 0;  // while camera_subs is not empty (under batch and mutex)
  std::string command_refused;  // why no command can be sent (DDS Security), "" if they can

  struct Pending {
    handeye_Command cmd{};
    Progress progress;
    std::promise<Outcome> promise;
    Clock::time_point deadline;  // for the daemon's discovery, then for its first reply
    Clock::duration timeout{};
    bool sent = false, accepted = false;
  };
  std::mutex mutex;
  std::condition_variable changed;  // a new joint state (joints() waits on it)
  std::map<std::uint64_t, Pending> pending;
  std::uint64_t next_request = 0;
  std::optional<JointStates> latest_joints;
  std::uint64_t next_subscription = 1;
  std::map<std::uint64_t, std::function<void(const JointStates&)>> joint_subs;
  std::map<std::uint64_t, std::function<void(const Event&)>> event_subs;
  std::map<std::uint64_t, std::function<void(const Percepts&)>> percept_subs;
  std::map<std::uint64_t, std::function<void(const CameraImage&)>> camera_subs;
  std::map<std::uint64_t, std::function<void(const Behaviours&)>> behaviour_subs;
  std::map<std::uint64_t, std::function<void(const Learner&)>> learner_subs;
  std::atomic<bool> running{false};
  std::thread thread;
  // Held by the client's thread while it collects and runs one batch of
  // callbacks: a subscription's destructor takes it too, so that no
  // callback of it runs once the destructor has returned.
  std::mutex batch;

  bool open();
  void run();
  void take_replies(std::vector<std::function<void()>>& calls);
  void take_events(std::vector<std::function<void()>>& calls);
  void take_joints(std::vector<std::function<void()>>& calls);
  void take_percepts(std::vector<std::function<void()>>& calls);
  void take_camera(std::vector<std::function<void()>>& calls);
  void take_behaviours(std::vector<std::function<void()>>& calls);
  void take_learners(std::vector<std::function<void()>>& calls);
  void tick();
  bool daemon_matched() const;
  void unsubscribe(std::uint64_t id);
  /// A callback into one of the maps above; its subscription's id.
  template <typename Map, typename F>
  std::uint64_t subscribe(Map& subs, F f) {
    const std::lock_guard<std::mutex> lock(mutex);
    const std::uint64_t id = next_subscription++;
    subs[id] = std::move(f);
    return id;
  }
};

bool Client::Impl::open() {
  const std::string config = options.config_file.empty() ? default_config() : options.config_file;
  std::string xml;
  if (!read_text(config, xml)) {
    error = "DDS configuration " + config + ": cannot be read";
    failure = Client::Failure::options;
    return false;
  }
  std::string id_text = options.identity;
  if (id_text.empty() && std::getenv("HANDEYE_DDS_IDENTITY") != nullptr)
    id_text = std::getenv("HANDEYE_DDS_IDENTITY");
  failure = Client::Failure::options;  // until DDS is asked
  if (!id_text.empty() &&
      (!m::parse_identity(id_text, identity, error) || !m::check_identity(identity, error)))
    return false;
  if (options.domain > 232) {
    error = "domain " + std::to_string(options.domain) + " is not in [0, 232]";
    return false;
  }
  name = options.name;
  if (name.empty()) {
    char host[64] = "host";
    gethostname(host, sizeof host - 1);
    name = "client-" + std::to_string(getpid()) + "@" + host;
  }
  if (name.size() > 48) {
    error = "client name '" + name + "' is longer than 48 characters";
    return false;
  }
  failure = Client::Failure::dds;  // from here on, DDS refuses
  domain = dds_create_domain(options.domain, xml.c_str());
  if (domain < 0) {
    error = "DDS refused the configuration " + config + ": " + dds_strretcode(domain);
    return false;
  }
  participant = m::participant(options.domain, identity);
  if (participant < 0) {
    error = identity.empty() ? std::string("DDS: ") + dds_strretcode(participant)
                             : "DDS Security refused identity " + identity.dir + "/" + identity.name +
                                   " (" + dds_strretcode(participant) +
                                   "): its certificate or permissions are not valid now, or not "
                                   "signed by " + identity.dir + "/ca.pem";
    return false;
  }
  const dds_entity_t sub = m::subscriber(participant);
  subscriber = sub;
  const dds_entity_t pub = m::publisher(participant, m::command_partition(m::kPartition, identity));
  status_reader = m::reader(sub, m::create_topic(participant, m::Topic::status), m::Topic::status);
  if (status_reader < 0) {
    error = std::string("DDS: the status cannot be read: ") + dds_strretcode(status_reader);
    return false;
  }
  joints_reader = m::reader(sub, m::create_topic(participant, m::Topic::joints), m::Topic::joints);
  events_reader = m::reader(sub, m::create_topic(participant, m::Topic::events), m::Topic::events);
  percepts_reader =
      m::reader(sub, m::create_topic(participant, m::Topic::percepts), m::Topic::percepts);
  behaviours_reader =
      m::reader(sub, m::create_topic(participant, m::Topic::behaviours), m::Topic::behaviours);
  learners_reader = m::reader(sub, m::create_topic(participant, m::Topic::learners), m::Topic::learners);
  // Not fatal: an identity made before data model 7 may not read it.
  obstacles_reader =
      m::reader(sub, m::create_topic(participant, m::Topic::obstacles), m::Topic::obstacles);
  // Access control refuses what the identity's permissions do not grant:
  // an observer has no command writer (nor reply reader), and says so.
  const dds_entity_t command_topic = m::create_topic(participant, m::Topic::command);
  command_writer = command_topic < 0 ? command_topic : m::writer(pub, command_topic, m::Topic::command);
  if (command_writer >= 0)
    reply_reader = m::reader(sub, m::create_topic(participant, m::Topic::reply), m::Topic::reply);
  if (command_writer < 0 || reply_reader < 0) {
    const dds_return_t rc = command_writer < 0 ? command_writer : reply_reader;
    command_refused = (identity.empty() ? std::string("DDS") : "identity " + identity.name) +
                      " may not send commands: " + dds_strretcode(rc);
  }
  waitset = dds_create_waitset(participant);
  if (waitset < 0) {
    error = std::string("DDS: waitset: ") + dds_strretcode(waitset);
    return false;
  }
  dds_waitset_attach(waitset, waitset, 0);
  for (dds_entity_t r : {reply_reader, events_reader, joints_reader, percepts_reader, behaviours_reader,
                         learners_reader}) {
    if (r > 0) {
      const dds_entity_t cond = dds_create_readcondition(r, DDS_ANY_STATE);
      if (cond > 0) dds_waitset_attach(waitset, cond, r);
    }
  }
  running = true;
  thread = std::thread([this] { run(); });
  return true;
}

bool Client::Impl::daemon_matched() const {
  dds_publication_matched_status_t pm{};
  dds_subscription_matched_status_t sm{};
  return command_writer > 0 && reply_reader > 0 &&
         dds_get_publication_matched_status(command_writer, &pm) == DDS_RETCODE_OK &&
         pm.current_count > 0 &&
         dds_get_subscription_matched_status(reply_reader, &sm) == DDS_RETCODE_OK &&
         sm.current_count > 0;
}

void Client::Impl::run() {
  std::vector<std::function<void()>> calls;
  while (running.load()) {
    dds_attach_t fired[8];
    (void)dds_waitset_wait(waitset, fired, 8, DDS_MSECS(5));
    (void)dds_waitset_set_trigger(waitset, false);  // send()'s wake-up, taken
    const std::lock_guard<std::mutex> running_batch(batch);
    calls.clear();
    take_replies(calls);
    take_events(calls);
    take_joints(calls);
    take_percepts(calls);
    take_camera(calls);
    take_behaviours(calls);
    take_learners(calls);
    tick();
    for (auto& f : calls) f();  // outside the state's lock, on this thread
  }
}

void Client::Impl::take_replies(std::vector<std::function<void()>>& calls) {
  if (reply_reader <= 0) return;
  handeye_Reply r{};
  void* samples[1] = {&r};
  dds_sample_info_t info[1];
  while (dds_take(reply_reader, samples, info, 1, 1) > 0) {
    // reused_id: a refusal of another command under an id of ours in
    // flight (this library never reuses one): not about our request.
    if (!info[0].valid_data || name != r.client || r.reused_id) continue;
    const std::lock_guard<std::mutex> lock(mutex);
    auto it = pending.find(r.request_id);
    if (it == pending.end() || r.command_kind != it->second.cmd.kind) continue;
    Pending& p = it->second;
    const std::string reason = r.reason;
    if (r.kind == handeye_REPLY_ACCEPTED) {
      p.accepted = true;
      if (p.progress.accepted) calls.push_back([f = p.progress.accepted, reason] { f(reason); });
      continue;
    }
    const Outcome o{r.kind == handeye_REPLY_DONE       ? Outcome::Kind::done
                    : r.kind == handeye_REPLY_REJECTED ? Outcome::Kind::rejected
                                                       : Outcome::Kind::failed,
                    reason};
    p.promise.set_value(o);
    pending.erase(it);
  }
}

namespace {

// Takes every valid sample of `reader` (generated type Idl), converts it,
// and hands it to `each` under the lock.
template <typename Idl, typename Each>
void take_each(dds_entity_t reader, std::mutex& mutex, Each each) {
  if (reader <= 0) return;
  Idl sample{};
  void* samples[1] = {&sample};
  dds_sample_info_t info[1];
  while (dds_take(reader, samples, info, 1, 1) > 0) {
    if (!info[0].valid_data) continue;
    const auto converted = from_idl(sample);
    const std::lock_guard<std::mutex> lock(mutex);
    each(converted);
  }
}

}  // namespace

void Client::Impl::take_events(std::vector<std::function<void()>>& calls) {
  take_each<handeye_Event>(events_reader, mutex, [&](const Event& ev) {
    for (const auto& [id, f] : event_subs) calls.push_back([f = f, ev] { f(ev); });
    if (ev.client == name) {
      auto it = pending.find(ev.request_id);
      if (it != pending.end() && it->second.progress.event)
        calls.push_back([f = it->second.progress.event, ev] { f(ev); });
    }
  });
}

void Client::Impl::take_joints(std::vector<std::function<void()>>& calls) {
  take_each<handeye_JointStates>(joints_reader, mutex, [&](const JointStates& js) {
    latest_joints = js;
    for (const auto& [id, f] : joint_subs) calls.push_back([f = f, js] { f(js); });
    changed.notify_all();
  });
}

void Client::Impl::take_percepts(std::vector<std::function<void()>>& calls) {
  take_each<handeye_Percepts>(percepts_reader, mutex, [&](const Percepts& ps) {
    for (const auto& [id, f] : percept_subs) calls.push_back([f = f, ps] { f(ps); });
  });
}

void Client::Impl::take_behaviours(std::vector<std::function<void()>>& calls) {
  take_each<handeye_BehaviourStatus>(behaviours_reader, mutex, [&](const Behaviours& b) {
    for (const auto& [id, f] : behaviour_subs) calls.push_back([f = f, b] { f(b); });
  });
}

void Client::Impl::take_learners(std::vector<std::function<void()>>& calls) {
  take_each<handeye_LearnerStatus>(learners_reader, mutex, [&](const Learner& l) {
    for (const auto& [id, f] : learner_subs) calls.push_back([f = f, l] { f(l); });
  });
}

void Client::Impl::take_camera(std::vector<std::function<void()>>& calls) {
  // The run thread holds `batch`, as on_camera and unsubscribe do to
  // create and delete the reader.
  if (camera_reader <= 0) return;
  void* samples[1] = {nullptr};
  dds_sample_info_t info[1];
  while (dds_take(camera_reader, samples, info, 1, 1) > 0) {
    if (info[0].valid_data) {
      const auto* c = static_cast<const handeye_CameraImage*>(samples[0]);
      CameraImage img;
      img.frame = c->frame;
      img.stamp_ns = c->stamp_ns;
      img.head = {c->head[0], c->head[1]};
      img.width = c->width;
      img.height = c->height;
      img.encoding = std::string(c->encoding, strnlen(c->encoding, sizeof c->encoding));
      img.draw_us = c->draw_us;
      for (int i = 0; i < 12; ++i) img.camera_in_root[static_cast<std::size_t>(i)] = c->camera_in_root[i];
      for (int i = 0; i < 4; ++i) img.intrinsics[static_cast<std::size_t>(i)] = c->intrinsics[i];
      img.data.assign(c->data._buffer, c->data._buffer + c->data._length);
      const std::lock_guard<std::mutex> lock(mutex);
      for (const auto& [id, f] : camera_subs) calls.push_back([f = f, img] { f(img); });
    }
    (void)dds_return_loan(camera_reader, samples, 1);
    samples[0] = nullptr;
  }
}

void Client::Impl::tick() {
  const auto now = Clock::now();
  bool checked = false, matched = false;
  const std::lock_guard<std::mutex> lock(mutex);
  for (auto it = pending.begin(); it != pending.end();) {
    Pending& p = it->second;
    if (!checked) {
      matched = daemon_matched();
      checked = true;
    }
    if (!p.sent && matched) {
      // Sent once the daemon's command reader and reply writer both match:
      // a reply cannot pass this client by.
      p.sent = dds_write(command_writer, &p.cmd) >= 0;
      p.deadline = now + p.timeout;
      if (!p.sent) {
        p.promise.set_value({Outcome::Kind::failed, "the command could not be sent"});
        it = pending.erase(it);
        continue;
      }
    }
    const bool gone = p.accepted && !matched;
    if ((!p.accepted && now > p.deadline) || gone) {
      // (Sent and not answered: the daemon may have taken the command and
      // be slow to reply; the reason says so, the kind stays no_daemon.)
      p.promise.set_value({Outcome::Kind::no_daemon,
                           gone     ? "the daemon went away after accepting"
                           : p.sent ? "no reply on domain " + std::to_string(options.domain) +
                                          " after the command was sent; the daemon may have started it"
                                    : "no daemon answered on domain " + std::to_string(options.domain)});
      it = pending.erase(it);
      continue;
    }
    ++it;
  }
}

void Client::Impl::unsubscribe(std::uint64_t id) {
  bool camera = false;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    joint_subs.erase(id);
    event_subs.erase(id);
    percept_subs.erase(id);
    behaviour_subs.erase(id);
    learner_subs.erase(id);
    camera = camera_subs.count(id) != 0;
  }
  if (camera) {
    // The last camera subscription takes the reader with it: the daemon
    // stops drawing. Under `batch` (held already when a callback drops its
    // own subscription on the client's thread).
    std::unique_lock<std::mutex> wait(batch, std::defer_lock);
    if (std::this_thread::get_id() != thread.get_id()) wait.lock();
    const std::lock_guard<std::mutex> lock(mutex);
    camera_subs.erase(id);
    if (camera_subs.empty() && camera_reader > 0) {
      (void)dds_delete(camera_reader);
      camera_reader = 0;
    }
    return;
  }
  // A batch that took the callback before the erase ends first (unless this
  // is that batch: a callback that drops its own subscription).
  if (std::this_thread::get_id() != thread.get_id()) {
    const std::lock_guard<std::mutex> wait(batch);
  }
}

Client::Client(Options options) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  if (!impl_->open() && impl_->domain > 0) {
    dds_delete(impl_->domain);
    impl_->domain = 0;
  }
}

Client::~Client() {
  if (impl_->running.exchange(false)) {
    dds_waitset_set_trigger(impl_->waitset, true);
    impl_->thread.join();
  }
  {
    const std::lock_guard<std::mutex> lock(impl_->mutex);
    for (auto& [id, p] : impl_->pending)
      p.promise.set_value({Outcome::Kind::no_daemon, "the client was closed"});
    impl_->pending.clear();
  }
  if (impl_->domain > 0) dds_delete(impl_->domain);
}

bool Client::connected() const noexcept { return impl_->running.load(); }
const std::string& Client::error() const noexcept { return impl_->error; }
Client::Failure Client::failure() const noexcept {
  return impl_->running.load() ? Failure::none : impl_->failure;
}
const std::string& Client::name() const noexcept { return impl_->name; }

std::optional<Status> Client::status(double timeout_s) {
  if (!connected()) return std::nullopt;
  handeye_DaemonStatus st{};
  void* samples[1] = {&st};
  dds_sample_info_t info[1];
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  do {
    // read, not take: the latched sample stays for the next call.
    if (dds_read(impl_->status_reader, samples, info, 1, 1) > 0 && info[0].valid_data) {
      Status s;
      s.data_model_version = st.data_model_version;
      s.version = st.version;
      s.state = st.state;
      s.components = st.components;
      s.config_digest = st.config_digest;
      s.state_dir = st.state_dir;
      s.started_ns = st.started_ns;
      s.estopped = st.estopped;
      for (std::uint32_t i = 0; i < st.joint_count && i < 16; ++i) {
        s.joint_names.emplace_back(st.joint_names[i], strnlen(st.joint_names[i], sizeof st.joint_names[i]));
        s.joint_min.push_back(st.joint_min[i]);
        s.joint_max.push_back(st.joint_max[i]);
      }
      return s;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  } while (Clock::now() < end);
  return std::nullopt;
}

std::optional<Obstacles> Client::obstacles(double timeout_s) {
  if (!connected() || impl_->obstacles_reader <= 0) return std::nullopt;
  auto st = std::make_unique<handeye_Obstacles>();  // 32 estimates: not on the stack
  void* samples[1] = {st.get()};
  dds_sample_info_t info[1];
  const auto end = Clock::now() + std::chrono::duration<double>(timeout_s);
  do {
    // read, not take: the latched sample stays for the next call.
    if (dds_read(impl_->obstacles_reader, samples, info, 1, 1) > 0 && info[0].valid_data) {
      Obstacles out;
      out.revision = st->revision;
      const std::uint32_t n = std::min<std::uint32_t>(st->count, 32);
      for (std::uint32_t i = 0; i < n; ++i) {
        const handeye_ObstacleEstimate& e = st->items[i];
        Obstacles::Estimate x;
        x.kind = std::string(e.kind, strnlen(e.kind, sizeof e.kind));
        x.contacts = e.contacts;
        x.a = {e.a[0], e.a[1], e.a[2]};
        x.b = {e.b[0], e.b[1], e.b[2]};
        x.radius = e.radius;
        x.first_ns = e.first_ns;
        x.last_ns = e.last_ns;
        out.estimates.push_back(std::move(x));
      }
      return out;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  } while (Clock::now() < end);
  return std::nullopt;
}

std::optional<JointStates> Client::joints(double timeout_s) {
  if (!connected()) return std::nullopt;
  std::unique_lock<std::mutex> lock(impl_->mutex);
  impl_->latest_joints.reset();
  impl_->changed.wait_for(lock, std::chrono::duration<double>(timeout_s),
                          [&] { return impl_->latest_joints.has_value(); });
  return impl_->latest_joints;
}

Client::Subscription::~Subscription() { impl_->unsubscribe(id_); }

std::unique_ptr<Client::Subscription> Client::on_joints(std::function<void(const JointStates&)> f) {
  return std::unique_ptr<Subscription>(new Subscription(impl_.get(), impl_->subscribe(impl_->joint_subs, std::move(f))));
}

std::unique_ptr<Client::Subscription> Client::on_events(std::function<void(const Event&)> f) {
  return std::unique_ptr<Subscription>(new Subscription(impl_.get(), impl_->subscribe(impl_->event_subs, std::move(f))));
}

std::unique_ptr<Client::Subscription> Client::on_percepts(std::function<void(const Percepts&)> f) {
  return std::unique_ptr<Subscription>(new Subscription(impl_.get(), impl_->subscribe(impl_->percept_subs, std::move(f))));
}

std::unique_ptr<Client::Subscription> Client::on_behaviours(std::function<void(const Behaviours&)> f) {
  return std::unique_ptr<Subscription>(new Subscription(impl_.get(), impl_->subscribe(impl_->behaviour_subs, std::move(f))));
}

std::unique_ptr<Client::Subscription> Client::on_learners(std::function<void(const Learner&)> f) {
  return std::unique_ptr<Subscription>(new Subscription(impl_.get(), impl_->subscribe(impl_->learner_subs, std::move(f))));
}

std::unique_ptr<Client::Subscription> Client::on_camera(std::function<void(const CameraImage&)> f) {
  const std::lock_guard<std::mutex> running_batch(impl_->batch);
  const std::lock_guard<std::mutex> lock(impl_->mutex);
  if (impl_->camera_reader <= 0 && impl_->subscriber > 0) {
    // Not fatal: an identity made before data model 8 may not read it.
    const dds_entity_t topic = m::create_topic(impl_->participant, m::Topic::camera);
    impl_->camera_reader = topic < 0 ? topic : m::reader(impl_->subscriber, topic, m::Topic::camera);
  }
  const std::uint64_t id = impl_->next_subscription++;
  impl_->camera_subs[id] = std::move(f);
  return std::unique_ptr<Subscription>(new Subscription(impl_.get(), id));
}

std::future<Outcome> Client::send(const Command& c, Progress progress, double first_reply_timeout_s) {
  std::promise<Outcome> ready;
  if (!connected()) {
    ready.set_value({Outcome::Kind::no_daemon, "not connected: " + impl_->error});
    return ready.get_future();
  }
  if (!impl_->command_refused.empty()) {
    ready.set_value({Outcome::Kind::not_allowed, impl_->command_refused});
    return ready.get_future();
  }
  const std::lock_guard<std::mutex> lock(impl_->mutex);
  // Unique per client while in flight: the clock at the first send, then
  // counting up (a restarted client starts past its predecessor's ids).
  if (impl_->next_request == 0)
    impl_->next_request = static_cast<std::uint64_t>(Clock::now().time_since_epoch().count());
  const std::uint64_t id = impl_->next_request++;
  Impl::Pending& p = impl_->pending[id];
  p.cmd = to_idl(c);
  m::copy(p.cmd.client, impl_->name);
  p.cmd.request_id = id;
  p.progress = std::move(progress);
  p.timeout = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(first_reply_timeout_s));
  p.deadline = Clock::now() + p.timeout;
  std::future<Outcome> f = p.promise.get_future();
  (void)dds_waitset_set_trigger(impl_->waitset, true);  // sent by the client's thread at once
  return f;
}

Outcome Client::call(const Command& c, Progress progress, double first_reply_timeout_s) {
  return send(c, std::move(progress), first_reply_timeout_s).get();
}

}  // namespace handeye::client
