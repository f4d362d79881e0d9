// handeye::client: handeyed's DDS interface (idl/handeye.idl) as calls, for
// programs on the control computer or on other machines. No DDS code in the
// caller: connect, read the status and the joint states, follow events, and
// send each command as a call that returns a future and reports its
// progress (accepted, progress, done, failed, rejected with the reason).
//
//   find_package(handeye COMPONENTS client)
//   target_link_libraries(my_tool PRIVATE handeye::client)
//
// Thread safety: one Client may be used from several threads; callbacks run
// on the client's own thread (never inside a call of the caller's), one at a
// time, and must not block for long.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <future>
#include <memory>
#include <optional>
#include <string>
#include <vector>

// The library exports its API alone (built with hidden visibility): the
// generated DDS types inside it never clash with a program's own.
#define HANDEYE_CLIENT_API __attribute__((visibility("default")))

namespace handeye::client {

struct Options {
  std::uint32_t domain = 0;  ///< DDS domain id, 0-232 (the daemon's dds.domain)
  /// The Cyclone DDS configuration file that names the network (the
  /// daemon's dds.config: cyclonedds.xml, cyclonedds-lan.xml). Empty:
  /// HANDEYE_DDS_CONFIG, else the installed /etc/handeye/cyclonedds.xml.
  std::string config_file;
  /// DDS Security identity as DIR/NAME (handeye-security identity). Empty:
  /// HANDEYE_DDS_IDENTITY, else none (a plain participant).
  std::string identity;
  /// This client's name in commands (1-48 printable characters). Empty:
  /// "client-PID@HOST".
  std::string name;
};

/// The daemon's latched status.
struct Status {
  std::uint32_t data_model_version = 0;
  std::string version, state, components, config_digest, state_dir;
  std::int64_t started_ns = 0;  ///< CLOCK_REALTIME
  bool estopped = false;
  /// The joints of JointStates, in its order: names and limits.
  std::vector<std::string> joint_names;
  std::vector<double> joint_min, joint_max;
};

/// One cycle's joint states (SI units: rad, rad/s).
struct JointStates {
  std::uint64_t cycle = 0;
  std::int64_t stamp_ns = 0;  ///< executive clock
  std::vector<double> position, velocity, command;
  bool estopped = false;
};

/// Something that happened in the daemon (a goal's progress, a touch, a
/// stall, a fault).
struct Event {
  enum class Kind { goal_accepted, goal_rejected, goal_done, goal_failed, progress, obstacle, touch,
                    fault, sample, stall };
  Kind kind = Kind::progress;
  std::string client, source, text;
  std::uint64_t request_id = 0;
  std::int64_t stamp_ns = 0;
  std::array<double, 3> position{};  ///< m, root frame (obstacle, touch; stall: the hand)
  double value = 0;                  ///< progress [0, 1]; samples so far
};

/// The obstacle map: what the arm met and the eye did not see, as convex
/// estimates (capsules: the segment a-b swept by radius; a sphere while
/// a == b), root frame.
struct Obstacles {
  struct Estimate {
    std::string kind;  ///< touch or stall: its first contact's
    std::uint32_t contacts = 0;
    std::array<double, 3> a{}, b{};
    double radius = 0;
    std::int64_t first_ns = 0, last_ns = 0;  ///< executive clock
  };
  std::uint64_t revision = 0;
  std::vector<Estimate> estimates;
};

/// The salient things of one frame, as the eye sees them.
struct Percepts {
  struct Item {
    double u = 0, v = 0, size_px = 0, size_m = 0;
    long colour = 0;
    std::string area;  ///< central, inner, outer, outside
    long cell = -1;
    std::array<double, 2> saccade{};
    bool has_position = false;
    std::array<double, 3> position{}, position_root{};
  };
  std::uint64_t frame = 0;
  std::int64_t stamp_ns = 0;
  std::array<double, 2> head{};
  std::vector<Item> items;  ///< largest first
  long fixated = -1;
  std::array<double, 2> saccade{};
  bool hand_found = false;
  std::array<double, 2> hand{};
};

/// The behaviours as the daemon runs them (10 Hz).
struct Behaviours {
  struct Entry {
    std::string name, phase;
    bool enabled = false, busy = false, reflex = false, suspended = false;
    double progress = 0;
  };
  std::uint64_t cycle = 0;
  std::vector<Entry> entries;
};

/// One network's learner (1 Hz per network).
struct Learner {
  std::string network, plugin;
  bool active = false;
  std::uint64_t samples = 0, trained = 0, dropped = 0, stored = 0;
  std::vector<std::uint32_t> local_models;  ///< per output (LWPR: receptive fields)
  double recent_error = 0;       ///< RMS of recent samples' prediction error, output units
  double training_progress = 0;  ///< of an offline training run, [0, 1]
  std::int64_t stamp_ns = 0;
};

/// One image of the camera topic: the eye's left image with the retina drawn
/// on it, as the daemon encoded it.
struct CameraImage {
  std::uint64_t frame = 0;
  std::int64_t stamp_ns = 0;
  std::array<double, 2> head{};  ///< pan, tilt at capture, rad
  std::uint32_t width = 0, height = 0;
  std::string encoding;  ///< "jpeg"
  double draw_us = 0;    ///< the daemon's vision thread's time to draw and encode it
  std::array<double, 12> camera_in_root{};  ///< the left camera at capture, row-major [R | t]
  std::array<double, 4> intrinsics{};       ///< fx, fy, cx, cy (px)
  std::vector<std::uint8_t> data;
};

/// A command, as idl/handeye.idl's Command (without client and request id,
/// which the client fills in). Build one with the helpers below.
struct HANDEYE_CLIENT_API Command {
  enum class Kind { status, reach, reach_object, babble, train, save, load, explore, confirm, reject,
                    grasp, release, home, stop, estop, estop_release, reload, set_learner, look,
                    track, train_cancel, move, calibrate_saccades, clear_obstacles, workspace };
  Kind kind = Kind::status;
  std::array<double, 3> target{};
  double tolerance = 0, timeout_s = 0;
  std::uint32_t count = 0, test = 0, samples = 0;
  std::string name, value;
  std::vector<std::pair<std::string, double>> joints;  ///< move: name, rad (at most 8)
  std::uint64_t seed = 0;
  bool fixations_only = false;

