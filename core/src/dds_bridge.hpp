// The daemon's DDS side (Eclipse Cyclone DDS, in-process): takes commands and
// answers each with exactly one final reply, publishes the daemon's state,
// and turns the RT thread's events into the events topic and goal replies.
// The RT thread never calls DDS and never waits for the bridge: joint states
// come from the control loop's Latest, goals go to it through its queue,
// commands that act at once (e-stop) set atomics it reads.
//
// Four threads run the bridge. Each owns its state: nothing here is written
// by two threads, and what crosses between them goes through the SPSC queues
// below (or the atomics each names its one writer of).
//
//   command handler  dds_commands.cpp. Cyclone's receive thread (the command
//                    reader's listener), or the bridge thread when commands
//                    were held back: one call at a time (command_calls_).
//                    Checks each command (command_router.hpp) and answers it
//                    at once, or hands it on: goals to the RT thread (and a
//                    note of its sender to the bridge thread), component and
//                    model jobs to the manager. Owns the requests in flight
//                    (in_flight_: a request id in flight is refused), the
//                    sender cache, the journal's rate limit.
//   bridge thread    dds_bridge.cpp and dds_replies.cpp. Owns the reply outbox
//                    (every reply that cannot go at once, the backlog of the
//                    reply writer, which clients' reply readers are matched),
//                    the goals in flight with their senders, the participants
//                    on the domain. Drains the RT thread's events.
//   state publisher  dds_state.cpp. A thread of its own: the joint states at
//                    their rate, whatever commands do; percepts, behaviours,
//                    the camera's images, and the latched status when asked.
//   manager          dds_manager.cpp. The daemon's main loop (serve_manager):
//                    jobs that change components or models, training runs,
//                    the obstacle map (file, topic, the loop's copy), learner
//                    and executive status.
//
// The handler answers at once only while the outbox is idle, so that a reply
// never overtakes an earlier one to the same client; replies are keep-all and
// never wait: a reply the writer's full history refuses waits in the outbox,
// and commands wait in the reader (their senders throttled) until the readers
// have acknowledged.
//
// Goals of a client whose participant has left the domain (deleted, or its
// lease ran out) end after DdsOptions::orphan_grace_s, failed, saying so.
#pragma once

#include <dds/dds.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <cstdint>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "command_router.hpp"
#include "expected.hpp"
#include "handeye.h"
#include "handeye/behaviour.hpp"
#include "handeye/channel.hpp"
#include "handeye/result.hpp"
#include "handeye_dds.hpp"
#include "histogram.hpp"
#include "obstacle_map.hpp"
#include "vision_runner.hpp"

namespace handeye {

class Daemon;
class ControlLoop;

struct DdsOptions {
  std::uint32_t domain = 0;
  std::string partition = "handeye";
  std::string config_xml;           ///< Cyclone's configuration (the loopback one)
  ddsmodel::Identity identity;      ///< DDS Security; empty: none
  double joint_rate_hz = 100;       ///< 0: no joint states
  double image_rate_hz = 5;         ///< the camera topic, while a reader is matched (0: none)
  int image_quality = 80;           ///< its JPEG quality
  double workspace_radius_m = 1.0;  ///< reach targets farther from the root are refused
  double orphan_grace_s = 2.0;      ///< a gone client's goals end this long after
  std::string state_dir;            ///< told in the status, for clients on this host
};

/// The Cyclone configuration text in `path`, or an error naming the file.
Expected<std::string> read_dds_config(const std::string& path);

class DdsBridge {
 public:
  DdsBridge(Daemon& daemon, DdsOptions options, std::string status_components,
            std::string config_digest);
  ~DdsBridge();
  DdsBridge(const DdsBridge&) = delete;
  DdsBridge& operator=(const DdsBridge&) = delete;

  /// Manager thread: creates the domain, participant, topics, readers and
  /// writers, and starts the bridge and state threads. An error names what
  /// DDS refused.
  Result start();
  /// Manager thread: stops the threads and deletes every entity.
  void stop();

