// A DDS client of handeyed for the experiment: sends commands and waits for
// their final replies, and records the events and joint states it sees.
#pragma once

#include <dds/dds.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <vector>

#include "handeye.h"
#include "handeye_dds.hpp"

namespace handeye::experiment {

struct Reply {
  handeye_ReplyKind kind = handeye_REPLY_FAILED;
  std::string reason;
  bool answered = false;
};

struct JointRecord {
  std::int64_t stamp_ns = 0;
  std::uint64_t cycle = 0;
  std::vector<double> position, command;
};

class Client {
 public:
  Client() = default;
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  /// Joins `domain` with the Cyclone configuration text `xml` (and DDS
  /// Security as `identity`, when it has one). False with
  /// `error` set when DDS refuses.
  bool open(std::uint32_t domain, const std::string& xml, std::string& error,
            const ddsmodel::Identity& identity = {});
  /// Waits for a daemon's latched status (its state directory and, when
  /// `components` is given, its components: one "name kind plugin version
  /// state" per line), up to timeout_s.
  bool wait_daemon(double timeout_s, std::string& state_dir, std::string* components = nullptr);
  /// Sends a command (filled by `fill`) and waits for its final reply; each
  /// progress reply restarts the wait and is passed to `progress`.
  Reply send(const std::function<void(handeye_Command&)>& fill, double timeout_s,
             const std::function<void(const std::string&)>& progress = {});

  /// Events and joint states seen since the last clear().
  std::vector<handeye_Event> events();
  std::vector<JointRecord> joints();
  void clear();

 private:
  static void on_events(dds_entity_t reader, void* self);
  static void on_joints(dds_entity_t reader, void* self);
  dds_entity_t domain_ = 0, participant_ = 0, command_writer_ = 0, reply_reader_ = 0,
               status_reader_ = 0, events_reader_ = 0, joints_reader_ = 0;
  std::string name_;
  std::uint64_t next_id_ = 1;
  std::mutex mutex_;
  std::vector<handeye_Event> events_;
  std::vector<JointRecord> joints_;
};

}  // namespace handeye::experiment
