// What a DDS command is, decided without DDS: an answer at once, a goal for
// the RT thread, an e-stop change, or a job for the manager thread. Every
// field a remote client controls is checked here, so that the same code is
// unit-tested and fuzzed without a participant (tests/core/command_router_test,
// tests/fuzz/fuzz_command_router).
//
// What is refused, with the reason in the reply:
// - a client name that is empty, longer than the field, not printable, or
//   with an embedded NUL (bytes after the first NUL: the caller zeroes the
//   sample before each take, so anything there came over the wire);
// - an unknown kind; a name or value with an embedded NUL or a control
//   character; a plugin that is not a plugin name, a model file that is not
//   a file name in the state directory (never a path, never `..`);
// - non-finite or out-of-range numbers: targets, tolerances, timeouts,
//   babble counts, training iterations.
//
// Thread contract: route() is a pure function of the command, the limits
// and what `view` answers; it allocates only for reasons. RequestTracker
// is safe from any thread (a mutex; never the RT thread).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "handeye.h"
#include "handeye/behaviour.hpp"

namespace handeye {

// The goal ticket holds the IDL's client name, NUL included.
static_assert(sizeof(GoalTicket::client) == sizeof(handeye_Command::client),
              "GoalTicket::client must hold the IDL's string<48>");

struct RouterLimits {
  double workspace_radius_m = 1.0;                  ///< reach targets farther from the root
  std::uint32_t max_babble = 1'000'000;             ///< movements of one babble goal
  std::uint32_t max_train_iterations = 10'000'000;  ///< of one training run
  double max_timeout_s = 86'400;                    ///< of any goal
};

/// What route() asks of the daemon; answered from the DDS listener thread.
class RouterView {
 public:
  virtual ~RouterView() = default;
  /// Whether the RT control loop exists.
  virtual bool has_loop() const noexcept = 0;
  /// Whether an active behaviour takes goals of this kind (stop: always).
  virtual bool handles(GoalKind kind) const noexcept = 0;
  /// The status reply's text (the components).
  virtual std::string status_text() const = 0;
  /// A joint of the layout by name (move goals): its index and limits.
  struct Joint {
    std::uint32_t index = 0;
    double min = 0, max = 0;
  };
  virtual std::optional<Joint> joint(std::string_view name) const = 0;
};

enum class Route {
  reply,          ///< answered now: `reply`, `reason`
  goal,           ///< `goal` to the RT thread, which answers through its events
  estop,          ///< set the e-stop, answer `reason` (done)
  estop_release,  ///< release it, answer `reason` (done)
  manager,        ///< a job for the manager thread (reload, learner set, save, load, train)
};

struct Routed {
  Route route = Route::reply;
  handeye_ReplyKind reply = handeye_REPLY_REJECTED;
  std::string reason;
  Goal goal;  ///< Route::goal
};

/// The command's kind as a word ("reach", "learner set"), or null when the
/// kind is not one of the IDL's.
const char* command_name(int kind) noexcept;
/// The command's kind as sent: any int (a value outside the enum is not
/// loaded as the enum, which would be undefined).
int kind_of(const handeye_Command& c) noexcept;
/// The goal kind a command kind is, if it is a goal.
std::optional<GoalKind> goal_kind_of(int kind) noexcept;
/// A file a command may name: 1-64 of [A-Za-z0-9._-], not starting with '.'
/// (so never `..`, never a path): a file in the daemon's state directory.
bool is_state_file_name(std::string_view name) noexcept;

/// The bounded string `s` (char[N + 1] from idlc) as text, or why it is not:
/// bytes after the first NUL (an embedded NUL: the sample was zeroed before
/// the take), a control character, or not terminated within the field.
std::optional<std::string> text_problem(const char* s, std::size_t size);

Routed route(const handeye_Command& c, const RouterLimits& limits, const RouterView& view);

/// A sender's identity: its participant's GUID (16 bytes), DDS-free.
struct SenderId {
  std::array<std::uint8_t, 16> bytes{};
  bool operator==(const SenderId&) const = default;
};

/// The requests that have been accepted and not yet finally answered, by
/// (client, request id), with who sent them: a second request with an id
/// in flight is refused, the final reply finds its sender. Bounded: past
/// `capacity` requests in flight the oldest is forgotten (memory stays flat
/// whatever a client sends).
class RequestTracker {
 public:
  explicit RequestTracker(std::size_t capacity = 4096) : capacity_(capacity) {}
  enum class Begin { ok, in_flight, evicted };
  /// Records the request as in flight; `what` is what it is (for the reason
  /// a duplicate is refused with).
  Begin begin(std::string_view client, std::uint64_t id, const SenderId& sender,
              std::string_view what);
  /// What the request in flight under this key is, or empty.
  std::string in_flight_as(std::string_view client, std::uint64_t id) const;
  /// Whether any request in flight is `what` (a "train": a run going on or
  /// about to start).
  bool any_as(std::string_view what) const;
  /// The sender of a request in flight; `final`: forget it.
  std::optional<SenderId> sender(std::string_view client, std::uint64_t id, bool final);
  std::size_t size() const;

 private:
  struct Entry {
    std::string client;
    std::uint64_t id = 0;
    SenderId sender;
    std::string what;
  };
  std::vector<Entry>::const_iterator find(std::string_view client, std::uint64_t id) const;
  std::size_t capacity_;
  mutable std::mutex mutex_;
  std::vector<Entry> entries_;
};

}  // namespace handeye