  /// Manager thread: carries out the commands that change components or
  /// models (reload, learner set, save, load, train), which only that
  /// thread may do, and queues their replies. Call it regularly (the main
  /// loop does).
  void serve_manager();

  /// Any thread: counts.
  std::uint64_t commands() const noexcept { return commands_.load(std::memory_order_relaxed); }
  std::uint64_t replies() const noexcept {
    return replies_by_handler_.load(std::memory_order_relaxed) +
           replies_by_bridge_.load(std::memory_order_relaxed);
  }

 private:
  class View;
  struct Entities;

  // --- Between the threads ------------------------------------------------
  /// What the command handler or the manager hands the bridge thread.
  struct Note {
    enum class Kind : std::uint8_t {
      reply,          ///< send `reply` to `sender` (in order with the rest)
      goal,           ///< a goal goes to the RT thread: its replies go to `sender`
      forget_goal,    ///< that goal did not go after all
      stop_training,  ///< the manager's part of a stop: `reply.reason`, what training it ended
    };
    Kind kind = Kind::reply;
    handeye_Reply reply{};  ///< reply; goal and stop_training: client and request id
    dds_guid_t sender{};
    bool stop = false;            ///< goal: a stop, whose reply waits for the manager's part
    bool release_request = true;  ///< reply: a final one, whose request id is free again
  };
  /// A request that has had its final reply: its id is free again (to the
  /// command handler, which owns the requests in flight).
  struct Finished {
    char client[sizeof(handeye_Command::client)] = {};
    std::uint64_t request_id = 0;
  };
  /// A contact from an obstacle event (bridge thread to the manager, which
  /// owns the obstacle map).
  struct Contact {
    std::array<double, 3> a{}, b{};
    std::int64_t stamp_ns = 0;
    const char* kind = "touch";  ///< a static string: touch, stall
  };
  /// A job for the manager thread (from the command handler). `reply`
  /// false: a stop's cancellation of training, whose outcome goes to the
  /// bridge thread as a stop_training note.
  struct ManagerCommand {
    handeye_Command cmd;
    dds_guid_t sender;
    bool reply = true;
  };
  SpscQueue<Note, 512> notes_from_handler_;    // handler -> bridge
  SpscQueue<Note, 128> notes_from_manager_;    // manager -> bridge
  SpscQueue<Finished, 512> finished_by_bridge_;   // bridge -> handler
  SpscQueue<ManagerCommand, 64> to_manager_;      // handler -> manager
  SpscQueue<Contact, 128> contacts_;              // bridge -> manager
  // Written by the bridge thread only: the outbox has nothing waiting, and
  // the reply writer's history is full (both stored as soon as they become
  // so, before the note that made them so is counted in *_consumed_).
  std::atomic<bool> outbox_idle_{true}, backlogged_{false};
  std::atomic<std::uint64_t> notes_consumed_{0}, manager_notes_consumed_{0};
  // Written by the manager only: the notes it posted.
  std::atomic<std::uint64_t> manager_notes_posted_{0};
  // Written by the command handler only: how often it held commands back
  // (the bridge thread takes them again when that moves).
  std::atomic<std::uint64_t> held_{0};
  // Status writes asked for (each counter has one writer: the handler's,
  // the manager's); the state publisher writes when either moved.
  std::atomic<std::uint64_t> status_by_handler_{0}, status_by_manager_{0};

