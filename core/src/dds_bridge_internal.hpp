// What the bridge's files share (dds_bridge.cpp, dds_commands.cpp,
// dds_replies.cpp, dds_state.cpp, dds_manager.cpp): its DDS entities, made
// at start() and deleted at stop(), and small helpers. Not for outside the
// bridge.
#pragma once

#include <dds/dds.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "dds_bridge.hpp"

namespace handeye {

struct DdsBridge::Entities {
  dds_entity_t domain = 0, participant = 0, publisher = 0, subscriber = 0;
  dds_entity_t status_topic = 0, joints_topic = 0, command_topic = 0, reply_topic = 0;
  dds_entity_t status_writer = 0, joints_writer = 0, reply_writer = 0, command_reader = 0;
  dds_entity_t events_writer = 0, behaviours_writer = 0, percepts_writer = 0,
               learners_writer = 0, executive_writer = 0, obstacles_writer = 0, camera_writer = 0;
  dds_entity_t waitset = 0;
  dds_entity_t participants_reader = 0;  // DCPSParticipant: who else is on the domain
};

namespace dds_detail {

inline bool same_guid(const dds_guid_t& a, const dds_guid_t& b) noexcept {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

inline std::string guid_text(const dds_guid_t& g) {
  char out[2 * sizeof g.v + 1];
  for (std::size_t i = 0; i < sizeof g.v; ++i) std::snprintf(out + 2 * i, 3, "%02x", g.v[i]);
  return out;
}

/// A reply to request `id` of `client` (a char[49] ticket or IDL field).
handeye_Reply make_reply(const char* client, std::uint64_t id, handeye_ReplyKind kind,
                         handeye_CommandKind command, const std::string& reason, bool reused_id = false);
/// A reply to `c` (its client, unless the router refused the name: cut at
/// an embedded NUL it would be another client's).
handeye_Reply reply_for(const handeye_Command& c, handeye_ReplyKind kind, const std::string& reason,
                        bool reused_id = false);

}  // namespace dds_detail
}  // namespace handeye