  static Command reach(double x, double y, double z, double tolerance_m = 0.01, double timeout_s = 30);
  static Command move(std::vector<std::pair<std::string, double>> joints, double timeout_s = 0);
  static Command simple(Kind kind);
  static Command babble(std::uint32_t movements, std::uint64_t seed = 0, bool fixations_only = false);
};

/// A command's end, or why it had none.
struct Outcome {
  enum class Kind {
    done,       ///< the daemon carried it out
    failed,     ///< accepted, then failed (reason says why)
    rejected,   ///< refused before anything acted (reason says why)
    no_daemon,  ///< no daemon answered within the first-reply timeout (the reason says whether
                ///< the command was sent: then the daemon may have started it), or it went away
    not_allowed ///< DDS Security: this identity may not send commands
  };
  Kind kind = Kind::no_daemon;
  std::string reason;
  bool ok() const noexcept { return kind == Kind::done; }
};

/// What a command reports before its end (each on the client's thread).
struct Progress {
  std::function<void(const std::string& reason)> accepted;  ///< every accepted reply
  std::function<void(const Event&)> event;                  ///< the goal's own events
};

class HANDEYE_CLIENT_API Client {
 public:
  /// Joins the domain. Check connected(): false with error() saying why
  /// (the configuration file, the identity's files, or DDS refusing).
  explicit Client(Options options = {});
  ~Client();
  Client(const Client&) = delete;
  Client& operator=(const Client&) = delete;

  /// Why a client is not connected: what it was given (the configuration
  /// file cannot be read, the identity's files are missing or not one, the
  /// domain or the name out of range), or DDS (or DDS Security) refusing
  /// what it was given (a configuration it does not take, a certificate not
  /// valid now or not of its CA).
  enum class Failure { none, options, dds };

  bool connected() const noexcept;
  const std::string& error() const noexcept;
  Failure failure() const noexcept;
  const std::string& name() const noexcept;  ///< the client name in commands

  /// The latched status, waiting up to timeout_s; nullopt: no daemon.
  std::optional<Status> status(double timeout_s = 3.0);
  /// The latched obstacle map, waiting up to timeout_s; nullopt: no daemon
  /// (or, with DDS Security, an identity whose permissions predate it).
  std::optional<Obstacles> obstacles(double timeout_s = 3.0);
  /// The newest joint states, waiting up to timeout_s for one.
  std::optional<JointStates> joints(double timeout_s = 1.0);
  /// Streams: the callback gets every sample from now on until the
  /// returned handle is destroyed: once its destructor has returned, the
  /// callback is never called again. Destroy it before the client.
  class Subscription;
  std::unique_ptr<Subscription> on_joints(std::function<void(const JointStates&)> f);
  std::unique_ptr<Subscription> on_events(std::function<void(const Event&)> f);
  std::unique_ptr<Subscription> on_percepts(std::function<void(const Percepts&)> f);
  std::unique_ptr<Subscription> on_behaviours(std::function<void(const Behaviours&)> f);
  std::unique_ptr<Subscription> on_learners(std::function<void(const Learner&)> f);
  /// The camera topic's images. Its reader exists only while a camera
  /// subscription does: the daemon draws images only while one is matched.
  std::unique_ptr<Subscription> on_camera(std::function<void(const CameraImage&)> f);

  /// Sends `c` and returns its outcome's future. The daemon must be
  /// discovered within first_reply_timeout_s, and then answer within as long
  /// again; once the daemon has accepted, the client
  /// waits for the end for as long as the daemon is there (the goal's own
  /// timeout applies in the daemon).
  std::future<Outcome> send(const Command& c, Progress progress = {},
                            double first_reply_timeout_s = 3.0);
  /// send(), waiting for the outcome.
  Outcome call(const Command& c, Progress progress = {}, double first_reply_timeout_s = 3.0);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

class HANDEYE_CLIENT_API Client::Subscription {
 public:
  ~Subscription();
  Subscription(const Subscription&) = delete;
  Subscription& operator=(const Subscription&) = delete;

 private:
  friend class Client;
  Subscription(Client::Impl* impl, std::uint64_t id) : impl_(impl), id_(id) {}
  Client::Impl* impl_;
  std::uint64_t id_;
};

}  // namespace handeye::client
