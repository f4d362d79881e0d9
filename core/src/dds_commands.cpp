// The command handler: every command is taken and checked here, on
// Cyclone's receive thread (the command reader's listener) or, when commands
// were held back, on the bridge thread; one call at a time. What is answered
// at once goes from here when the outbox is idle; what acts on the robot goes
// to the RT thread as a goal (its sender noted to the bridge thread, which
// answers it from the RT thread's events); what changes components goes to
// the manager thread. The requests in flight are this thread's: the ids the
// bridge thread has finally answered come back through finished_by_bridge_.
#include <dds/dds.h>

#include <chrono>
#include <cstring>
#include <string>

#include "control_loop.hpp"
#include "daemon.hpp"
#include "dds_bridge.hpp"
#include "dds_bridge_internal.hpp"
#include "handeye.h"
#include "handeye_dds.hpp"
#include "log.hpp"

namespace handeye {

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

void DdsBridge::release_finished() noexcept {
  Finished f;
  while (finished_by_bridge_.try_pop(f)) {
    try {
      (void)in_flight_.sender(std::string_view(f.client, strnlen(f.client, sizeof f.client)),
                              f.request_id, true);
    } catch (...) {
    }
  }
}

bool DdsBridge::post_from_handler(const Note& n) noexcept {
  if (!notes_from_handler_.try_push(n)) {
    log::error("dds: the reply to ", n.reply.client, " request ", n.reply.request_id,
               " was lost: the outbox's queue is full");
    return false;
  }
  ++notes_posted_;
  (void)dds_waitset_set_trigger(e_->waitset, true);
  return true;
}

bool DdsBridge::handler_knows_reader(const dds_guid_t& participant) noexcept {
  if (handler_readers_.contains(participant)) return true;
  if (!reply_reader_of(participant)) return false;
  handler_readers_.add(participant);
  return true;
}

void DdsBridge::answer_now(const handeye_Command& c, handeye_ReplyKind kind,
                           const std::string& reason, bool reused_id) noexcept {
  try {
    const handeye_Reply reply = dds_detail::reply_for(c, kind, reason, reused_id);
    // At once only while nothing waits in the outbox (nor on its way
    // there): a reply never overtakes an earlier one to the same client.
    // consumed first: the bridge thread marks the outbox busy before it
    // counts the note that made it so.
    const bool handler_notes_taken = notes_consumed_.load(std::memory_order_acquire) == notes_posted_;
    const std::uint64_t manager_posted = manager_notes_posted_.load(std::memory_order_acquire);
    const bool manager_notes_taken = manager_notes_consumed_.load(std::memory_order_acquire) == manager_posted;
    if (handler_notes_taken && manager_notes_taken && outbox_idle_.load(std::memory_order_acquire) &&
        handler_knows_reader(sender_of_current_)) {
      const dds_return_t rc = dds_write(e_->reply_writer, &reply);
      if (rc >= 0) {
        replies_by_handler_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      if (rc != DDS_RETCODE_TIMEOUT) {
        log::warning("dds: the reply to ", reply.client, " request ", reply.request_id,
                     " was not sent: ", dds_strretcode(rc));
        return;
      }
      // The writer's history is full: the outbox keeps it, and finds the
      // backlog itself.
    }
    Note n;
    n.kind = Note::Kind::reply;
    n.reply = reply;
    n.sender = sender_of_current_;
    n.release_request = false;  // answered at once: never in flight
    (void)post_from_handler(n);
  } catch (...) {
    log::error("dds: out of memory for a reply to ", c.client);
  }
}

void DdsBridge::on_command_data() noexcept {
  // Cyclone's receive thread (the listener) or the bridge's (commands held
  // back, or the 100 ms check): one at a time, and a call that finds
  // another running has it take once more. The fetch_add and fetch_sub
  // (acq_rel) order one call's work before the next's, whichever thread.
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
    if (!running_.load(std::memory_order_acquire)) break;
    release_finished();
    // While replies wait for acknowledgements, or the outbox's queue is
    // nearly full, commands wait in the reader (keep-all, bounded: their
    // senders are throttled); the bridge thread takes them again.
    if (backlogged_.load(std::memory_order_acquire) || notes_from_handler_.room_approx() < 4) {
      held_.fetch_add(1, std::memory_order_release);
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
      // reused_id: this refusal answers the new command alone; the request
      // in flight under the id goes on and gets its own replies.
      answer_now(cmd, handeye_REPLY_REJECTED,
                 what + ": request id " + std::to_string(cmd.request_id) +
                     " is still in flight (" + busy + "); this one was not carried out",
                 true);
      return;
    }
  }
  Routed r = route(cmd, limits_, View(*this));
  ControlLoop* loop = daemon_.loop();
  SenderId id;
  std::memcpy(id.bytes.data(), &sender, id.bytes.size());
  // Every goal in flight will put events on the RT thread's queue (512),
  // and every request in flight a release on the bridge thread's queue to
  // here: past kMaxGoalsInFlight a burst is refused, so that no final event
  // (and so no reply) can be lost to a full queue.
  const auto full = [&] {
    if (in_flight_.size() < kMaxGoalsInFlight) return false;
    answer_now(cmd, handeye_REPLY_REJECTED,
               what + ": busy (" + std::to_string(kMaxGoalsInFlight) + " requests in flight), try again");
    return true;
  };
  switch (r.route) {
    case Route::reply: answer_now(cmd, r.reply, r.reason); return;
    case Route::estop:
    case Route::estop_release:
      if (loop != nullptr) loop->estop(r.route == Route::estop);
      status_by_handler_.fetch_add(1, std::memory_order_release);  // the latched status shows it
      answer_now(cmd, r.reply, r.reason);
      return;
    case Route::manager:
      if (full()) return;
      (void)in_flight_.begin(cmd.client, cmd.request_id, id, what);
      if (!push_to_manager({cmd, sender, true})) {
        (void)in_flight_.sender(cmd.client, cmd.request_id, true);
        answer_now(cmd, handeye_REPLY_REJECTED, what + ": busy, try again");
      }
      return;
    case Route::goal:
      if (full()) return;
      if (loop == nullptr || notes_from_handler_.room_approx() < 2) {
        answer_now(cmd, handeye_REPLY_REJECTED, what + ": busy, try again");
        return;
      }
      bool stop_waits = false;
      {
        // The bridge thread learns who sent the goal before the RT thread
        // can answer it: the note goes first (a second look there, after
        // an answer it cannot place, then finds it).
        Note n;
        n.kind = Note::Kind::goal;
        n.reply = dds_detail::reply_for(cmd, handeye_REPLY_ACCEPTED, "");
        n.sender = sender;
        // A stop ends training runs too, and its reply says so: it waits
        // for the manager's part, when there is a run to end (a train
        // request in flight: its run goes on, or is about to start).
        n.stop = r.goal.kind == GoalKind::stop && in_flight_.any_as("train");
        if (!loop->goal_room() || !post_from_handler(n)) {
          answer_now(cmd, handeye_REPLY_REJECTED, what + ": busy, try again");
          return;
        }
        if (!loop->push_goal(r.goal)) {
          n.kind = Note::Kind::forget_goal;
          (void)post_from_handler(n);
          answer_now(cmd, handeye_REPLY_REJECTED, what + ": busy, try again");
          return;
        }
        (void)in_flight_.begin(cmd.client, cmd.request_id, id, what);
        stop_waits = n.stop;
      }
      // The goal's first event comes within a cycle or two: the bridge's
      // thread looks for it at once and then often, not at its own rate.
      goal_pushed_ns_.store(std::chrono::steady_clock::now().time_since_epoch().count(),
                            std::memory_order_release);
      (void)dds_waitset_set_trigger(e_->waitset, true);
      if (r.goal.kind == GoalKind::stop && stop_waits) {
        // The manager's part of the stop's reply: the runs it ended.
        handeye_Command cancel = cmd;
        cancel.kind = handeye_CMD_TRAIN_CANCEL;
        cancel.name[0] = '\0';
        if (!push_to_manager({cancel, sender, false})) {
          Note part;
          part.kind = Note::Kind::stop_training;
          part.reply = dds_detail::reply_for(cmd, handeye_REPLY_DONE,
                                             "training runs not cancelled (the manager is busy)");
          (void)post_from_handler(part);
        }
      }
      return;
  }
}

}  // namespace handeye
