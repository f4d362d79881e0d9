// The bridge's entities, its start and stop, and the bridge thread: the RT
// thread's events to the events topic and to goal replies, the goals in
// flight with their senders, and the participants on the domain (strangers
// told of, gone clients' goals ended). The outbox is dds_replies.cpp.
#include "dds_bridge.hpp"

#include <dds/dds.h>
#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <iterator>
#include <type_traits>

#include "control_loop.hpp"
#include "daemon.hpp"
#include "dds_bridge_internal.hpp"
#include "handeye.h"
#include "handeye/files.hpp"
#include "handeye_dds.hpp"
#include "log.hpp"
#include "open_goals.hpp"

namespace handeye {

Expected<std::string> read_dds_config(const std::string& path) {
  std::string text;
  if (const Result r = read_file(path, text); !r) return Error{r.message()};
  if (text.find("CycloneDDS") == std::string::npos)
    return Error{path + ": not a Cyclone DDS configuration"};
  return text;
}

namespace {

// What the RT side keeps in fixed sizes must fit the IDL's, and match where
// it is copied whole.
static_assert(sizeof(Event::source) == sizeof(handeye_Event::source));
static_assert(sizeof(Event::text) <= sizeof(handeye_Event::text));
static_assert(sizeof(GoalTicket::client) == sizeof(handeye_Event::client));

// A stop's reply: what it stopped on the arm (the RT thread's "stop:
// stopped reach" or "stop: nothing was running") and what training it ended.
std::string stop_text(const std::string& arm, const std::string& training) {
  if (training.empty()) return arm;
  if (arm.size() >= 19 && arm.compare(arm.size() - 19, 19, "nothing was running") == 0)
    return "stop: " + training + " (nothing ran on the arm)";
  return arm + "; " + training;
}

std::string error_of(const char* what, dds_return_t rc) {
  return std::string("dds: ") + what + ": " + dds_strretcode(rc);
}

}  // namespace

DdsBridge::DdsBridge(Daemon& daemon, DdsOptions options, std::string status_components,
                     std::string config_digest)
    : daemon_(daemon),
      options_(std::move(options)),
      digest_(std::move(config_digest)),
      components_(std::move(status_components)) {
  limits_.workspace_radius_m = options_.workspace_radius_m;
  pending_.reserve(kPendingMax);
  goals_.reserve(kMaxGoalsInFlight * 2);
  participants_.reserve(kParticipants);
}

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
  // types refused: see check_participants). Without it, nothing is told.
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
  state_thread_ = std::thread([this] { run_state(); });
  log::info("dds: domain ", options_.domain, ", partition '", options_.partition, "'",
            options_.identity.empty() ? std::string(", no DDS Security")
                                      : ", DDS Security as " + options_.identity.dir + "/" +
                                            options_.identity.name);
  return Result::success();
}

