// What every participant in handeye's DDS data model (handeye.idl) must
// agree on, in one place: the topic names, the partition, each topic's QoS
// as handeye.idl documents it, and the bounded-string copy the generated
// types need. The daemon's bridge, the handeye client and the tests' tools
// use it alike.
#pragma once

#include <dds/dds.h>

#include <cstring>
#include <string>

#include "handeye.h"

namespace handeye::ddsmodel {

inline constexpr const char* kPartition = "handeye";
/// Untaken commands a reader (or unacknowledged ones a writer) holds.
inline constexpr int kCommandBacklog = 1024;

enum class Topic { status, joints, command, reply, events, behaviours, percepts, learners, executive };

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
      dds_qset_reliability(q, DDS_RELIABILITY_BEST_EFFORT, 0);
      dds_qset_history(q, DDS_HISTORY_KEEP_LAST, 1);
      break;
    case Topic::learners:  // latched per network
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
                               const std::string& partition = kPartition) {
  dds_qos_t* q = dds_create_qos();
  const char* parts[] = {partition.c_str()};
  dds_qset_partition(q, 1, parts);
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
