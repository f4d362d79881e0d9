// libFuzzer target: a DDS command, as the bytes of the listener's sample
// after a take (any bytes: another implementation may send anything the
// wire format allows), through the router and the request tracker. The
// router answers every command with a reason or routes it, and what it
// routes is within the limits the IDL states.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "command_router.hpp"

namespace {

class View final : public handeye::RouterView {
 public:
  bool has_loop() const noexcept override { return true; }
  bool handles(handeye::GoalKind) const noexcept override { return true; }
  std::string status_text() const override { return "status"; }
  std::optional<Joint> joint(std::string_view name) const override {
    if (name == "J1") return Joint{0, -1.0, 1.0};
    if (name == "pan") return Joint{3, -0.5, 0.5};
    return std::nullopt;
  }
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace handeye;
  static RequestTracker tracker(64);
  handeye_Command c;
  std::memset(&c, 0, sizeof c);
  std::memcpy(&c, data, std::min(size, sizeof c));
  const RouterLimits limits;
  const Routed r = route(c, limits, View());
  if (r.route == Route::reply && r.reason.empty()) __builtin_trap();
  if (r.route == Route::goal) {
    const Goal& g = r.goal;
    if (std::strlen(g.ticket.client) == 0) __builtin_trap();
    if (!(g.timeout_s >= 0 && g.timeout_s <= limits.max_timeout_s)) __builtin_trap();
    if (g.kind == GoalKind::reach &&
        !(std::sqrt(g.target[0] * g.target[0] + g.target[1] * g.target[1] +
                    g.target[2] * g.target[2]) <= limits.workspace_radius_m))
      __builtin_trap();
    if (g.kind == GoalKind::babble && (g.count == 0 || g.count > limits.max_babble)) __builtin_trap();
  }
  if (r.route == Route::manager) {
    const int kind = kind_of(c);
    if (kind == handeye_CMD_TRAIN && c.count > limits.max_train_iterations) __builtin_trap();
    if ((kind == handeye_CMD_SAVE || kind == handeye_CMD_LOAD) && c.value[0] != '\0' &&
        (std::strchr(c.value, '/') != nullptr || c.value[0] == '.'))
      __builtin_trap();
  }
  if (r.route == Route::goal || r.route == Route::manager) {
    SenderId s;
    const auto b = tracker.begin(c.client, c.request_id, s, "x");
    if (b == RequestTracker::Begin::in_flight && tracker.in_flight_as(c.client, c.request_id).empty())
      __builtin_trap();
    if (size % 2 == 0) (void)tracker.sender(c.client, c.request_id, true);
    if (tracker.size() > 64) __builtin_trap();
  }
  return 0;
}