void DdsBridge::stop() {
  if (running_.exchange(false)) {
    if (e_ != nullptr) {
      // No command is taken from here on: the listener goes, once a call
      // in progress has returned (dds_set_listener waits for it; the
      // handler also checks running_ before each take).
      (void)dds_set_listener(e_->command_reader, nullptr);
      dds_waitset_set_trigger(e_->waitset, true);
    }
    if (thread_.joinable()) thread_.join();
    if (state_thread_.joinable()) state_thread_.join();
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

// --- The bridge thread --------------------------------------------------

void DdsBridge::take_notes() {
  // The handler's first: a manager note may be about a goal the handler
  // noted before it handed the manager its part.
  take_handler_notes();
  Note n;
  while (notes_from_manager_.try_pop(n)) {
    take_note(n);
    manager_notes_consumed_.fetch_add(1, std::memory_order_release);
  }
}

void DdsBridge::take_handler_notes() {
  Note n;
  while (notes_from_handler_.try_pop(n)) {
    take_note(n);
    notes_consumed_.fetch_add(1, std::memory_order_release);
  }
}

namespace {

// The ticket a note's reply names (its client and request id).
GoalTicket ticket_of(const handeye_Reply& r) noexcept {
  GoalTicket t;
  std::memcpy(t.client, r.client, sizeof t.client);
  t.request_id = r.request_id;
  return t;
}

}  // namespace

void DdsBridge::take_note(const Note& n) {
  switch (n.kind) {
    case Note::Kind::reply: post_reply(n.reply, n.sender, n.release_request); return;
    case Note::Kind::goal: {
      GoalInFlight g;
      g.ticket = ticket_of(n.reply);
      g.sender = n.sender;
      g.command = n.reply.command_kind;
      g.stop = n.stop;
      goals_.push_back(std::move(g));
      return;
    }
    case Note::Kind::forget_goal:
      if (GoalInFlight* g = goal_of(ticket_of(n.reply)))
        goals_.erase(goals_.begin() + (g - goals_.data()));
      return;
    case Note::Kind::stop_training: {
      const GoalTicket t = ticket_of(n.reply);
      GoalInFlight* g = goal_of(t);
      if (g == nullptr) {
        // The handler noted the stop before it handed the manager its
        // part, but after this thread last took the handler's notes.
        take_handler_notes();
        g = goal_of(t);
      }
      if (g != nullptr) {
        g->manager_part = true;
        g->manager_text = n.reply.reason;
      }
      send_waiting_stops(false);
      return;
    }
  }
}

DdsBridge::GoalInFlight* DdsBridge::goal_of(const GoalTicket& ticket) noexcept {
  for (GoalInFlight& g : goals_) {
    if (OpenGoals::same(g.ticket, ticket)) return &g;
  }
  return nullptr;
}

void DdsBridge::finish_goal(std::vector<GoalInFlight>::iterator it, handeye_ReplyKind kind,
                            const std::string& text) {
  const handeye_Reply r =
      dds_detail::make_reply(it->ticket.client, it->ticket.request_id, kind, it->command, text);
  const dds_guid_t sender = it->sender;
  goals_.erase(it);
  post_reply(r, sender, true);
}

void DdsBridge::send_waiting_stops(bool force) {
  // A stop's final reply says what it stopped on the arm (the RT thread's
  // part) and what training it ended (the manager's), once both are in;
  // after 5 s without the manager's (a long job before it), the first alone.
  const auto now = std::chrono::steady_clock::now();
  for (auto it = goals_.begin(); it != goals_.end();) {
    if (!it->final_waits || (!it->manager_part && !force && now < it->final_deadline)) {
      ++it;
      continue;
    }
    const std::string text = stop_text(it->final_text, it->manager_text);
    const auto kind = it->final_kind;
    finish_goal(it, kind, text);
    it = goals_.begin();  // erased: start over (few entries)
  }
}

void DdsBridge::reply_to_goal(const GoalTicket& ticket, handeye_ReplyKind kind, const char* text,
                              bool final) {
  GoalInFlight* g = goal_of(ticket);
  if (g == nullptr) {
    // Noted after this event was popped? The handler notes a goal before
    // pushing it, so a second look finds it; else it was not sent over DDS.
    take_notes();
    g = goal_of(ticket);
    if (g == nullptr) return;
  }
  const auto it = goals_.begin() + (g - goals_.data());
  if (!final) {
    post_reply(dds_detail::make_reply(ticket.client, ticket.request_id, kind, it->command, text),
               it->sender, false);
    return;
  }
  if (it->stop && !it->manager_part) {
    it->final_waits = true;
    it->final_kind = kind;
    it->final_text = text;
    it->final_deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    return;
  }
  finish_goal(it, kind, it->stop ? stop_text(text, it->manager_text) : std::string(text));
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
      // The obstacle map is the manager's: the contact goes to it.
      Contact c;
      c.a = {ev.position[0], ev.position[1], ev.position[2]};
      c.b = ev.has_end ? std::array<double, 3>{ev.end[0], ev.end[1], ev.end[2]} : c.a;
      c.stamp_ns = ev.stamp_ns;
      c.kind = contact_kind_;
      if (!contacts_.try_push(c)) log::warning("obstacles: a contact was lost (the manager is behind)");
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
    reply_to_goal(ev.ticket, kind, ev.text, final);
  }
  return true;
}

void DdsBridge::check_participants() {
  // Once a second. A participant that has been on the domain for
  // kStrangerGrace with none of its endpoints matched to ours, or with a
  // command writer matched but no reply reader, is told of once: a client
  // whose types Cyclone refused looks like that (Cyclone 0.10 drops the
  // readers of a participant whose type information it cannot take, such as
  // Fast DDS's type objects, logging only "Invalid ...BuiltinTopicData"),
  // while that client sees all its own endpoints matched. A participant
  // that leaves (deleted, or its lease ran out) is marked gone: its goals
  // end after the grace (end_orphans).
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
      if (info[i].instance_state != DDS_IST_ALIVE) {
        bool known = false;
        for (Participant& q : participants_) {
          if (q.instance != info[i].instance_handle) continue;
          known = true;
          if (!q.gone) {
            q.gone = true;
            q.gone_at = now;
          }
        }
        // One that came and went within a second: the reader keeps the
        // newest sample only, so its first was never seen; the sample's key
        // (an invalid sample has its key fields) still says who it was.
        if (!known && !dds_detail::same_guid(p->key, dds_guid_t{})) {
          Participant q;
          q.instance = info[i].instance_handle;
          q.key = p->key;
          q.seen = now;
          q.checked = true;
          q.gone = true;
          q.gone_at = now;
          if (participants_.size() >= kParticipants) participants_.erase(participants_.begin());
          participants_.push_back(std::move(q));
        }
        continue;
      }
      if (!info[i].valid_data || dds_detail::same_guid(p->key, self)) continue;
      bool known = false;
      for (Participant& q : participants_) {
        if (q.instance == info[i].instance_handle) {
          known = true;
          q.gone = false;
        }
      }
      if (known) continue;
      Participant s;
      s.instance = info[i].instance_handle;
      s.key = p->key;
      s.seen = now;
      char* name = nullptr;
      if (p->qos != nullptr && dds_qget_entity_name(p->qos, &name) && name != nullptr) {
        s.name = name;
        dds_free(name);
      }
      if (participants_.size() >= kParticipants) {
        // The oldest that is gone, else the oldest.
        auto victim = participants_.begin();
        for (auto it = participants_.begin(); it != participants_.end(); ++it) {
          if (it->gone) {
            victim = it;
            break;
          }
        }
        participants_.erase(victim);
      }
      participants_.push_back(std::move(s));
    }
    (void)dds_return_loan(e_->participants_reader, samples, n);
  }
  // Who matched what: any of our writers, the reply writer, the command reader.
  bool gathered = false;
  std::vector<dds_guid_t> readers, reply_readers, command_writers;
  const auto has = [](const std::vector<dds_guid_t>& v, const dds_guid_t& k) {
    for (const dds_guid_t& g : v) {
      if (dds_detail::same_guid(g, k)) return true;
    }
    return false;
  };
  for (Participant& s : participants_) {
    if (s.checked || s.gone || now - s.seen < kStrangerGrace) continue;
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
                   " ", dds_detail::guid_text(s.key), " has been on the domain for ",
                   std::chrono::duration_cast<std::chrono::seconds>(kStrangerGrace).count(), " s with ",
                   what, ": if it is a client, its types or QoS are not handeye.idl's (Cyclone's "
                   "\"Invalid ...BuiltinTopicData\" above says which; a Fast DDS client: types "
                   "generated without -typeobject; docs/architecture.md, \"Other vendors\")");
    }
  }
  end_orphans();
}

