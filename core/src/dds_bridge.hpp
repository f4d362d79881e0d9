// The daemon's DDS side (Eclipse Cyclone DDS, in-process): publishes the
// latched daemon status and the joint states (on the bridge's own thread, at
// the configured rate), takes commands and answers each with exactly one
// final reply (in a listener, on Cyclone's receive thread). The RT thread never calls DDS
// and never waits for the bridge: joint states come from the control loop's
// Latest, commands that act (e-stop) set atomics the RT thread reads.
//
// Commands are checked by the command router (command_router.hpp) before
// anything reaches the RT side; a request id still in flight is refused.
//
// Thread contract: start()/stop() and serve_manager() from the manager
// thread; the state topics and the goals' replies on the bridge's thread;
// commands by the command handler (on_command_data: Cyclone's receive
// thread, one call at a time), except those that change components or
// models, which it queues for the manager. Replies are keep-all and never
// wait: a reply the writer's full history refuses waits in the pending
// list, and the commands behind it in the reader (whose senders are then
// throttled), until the readers have acknowledged.
#pragma once

#include <dds/dds.h>

#include <atomic>
#include <chrono>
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

  /// Creates the domain, participant, topics, readers and writers, and
  /// starts the thread. An error names what DDS refused.
  Result start();
  void stop();

  /// Manager thread: carries out the commands that change components or
  /// models (reload, learner set, save, load, train), which only that
  /// thread may do, and replies. Call it regularly (the main loop does).
  void serve_manager();

  std::uint64_t commands() const noexcept { return commands_.load(std::memory_order_relaxed); }
  std::uint64_t replies() const noexcept { return replies_.load(std::memory_order_relaxed); }

 private:
  class View;
  void run();
  // The command handler: takes every command, routes it (command_router.hpp)
  // and answers or hands it on.
  void on_commands() noexcept;
  void on_command_data() noexcept;
  std::atomic<int> command_calls_{0};  // on_command_data's callers, the one running included
  // The reply writer's history is full (write_reply); commands were left in
  // the reader because of it.
  std::atomic<bool> backlogged_{false}, commands_held_{false};
  bool pending_for(const dds_guid_t& participant);
  void handle(const handeye_Command& c, const dds_guid_t& sender);
  dds_guid_t sender_of_current_{};  // command handler: the command being handled's
  void answer_now(const handeye_Command& c, handeye_ReplyKind kind,
                  const std::string& reason) noexcept;
  // Bridge thread: the RT thread's events to the events topic and replies
  // (at most `max` per call, so that the state topics keep their rates);
  // the behaviours and percepts at their rates. True when events are left.
  bool drain_events(int max);
  void write_joints();
  void write_behaviours();
  void write_percepts();
  // Bridge thread: images are drawn while the camera topic has a reader,
  // and each new one is written.
  void write_camera();
  ViewImage image_;
  bool image_wanted_ = false;
  std::chrono::steady_clock::time_point next_camera_check_{};
  // Manager thread, 1 Hz: learner status and executive statistics.
  void write_learners();
  void write_executive();
  std::chrono::steady_clock::time_point next_slow_{}, next_components_{};
  // Training runs being waited for (manager thread).
  struct TrainingWait {
    handeye_Command cmd;
    dds_guid_t sender;
    std::vector<std::string> waiting;
    std::string done, failed;
  };
  std::vector<TrainingWait> training_;
  void serve_training();
  bool reply_reader_of(const dds_guid_t& participant) noexcept;
  // Caches, so that a command from a known client costs no built-in topic
  // lookups (each allocates and copies QoS): which participant wrote
  // through a publication handle (command handler only), and which participants'
  // The journal's line for a command: what, and who (the identity).
  void log_command(const handeye_Command& cmd, const char* identity);
  void flush_command_log();
  // Command handler: each command's hops, logged at stop. Arrival: from the
  // writer's source timestamp to the take (the writer's clock: meaningful on
  // one host); handling: routing, and the reply when it is answered at once.
  Histogram arrival_hop_{100000}, handling_hop_{100000};
  // Bridge thread: other participants, and the one that matches nothing.
  void check_strangers();
  struct Stranger {
    dds_instance_handle_t instance = 0;
    dds_guid_t key{};
    std::chrono::steady_clock::time_point seen{};
    std::string name;
    bool checked = false;
  };
  std::vector<Stranger> strangers_;
  static constexpr std::chrono::seconds kStrangerGrace{5};
  static constexpr int kLoggedPerSecond = 20;
  std::chrono::steady_clock::time_point log_window_{};  // command handler only
  int log_lines_ = 0;
  long log_skipped_ = 0;
  // reply readers our writer has matched (a participant's GUID is never
  // reused, so a match once seen stays true for as long as it matters).
  /// The participant that wrote `publication`, and in `identity` the
  /// identity its partition names (see ddsmodel::command_partition).
  dds_guid_t sender_of(dds_instance_handle_t publication, const char*& identity) noexcept;
  bool known_reply_reader(const dds_guid_t& participant) noexcept;
  static constexpr std::size_t kCache = 64;
  struct SenderEntry {
    dds_instance_handle_t publication = 0;
    dds_guid_t participant{};
    /// The identity the writer's partition names (P.client.NAME), "" for none.
    char identity[49]{};
  };
  SenderEntry senders_[kCache]{};
  std::size_t senders_next_ = 0;
  std::mutex matched_mutex_;
  dds_guid_t matched_[kCache]{};
  std::size_t matched_count_ = 0, matched_next_ = 0;
  void send_pending();
  /// Publishes the latched status in this state (any thread).
  dds_return_t write_status(const char* state);
  void reply_to(const handeye_Command& c, const dds_guid_t& sender, handeye_ReplyKind kind,
                const std::string& reason);
  /// Writes a reply: false when the write timed out (the readers' backlog),
  /// and the reply is to be sent again.
  bool write_reply(const handeye_Reply& reply);
  struct Entities;
  Daemon& daemon_;
  DdsOptions options_;
  RouterLimits limits_;
  std::string components_, digest_;
  std::mutex components_mutex_;  // components_: the manager writes, the command handler reads
  std::mutex status_mutex_;      // one status write at a time (command handler, manager)
  Entities* e_ = nullptr;
  std::int64_t started_ns_ = 0;  // CLOCK_REALTIME at start()
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> commands_{0}, replies_{0};
  // Requests accepted and not finally answered: goals until their final
  // event, manager jobs until served.
  RequestTracker in_flight_;
  static constexpr std::size_t kMaxGoalsInFlight = 128;
  // Replies whose client's reader our writer has not matched yet (at most
  // kPendingMax; the oldest goes first).
  static constexpr std::size_t kPendingMax = 1024;
  struct Pending {
    handeye_Reply reply;
    dds_guid_t participant;
    std::chrono::steady_clock::time_point deadline;
  };
  std::mutex pending_mutex_;
  std::vector<Pending> pending_;
  std::atomic<bool> have_pending_{false};
  /// When the command handler last pushed a goal (steady clock, ns): the
  /// bridge's thread polls for its events every kGoalPoll for kGoalWatch.
  std::atomic<std::int64_t> goal_pushed_ns_{std::numeric_limits<std::int64_t>::min() / 2};
  static constexpr std::chrono::nanoseconds kGoalPoll{100'000}, kGoalWatch{50'000'000};
  // Commands for the manager thread (from the command handler: one producer).
  // `reply` false: a stop's cancellation of training, answered by the stop.
  struct ManagerCommand {
    handeye_Command cmd;
    dds_guid_t sender;
    bool reply = true;
  };
  SpscQueue<ManagerCommand, 64> to_manager_;
  std::mutex manager_push_mutex_;
  bool push_to_manager(const ManagerCommand& m) noexcept;
  std::thread thread_;

  // The obstacle map (obstacle_map.hpp): the bridge's thread adds the
  // obstacle events' contacts; the manager thread saves it to the state
  // directory and publishes it when it changed, and clears it on command.
  void load_obstacles();
  void serve_obstacles(bool force);
  std::mutex obstacles_mutex_;
  ObstacleMap obstacles_;
  std::uint64_t obstacles_saved_ = 0, obstacles_published_ = 0;  // manager thread
  ControlLoop* obstacles_loop_ = nullptr;  // manager: the loop given the map, at this revision
  std::uint64_t obstacles_in_loop_ = 0;
  bool obstacles_dirty_file_ = false;  // manager: a save failed, try again
  std::chrono::steady_clock::time_point next_obstacles_try_{};
  const char* contact_kind_ = "touch";  // bridge thread: the last touch or stall event's
};

}  // namespace handeye
