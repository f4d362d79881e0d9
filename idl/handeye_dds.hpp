// What every participant in handeye's DDS data model (handeye.idl) must
// agree on, in one place: the topic names, the partition, each topic's QoS
// as handeye.idl documents it, and the bounded-string copy the generated
// types need. The daemon's bridge, the handeye client and the tests' tools
// use it alike.
#pragma once

#include <dds/dds.h>

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <utility>

#include "handeye.h"

namespace handeye::ddsmodel {

inline constexpr const char* kPartition = "handeye";
/// Untaken commands a reader (or unacknowledged ones a writer) holds.
inline constexpr int kCommandBacklog = 1024;

enum class Topic { status, joints, command, reply, events, behaviours, percepts, learners, executive, obstacles, camera };

inline const char* name(Topic t) noexcept {
  switch (t) {
    case Topic::status: return "handeye/status";
    case Topic::joints: return "handeye/joints";
    case Topic::command: return "handeye/command";
    case Topic::reply: return "handeye/reply";
    case Topic::events: return "handeye/events";
    case Topic::behaviours: return "handeye/behaviours";
    case Topic::percepts: return "handeye/percepts";
    case Topic::learners: return "handeye/learners";
    case Topic::executive: return "handeye/executive";
    case Topic::obstacles: return "handeye/obstacles";
    case Topic::camera: return "handeye/camera";
  }
  return "";
}

inline const dds_topic_descriptor_t* descriptor(Topic t) noexcept {
  switch (t) {
    case Topic::status: return &handeye_DaemonStatus_desc;
    case Topic::joints: return &handeye_JointStates_desc;
    case Topic::command: return &handeye_Command_desc;
    case Topic::reply: return &handeye_Reply_desc;
    case Topic::events: return &handeye_Event_desc;
    case Topic::behaviours: return &handeye_BehaviourStatus_desc;
    case Topic::percepts: return &handeye_Percepts_desc;
    case Topic::learners: return &handeye_LearnerStatus_desc;
    case Topic::executive: return &handeye_ExecutiveStats_desc;
    case Topic::obstacles: return &handeye_Obstacles_desc;
    case Topic::camera: return &handeye_CameraImage_desc;
  }
  return nullptr;
}

/// The topic's QoS (writers and readers alike); the caller deletes it.
inline dds_qos_t* qos(Topic t) {
  dds_qos_t* q = dds_create_qos();
  switch (t) {
    case Topic::status:  // latched
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
      dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case Topic::joints:  // the newest matters
    case Topic::behaviours:
    case Topic::percepts:
    case Topic::executive:
    case Topic::camera:
      dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case Topic::learners:  // latched per network
    case Topic::obstacles:  // latched
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
      dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case Topic::command:
      // Keep-all: commands are throttled at the sender when the daemon is
      // behind, never dropped (the topic is keyless: one history for all).
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
      dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
      dds_qset_resource_limits(q, kCommandBacklog, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      break;
    case Topic::reply:
      // Keep-all as well: in a burst the daemon's writer waits (up to 1 s)
      // for the readers to acknowledge, rather than dropping a reply.
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
      dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
      dds_qset_resource_limits(q, kCommandBacklog * 4, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
      break;
    case Topic::events:
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 256);
      break;
  }
  return q;
}

inline dds_entity_t create_topic(dds_entity_t participant, Topic t) {
  return dds_create_topic(participant, descriptor(t), name(t), nullptr, nullptr);
}

/// A DDS Security identity (handeye-security makes one): `dir` holds the
/// CA (ca.pem) and the signed governance (governance.p7s); dir/name holds
/// the identity's key.pem, cert.pem and signed permissions.p7s.
struct Identity {
  std::string dir, name;
  bool empty() const noexcept { return name.empty(); }
};

/// "DIR/NAME" as an identity; false with `error` set when it is not one.
inline bool parse_identity(const std::string& path, Identity& out, std::string& error) {
  std::string p = path;
  while (p.size() > 1 && p.back() == '/') p.pop_back();
  const std::size_t slash = p.rfind('/');
  out.dir = slash == std::string::npos ? std::string(".") : p.substr(0, slash == 0 ? 1 : slash);
  out.name = slash == std::string::npos ? p : p.substr(slash + 1);
  const bool ok = !out.name.empty() && out.name.size() <= 48 &&
                  out.name.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                                             "0123456789_-") == std::string::npos;
  if (!ok) {
    error = "identity '" + path + "' is not DIR/NAME (NAME: letters, digits, _ or -)";
    out = {};
  }
  return ok;
}

/// The files an identity's participant reads, in the order checked.
inline std::string identity_file(const Identity& id, const char* file) {
  const bool shared = std::strcmp(file, "ca.pem") == 0 || std::strcmp(file, "governance.p7s") == 0;
  return shared ? id.dir + "/" + file : id.dir + "/" + id.name + "/" + file;
}

/// True when every file of `id` is readable and the plugins are known;
/// else false with `error` naming what is missing (DDS would only say
/// "not allowed by security").
inline bool check_identity(const Identity& id, std::string& error) {
#ifndef HANDEYE_DDS_SECURITY_PLUGINS
  (void)id;
  error = "this build has no DDS Security plugins (libdds_security_auth.so was not found)";
  return false;
#else
  for (const char* f : {"ca.pem", "governance.p7s", "cert.pem", "key.pem", "permissions.p7s"}) {
    const std::string path = identity_file(id, f);
    if (::access(path.c_str(), R_OK) != 0) {
      error = "identity " + id.dir + "/" + id.name + ": " + path + ": " + std::strerror(errno);
      return false;
    }
  }
  return true;
#endif
}

/// Sets DDS Security's properties for `id` on a participant's QoS: the
/// builtin authentication (PKI-DH), access control (permissions) and
/// cryptography plugins, with `id`'s files. Nothing for an empty `id`.
inline void set_security(dds_qos_t* q, const Identity& id) {
  if (id.empty()) return;
#ifndef HANDEYE_DDS_SECURITY_PLUGINS
  (void)q;
#else
  const std::string lib = HANDEYE_DDS_SECURITY_PLUGINS;
  const auto file = [&](const char* f) { return "file:" + identity_file(id, f); };
  const std::pair<std::string, std::string> props[] = {
      {"dds.sec.auth.library.path", lib + "/libdds_security_auth.so"},
      {"dds.sec.auth.library.init", "init_authentication"},
      {"dds.sec.auth.library.finalize", "finalize_authentication"},
      {"dds.sec.auth.identity_ca", file("ca.pem")},
      {"dds.sec.auth.identity_certificate", file("cert.pem")},
      {"dds.sec.auth.private_key", file("key.pem")},
      {"dds.sec.access.library.path", lib + "/libdds_security_ac.so"},
      {"dds.sec.access.library.init", "init_access_control"},
      {"dds.sec.access.library.finalize", "finalize_access_control"},
      {"dds.sec.access.permissions_ca", file("ca.pem")},
      {"dds.sec.access.governance", file("governance.p7s")},
      {"dds.sec.access.permissions", file("permissions.p7s")},
      {"dds.sec.crypto.library.path", lib + "/libdds_security_crypto.so"},
      {"dds.sec.crypto.library.init", "init_crypto"},
      {"dds.sec.crypto.library.finalize", "finalize_crypto"},
  };
  for (const auto& [k, v] : props) dds_qset_prop(q, k.c_str(), v.c_str());
#endif
}

/// What every client's own partition starts with: `partition`.client.
/// (The daemon's command reader reads this prefix with "*" after it.)
inline std::string client_partition_prefix(const std::string& partition) {
  return partition + ".client.";
}
/// The partition a client writes its commands in. Without an identity, the
/// data model's partition; with one, `partition`.client.NAME: the only one
/// an operator's permissions let it write commands in, so the partition a
/// command arrives in names the identity that access control authenticated.
inline std::string command_partition(const std::string& partition, const Identity& id) {
  return id.empty() ? partition : client_partition_prefix(partition) + id.name;
}

/// A participant on `domain`, with `id`'s security when it has one.
inline dds_entity_t participant(dds_domainid_t domain, const Identity& id) {
  dds_qos_t* q = dds_create_qos();
  set_security(q, id);
  const dds_entity_t p = dds_create_participant(domain, q, nullptr);
  dds_delete_qos(q);
  return p;
}

/// A publisher or subscriber in `partition`.
inline dds_entity_t publisher(dds_entity_t participant, const std::string& partition = kPartition) {
  dds_qos_t* q = dds_create_qos();
  const char* parts[] = {partition.c_str()};
  dds_qset_partition(q, 1, parts);
  const dds_entity_t e = dds_create_publisher(participant, q, nullptr);
  dds_delete_qos(q);
  return e;
}

inline dds_entity_t subscriber(dds_entity_t participant,
                               const std::string& partition = kPartition,
                               const std::string& also = std::string()) {
  dds_qos_t* q = dds_create_qos();
  const char* parts[] = {partition.c_str(), also.c_str()};
  dds_qset_partition(q, also.empty() ? 1 : 2, parts);
  const dds_entity_t e = dds_create_subscriber(participant, q, nullptr);
  dds_delete_qos(q);
  return e;
}

/// A writer or reader of `topic` (created with create_topic(.., t)) with
/// the topic's QoS.
inline dds_entity_t writer(dds_entity_t pub, dds_entity_t topic, Topic t) {
  dds_qos_t* q = qos(t);
  const dds_entity_t e = dds_create_writer(pub, topic, q, nullptr);
  dds_delete_qos(q);
  return e;
}

inline dds_entity_t reader(dds_entity_t sub, dds_entity_t topic, Topic t,
                           const dds_listener_t* listener = nullptr) {
  dds_qos_t* q = qos(t);
  if (t == Topic::reply) {
    // A client's reply reader is keep-last: it always acknowledges (and
    // drops its own oldest), so a stopped or slow client never holds the
    // daemon's keep-all writer up. It sees every client's replies.
    dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 256);
    dds_qset_resource_limits(q, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  }
  const dds_entity_t e = dds_create_reader(sub, topic, q, listener);
  dds_delete_qos(q);
  return e;
}

/// Copies `s` into a generated bounded string (char[N + 1]), cut to fit.
template <std::size_t N>
void copy(char (&dst)[N], const std::string& s) noexcept {
  const std::size_t n = std::min(N - 1, s.size());
  std::memcpy(dst, s.data(), n);
  dst[n] = '\0';
}

}  // namespace handeye::ddsmodel
