#include "client.hpp"

#include <unistd.h>

#include <thread>

#include "handeye_dds.hpp"

namespace handeye::experiment {

namespace m = ddsmodel;

Client::~Client() {
  if (domain_ > 0) dds_delete(domain_);
}

bool Client::open(std::uint32_t domain, const std::string& xml, std::string& error,
                  const ddsmodel::Identity& identity) {
  domain_ = dds_create_domain(domain, xml.c_str());
  if (domain_ < 0) {
    error = std::string("dds: create domain: ") + dds_strretcode(domain_);
    return false;
  }
  participant_ = m::participant(domain, identity);
  if (participant_ < 0) {
    error = std::string("dds: create participant") +
            (identity.empty() ? "" : " (DDS Security refused identity " + identity.dir + "/" + identity.name + ")") +
            ": " + dds_strretcode(participant_);
    return false;
  }
  // Commands in the identity's own partition (ddsmodel::command_partition).
  const dds_entity_t pub = m::publisher(participant_, m::command_partition(m::kPartition, identity)),
                     sub = m::subscriber(participant_);
  command_writer_ = m::writer(pub, m::create_topic(participant_, m::Topic::command), m::Topic::command);
  reply_reader_ = m::reader(sub, m::create_topic(participant_, m::Topic::reply), m::Topic::reply);
  status_reader_ = m::reader(sub, m::create_topic(participant_, m::Topic::status), m::Topic::status);
  dds_listener_t* ev = dds_create_listener(this);
  dds_lset_data_available(ev, &Client::on_events);
  events_reader_ =
      m::reader(sub, m::create_topic(participant_, m::Topic::events), m::Topic::events, ev);
  dds_delete_listener(ev);
  dds_listener_t* js = dds_create_listener(this);
  dds_lset_data_available(js, &Client::on_joints);
  joints_reader_ =
      m::reader(sub, m::create_topic(participant_, m::Topic::joints), m::Topic::joints, js);
  dds_delete_listener(js);
  if (command_writer_ < 0 || reply_reader_ < 0 || status_reader_ < 0 || events_reader_ < 0 ||
      joints_reader_ < 0) {
    error = "dds: cannot create the readers and writers";
    return false;
  }
  char host[64] = "host";
  gethostname(host, sizeof host - 1);
  name_ = "experiment-" + std::to_string(getpid()) + "@" + host;
  return true;
}

void Client::on_events(dds_entity_t reader, void* self) {
  auto* c = static_cast<Client*>(self);
  handeye_Event e{};
  void* samples[1] = {&e};
  dds_sample_info_t info[1];
  while (dds_take(reader, samples, info, 1, 1) > 0) {
    if (!info[0].valid_data) continue;
    const std::lock_guard<std::mutex> lock(c->mutex_);
    c->events_.push_back(e);
  }
}

void Client::on_joints(dds_entity_t reader, void* self) {
  auto* c = static_cast<Client*>(self);
  handeye_JointStates j{};
  void* samples[1] = {&j};
  dds_sample_info_t info[1];
  while (dds_take(reader, samples, info, 1, 1) > 0) {
    if (!info[0].valid_data) continue;
    JointRecord r;
    r.stamp_ns = j.stamp_ns;
    r.cycle = j.cycle;
    r.position.assign(j.position, j.position + std::min<std::uint32_t>(j.count, 16));
    r.command.assign(j.command, j.command + std::min<std::uint32_t>(j.count, 16));
    const std::lock_guard<std::mutex> lock(c->mutex_);
    c->joints_.push_back(std::move(r));
  }
}

bool Client::wait_daemon(double timeout_s, std::string& state_dir, std::string* components) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  handeye_DaemonStatus st{};
  void* samples[1] = {&st};
  dds_sample_info_t info[1];
  while (std::chrono::steady_clock::now() < end) {
    if (dds_read(status_reader_, samples, info, 1, 1) > 0 && info[0].valid_data &&
        std::string(st.state) == "running") {
      state_dir = st.state_dir;
      if (components != nullptr) *components = st.components;
      dds_publication_matched_status_t pm{};
      dds_subscription_matched_status_t sm{};
      dds_get_publication_matched_status(command_writer_, &pm);
      dds_get_subscription_matched_status(reply_reader_, &sm);
      if (pm.current_count > 0 && sm.current_count > 0) return true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

Reply Client::send(const std::function<void(handeye_Command&)>& fill, double timeout_s,
                   const std::function<void(const std::string&)>& progress) {
  handeye_Command cmd{};
  m::copy(cmd.client, name_);
  cmd.request_id = next_id_++;
  fill(cmd);
  Reply out;
  if (dds_write(command_writer_, &cmd) < 0) {
    out.reason = "the command could not be sent";
    return out;
  }
  handeye_Reply reply{};
  void* samples[1] = {&reply};
  dds_sample_info_t info[1];
  auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  while (std::chrono::steady_clock::now() < end) {
    if (dds_take(reply_reader_, samples, info, 1, 1) > 0) {
      if (!info[0].valid_data || name_ != reply.client || reply.request_id != cmd.request_id)
        continue;
      if (reply.kind == handeye_REPLY_ACCEPTED) {
        if (progress) progress(reply.reason);
        end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
        continue;
      }
      out.kind = reply.kind;
      out.reason = reply.reason;
      out.answered = true;
      return out;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  out.reason = "no reply within " + std::to_string(timeout_s) + " s";
  return out;
}

std::vector<handeye_Event> Client::events() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return events_;
}

std::vector<JointRecord> Client::joints() {
  const std::lock_guard<std::mutex> lock(mutex_);
  return joints_;
}

void Client::clear() {
  const std::lock_guard<std::mutex> lock(mutex_);
  events_.clear();
  joints_.clear();
}

}  // namespace handeye::experiment
