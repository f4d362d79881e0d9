// The reply outbox, on the bridge thread: every reply that does not go at
// once (the command handler's when the outbox is not idle, the manager's,
// the goals' from the RT thread's events) is sent from here, in order per
// client: a reply waits while an earlier one to its client waits, while its
// client's reply reader is not matched yet (10 s at most), and while the
// reply writer's history is full of unacknowledged replies (the backlog,
// during which the command handler leaves commands in the reader).
#include <dds/dds.h>

#include <algorithm>
#include <chrono>
#include <cstring>

#include "command_router.hpp"
#include "dds_bridge.hpp"
#include "dds_bridge_internal.hpp"
#include "handeye_dds.hpp"
#include "log.hpp"

namespace handeye {

namespace dds_detail {

handeye_Reply make_reply(const char* client, std::uint64_t id, handeye_ReplyKind kind,
                         handeye_CommandKind command, const std::string& reason, bool reused_id) {
  handeye_Reply r{};
  std::strncpy(r.client, client, sizeof r.client - 1);
  r.request_id = id;
  r.kind = kind;
  r.command_kind = command;
  r.reused_id = reused_id;
  ddsmodel::copy(r.reason, reason);
  return r;
}

handeye_Reply reply_for(const handeye_Command& c, handeye_ReplyKind kind, const std::string& reason,
                        bool reused_id) {
  const int k = kind_of(c);
  // A kind outside the IDL's enum is not echoed (the writer would refuse
  // the sample): such a command's reply names no command.
  const auto command = command_name(k) != nullptr ? static_cast<handeye_CommandKind>(k) : handeye_CMD_STATUS;
  handeye_Reply r = make_reply("", c.request_id, kind, command, reason, reused_id);
  if (!text_problem(c.client, sizeof c.client)) std::memcpy(r.client, c.client, sizeof r.client);
  return r;
}

}  // namespace dds_detail

bool DdsBridge::reply_reader_of(const dds_guid_t& participant) noexcept {
  dds_instance_handle_t handles[64];
  const dds_return_t n = dds_get_matched_subscriptions(e_->reply_writer, handles, 64);
  for (dds_return_t i = 0; i < n && i < 64; ++i) {
    dds_builtintopic_endpoint_t* ep =
        dds_get_matched_subscription_data(e_->reply_writer, handles[i]);
    if (ep == nullptr) continue;
    const bool same = dds_detail::same_guid(ep->participant_key, participant);
    dds_builtintopic_free_endpoint(ep);
    if (same) return true;
  }
  return false;
}

bool DdsBridge::known_reply_reader(const dds_guid_t& participant) {
  // A participant's GUID is never reused, so a match once seen stays true
  // for as long as it matters.
  if (matched_.contains(participant)) return true;
  if (!reply_reader_of(participant)) return false;
  matched_.add(participant);
  return true;
}

bool DdsBridge::write_reply(const handeye_Reply& reply) {
  const dds_return_t rc = dds_write(e_->reply_writer, &reply);
  if (rc >= 0) {
    replies_by_bridge_.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  // The writer's history is full of replies the readers have not
  // acknowledged yet (a burst, a slow client). It never waits for them (its
  // max_blocking_time is 0: on Cyclone's receive thread, which takes the
  // commands, waiting would hold up the very acknowledgements it waits
  // for): the reply waits here, and commands wait in the reader until the
  // backlog is gone.
  if (rc == DDS_RETCODE_TIMEOUT) {
    backlog_ = true;
    publish_outbox_state();  // at once: the handler must not write past it
    return false;
  }
  log::warning("dds: the reply to ", reply.client, " request ", reply.request_id,
               " was not sent: ", dds_strretcode(rc));
  return true;
}

void DdsBridge::release(const handeye_Reply& reply) {
  Finished f;
  std::memcpy(f.client, reply.client, sizeof f.client);
  f.request_id = reply.request_id;
  // Room for every request in flight: the handler admits no more than fit.
  if (!finished_by_bridge_.try_push(f))
    log::error("dds: request ", reply.request_id, " of ", reply.client, " stays in flight (queue full)");
}

void DdsBridge::post_reply(const handeye_Reply& reply, const dds_guid_t& sender, bool release_request) {
  if (release_request) release(reply);
  bool earlier = false;
  for (const Pending& p : pending_) earlier = earlier || dds_detail::same_guid(p.participant, sender);
  if (!backlog_ && !earlier && known_reply_reader(sender) && write_reply(reply)) return;
  if (pending_.size() >= kPendingMax) {
    log::warning("dds: ", pending_.size(), " replies wait for their clients' readers; reply ",
                 pending_.front().reply.request_id, " to ", pending_.front().reply.client,
                 " dropped");
    pending_.erase(pending_.begin());
  }
  pending_.push_back({reply, sender, std::chrono::steady_clock::now() + std::chrono::seconds(10),
                      release_request});
  publish_outbox_state();  // at once, before the note that brought it is counted
}

void DdsBridge::send_pending() {
  const auto now = std::chrono::steady_clock::now();
  backlog_ = false;  // write_reply sets it again
  // In order: a reply to a client whose earlier reply still waits waits too.
  std::vector<dds_guid_t> waiting;
  const auto waits = [&waiting](const dds_guid_t& g) {
    for (const dds_guid_t& w : waiting) {
      if (dds_detail::same_guid(w, g)) return true;
    }
    return false;
  };
  for (auto it = pending_.begin(); it != pending_.end();) {
    if (!backlog_ && !waits(it->participant) && known_reply_reader(it->participant) &&
        write_reply(it->reply)) {
      it = pending_.erase(it);
    } else if (now > it->deadline) {
      log::warning("dds: the reply to ", it->reply.client, " request ", it->reply.request_id,
                   " dropped after 10 s: its reader was not matched, or did not acknowledge");
      it = pending_.erase(it);
    } else {
      waiting.push_back(it->participant);
      ++it;
    }
  }
}

void DdsBridge::publish_outbox_state() {
  backlogged_.store(backlog_, std::memory_order_release);
  outbox_idle_.store(pending_.empty() && !backlog_, std::memory_order_release);
}

}  // namespace handeye