  // --- Command handler (dds_commands.cpp) --------------------------------
  void on_command_data() noexcept;  // the listener; one caller at a time
  void on_commands() noexcept;
  void handle(const handeye_Command& c, const dds_guid_t& sender);
  /// Answers the command being handled: at once when the outbox is idle and
  /// the client's reply reader matched, else through the outbox.
  void answer_now(const handeye_Command& c, handeye_ReplyKind kind,
                  const std::string& reason, bool reused_id = false) noexcept;
  bool post_from_handler(const Note& n) noexcept;
  void release_finished() noexcept;
  bool push_to_manager(const ManagerCommand& m) noexcept { return to_manager_.try_push(m); }
  dds_guid_t sender_of(dds_instance_handle_t publication, const char*& identity) noexcept;
  bool handler_knows_reader(const dds_guid_t& participant) noexcept;
  void log_command(const handeye_Command& cmd, const char* identity);
  void flush_command_log();
  std::atomic<int> command_calls_{0};  // on_command_data's callers, the one running included
  dds_guid_t sender_of_current_{};
  std::uint64_t notes_posted_ = 0;  // to the bridge thread
  RequestTracker in_flight_;        // accepted and not finally answered
  static constexpr std::size_t kMaxGoalsInFlight = 128;
  static constexpr std::size_t kCache = 64;
  struct SenderEntry {
    dds_instance_handle_t publication = 0;
    dds_guid_t participant{};
    /// The identity the writer's partition names (P.client.NAME), "" for none.
    char identity[49]{};
  };
  SenderEntry senders_[kCache]{};
  std::size_t senders_next_ = 0;
  /// Participants whose reply reader was seen matched (a GUID is never
  /// reused, so a match once seen stays true for as long as it matters):
  /// the newest kCache. Each thread keeps its own.
  struct ReaderCache {
    dds_guid_t guid[kCache]{};
    std::size_t count = 0, next = 0;
    bool contains(const dds_guid_t& g) const noexcept {
      for (std::size_t i = 0; i < count; ++i) {
        if (std::memcmp(&guid[i], &g, sizeof g) == 0) return true;
      }
      return false;
    }
    void add(const dds_guid_t& g) noexcept {
      guid[next] = g;
      next = (next + 1) % kCache;
      count = count < kCache ? count + 1 : kCache;
    }
  };
  ReaderCache handler_readers_;
  // Each command's hops, logged at stop. Arrival: from the writer's source
  // timestamp to the take (the writer's clock: meaningful on one host);
  // handling: routing, and the reply when it is answered at once.
  Histogram arrival_hop_{100000}, handling_hop_{100000};
  static constexpr int kLoggedPerSecond = 20;
  std::chrono::steady_clock::time_point log_window_{};
  int log_lines_ = 0;
  long log_skipped_ = 0;
  std::atomic<std::uint64_t> commands_{0}, replies_by_handler_{0};