void DdsBridge::end_orphans() {
  // A goal whose client's participant has been gone for the grace ends,
  // failed, saying so (the RT thread cancels it by its ticket; the reply
  // goes nowhere, the events topic tells everyone else).
  ControlLoop* loop = daemon_.loop();
  if (loop == nullptr) return;
  const auto now = std::chrono::steady_clock::now();
  const auto grace = std::chrono::duration<double>(options_.orphan_grace_s);
  for (GoalInFlight& g : goals_) {
    if (g.orphan_cancelled) continue;
    for (const Participant& p : participants_) {
      if (!p.gone || !dds_detail::same_guid(p.key, g.sender) || now - p.gone_at < grace) continue;
      ControlLoop::Cancel c;
      c.ticket = g.ticket;
      std::snprintf(c.why, sizeof c.why, "its client left the domain (participant %s)",
                    dds_detail::guid_text(g.sender).substr(0, 24).c_str());
      if (loop->push_cancel(c)) {
        g.orphan_cancelled = true;
        log::info("dds: ", g.ticket.client, " request ", g.ticket.request_id,
                  " ended: its client left the domain ", options_.orphan_grace_s, " s ago");
      }
      break;
    }
  }
}

void DdsBridge::run() {
  pthread_setname_np(pthread_self(), "handeye-dds");
  using clock = std::chrono::steady_clock;
  auto next_participants = clock::now();
  auto next_commands = clock::now();
  std::uint64_t held_seen = held_.load(std::memory_order_acquire);
  bool backlog = false;
  while (running_.load(std::memory_order_acquire)) {
    // With events left over, no wait.
    dds_duration_t wait = backlog ? 0 : DDS_MSECS(10);
    // For a while after a goal went to the RT thread, its events are looked
    // for every kGoalPoll (the RT thread makes no system call to say so).
    const auto since_goal = std::chrono::nanoseconds(
        clock::now().time_since_epoch().count() - goal_pushed_ns_.load(std::memory_order_acquire));
    if (since_goal < kGoalWatch) wait = std::min<dds_duration_t>(wait, kGoalPoll.count());
    // A backlog of replies is sent again every millisecond.
    if (backlog_ || !pending_.empty()) wait = std::min<dds_duration_t>(wait, DDS_MSECS(1));
    dds_attach_t fired[1];
    if (wait > 0) (void)dds_waitset_wait(e_->waitset, fired, 1, wait);
    if (running_.load(std::memory_order_acquire)) (void)dds_waitset_set_trigger(e_->waitset, false);
    take_notes();
    if (!pending_.empty() || backlog_) send_pending();
    // Commands left in the reader behind a backlog now gone; and every
    // 100 ms, any that came before the listener could take them.
    const std::uint64_t held = held_.load(std::memory_order_acquire);
    if (!backlog_ && (held != held_seen || clock::now() >= next_commands)) {
      held_seen = held;
      next_commands = clock::now() + std::chrono::milliseconds(100);
      on_command_data();
      take_notes();
    }
    backlog = drain_events(64);
    send_waiting_stops(false);
    publish_outbox_state();
    if (clock::now() >= next_participants) {
      next_participants = clock::now() + std::chrono::seconds(1);
      try {
        check_participants();
      } catch (...) {
      }
    }
  }
  // What is left: the handler's last notes, the stops' replies, one more
  // try of what waits (a client's reader still matched gets it).
  take_notes();
  (void)drain_events(512);
  send_waiting_stops(true);
  send_pending();
}

}  // namespace handeye