  // --- Bridge thread (dds_bridge.cpp, dds_replies.cpp) -------------------
  void run();
  /// The handler's and the manager's notes, in that order.
  void take_notes();
  void take_handler_notes();
  void take_note(const Note& n);
  /// The RT thread's events to the events topic and replies (at most `max`
  /// per call); true when events are left.
  bool drain_events(int max);
  void reply_to_goal(const GoalTicket& ticket, handeye_ReplyKind kind, const char* text,
                     bool final);
  /// Participants on the domain: strangers (one matching nothing of ours)
  /// are told of; those gone end their goals after the grace.
  void check_participants();
  void end_orphans();
  // The outbox.
  void post_reply(const handeye_Reply& reply, const dds_guid_t& sender, bool release_request);
  void send_pending();
  bool write_reply(const handeye_Reply& reply);
  bool reply_reader_of(const dds_guid_t& participant) noexcept;  // any thread: DDS queries only
  bool known_reply_reader(const dds_guid_t& participant);
  void release(const handeye_Reply& reply);  // the request's id is free again
  void publish_outbox_state();
  struct Pending {
    handeye_Reply reply;
    dds_guid_t participant;
    std::chrono::steady_clock::time_point deadline;
    bool release_request;
  };
  static constexpr std::size_t kPendingMax = 1024;
  std::vector<Pending> pending_;
  ReaderCache matched_;
  bool backlog_ = false;  // the writer refused a reply; mirrored in backlogged_
  std::atomic<std::uint64_t> replies_by_bridge_{0};
  // Goals in flight, from the handler's notes until their final reply.
  struct GoalInFlight {
    GoalTicket ticket;
    dds_guid_t sender{};
    handeye_CommandKind command = handeye_CMD_STATUS;
    bool stop = false;
    bool manager_part = false;  // a stop: the manager's part has come
    std::string manager_text;   // what it says (training ended), or empty
    bool final_waits = false;   // a stop's final reply, waiting for that part
    handeye_ReplyKind final_kind = handeye_REPLY_DONE;
    std::string final_text;
    std::chrono::steady_clock::time_point final_deadline{};
    bool orphan_cancelled = false;
  };
  std::vector<GoalInFlight> goals_;
  GoalInFlight* goal_of(const GoalTicket& ticket) noexcept;
  void finish_goal(std::vector<GoalInFlight>::iterator it, handeye_ReplyKind kind,
                   const std::string& text);
  void send_waiting_stops(bool force);
  struct Participant {
    dds_instance_handle_t instance = 0;
    dds_guid_t key{};
    std::chrono::steady_clock::time_point seen{};
    std::string name;
    bool checked = false;  // told of, or found matched
    bool gone = false;
    std::chrono::steady_clock::time_point gone_at{};
  };
  std::vector<Participant> participants_;
  static constexpr std::chrono::seconds kStrangerGrace{5};
  static constexpr std::size_t kParticipants = 256;
  const char* contact_kind_ = "touch";  // the last touch or stall event's
  /// When the command handler last pushed a goal (steady clock, ns; its one
  /// writer): the bridge thread polls for its events every kGoalPoll for
  /// kGoalWatch.
  std::atomic<std::int64_t> goal_pushed_ns_{std::numeric_limits<std::int64_t>::min() / 2};
  static constexpr std::chrono::nanoseconds kGoalPoll{100'000}, kGoalWatch{50'000'000};
  std::thread thread_;

  // --- State publisher (dds_state.cpp) -----------------------------------
  void run_state();
  void write_joints();
  void write_behaviours();
  void write_percepts();
  void write_camera();
  /// Publishes the latched status in this state (the state thread; the
  /// manager before it starts and after it stops).
  dds_return_t write_status(const char* state);
  ViewImage image_;
  bool image_wanted_ = false;
  std::chrono::steady_clock::time_point next_camera_check_{};
  std::thread state_thread_;

  // --- Manager thread (dds_manager.cpp) ----------------------------------
  void serve_jobs();
  void serve_training();
  void manager_reply(const ManagerCommand& m, handeye_ReplyKind kind, const std::string& reason,
                     bool final);
  void post_from_manager(const Note& n);
  void write_learners();
  void write_executive();
  void load_obstacles();
  void serve_obstacles(bool force);
  void take_contacts();
  std::chrono::steady_clock::time_point next_slow_{}, next_components_{};
  struct TrainingWait {
    handeye_Command cmd;
    dds_guid_t sender;
    std::vector<std::string> waiting;
    std::string done, failed;
  };
  std::vector<TrainingWait> training_;
  ObstacleMap obstacles_;
  std::uint64_t obstacles_saved_ = 0, obstacles_published_ = 0;
  ControlLoop* obstacles_loop_ = nullptr;  // the loop given the map, at this revision
  std::uint64_t obstacles_in_loop_ = 0;
  bool obstacles_dirty_file_ = false;  // a save failed, try again
  std::chrono::steady_clock::time_point next_obstacles_try_{};

  // --- Fixed at start, read by every thread ------------------------------
  Daemon& daemon_;
  DdsOptions options_;
  RouterLimits limits_;
  std::string digest_;
  Entities* e_ = nullptr;
  std::int64_t started_ns_ = 0;  // CLOCK_REALTIME at start()
  std::atomic<bool> running_{false};
  // The components' summary: the manager writes it; the handler (status
  // replies) and the state publisher (the latched status) read it.
  mutable std::mutex components_mutex_;
  std::string components_;
};

}  // namespace handeye
