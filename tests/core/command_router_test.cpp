// The command router without DDS: the inputs an outside client found,
// byte for byte as Cyclone hands them to the listener (the sample zeroed
// before the take, each bounded string copied with its wire length).
#include "command_router.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>

namespace handeye {
namespace {

class FakeView final : public RouterView {
 public:
  bool has_loop() const noexcept override { return loop; }
  bool handles(GoalKind kind) const noexcept override {
    return kind == GoalKind::stop || (takes & (1u << static_cast<int>(kind))) != 0;
  }
  std::string status_text() const override { return "robot hardware sim 1 active\n"; }
  std::optional<Joint> joint(std::string_view name) const override {
    if (name == "J1") return Joint{0, -0.3, 0.32};
    if (name == "pan") return Joint{3, -0.5, 0.5};
    return std::nullopt;
  }
  bool loop = true;
  std::uint32_t takes = ~0u;
};

handeye_Command command(handeye_CommandKind kind, const char* client = "cli-1@host") {
  handeye_Command c;
  std::memset(&c, 0, sizeof c);
  std::strncpy(c.client, client, sizeof c.client - 1);
  c.request_id = 7;
  c.kind = kind;
  return c;
}

// A field as the listener's zeroed sample has it after the take.
template <std::size_t N>
void set(char (&field)[N], const char* text) {
  std::memset(field, 0, N);
  std::strncpy(field, text, N - 1);
}

Routed route_of(const handeye_Command& c, const FakeView& view = FakeView()) {
  return route(c, RouterLimits(), view);
}

void expect_rejected(const handeye_Command& c, const std::string& part) {
  const Routed r = route_of(c);
  EXPECT_EQ(r.route, Route::reply) << r.reason;
  EXPECT_EQ(r.reply, handeye_REPLY_REJECTED) << r.reason;
  EXPECT_NE(r.reason.find(part), std::string::npos) << "'" << r.reason << "' lacks '" << part << "'";
}

TEST(CommandRouter, AWellFormedGoalGoesToTheRtThreadWithItsTicket) {
  handeye_Command c = command(handeye_CMD_REACH);
  c.target[0] = 0.3;
  c.target[2] = 0.05;
  c.tolerance = 0.01;
  c.timeout_s = 30;
  const Routed r = route_of(c);
  ASSERT_EQ(r.route, Route::goal) << r.reason;
  EXPECT_EQ(r.goal.kind, GoalKind::reach);
  EXPECT_STREQ(r.goal.ticket.client, "cli-1@host");
  EXPECT_EQ(r.goal.ticket.request_id, 7u);
  EXPECT_DOUBLE_EQ(r.goal.target[0], 0.3);
  EXPECT_DOUBLE_EQ(r.goal.timeout_s, 30);
}

TEST(CommandRouter, AnEmptyClientNameIsRefusedAtOnceForEveryKind) {
  // It used to be routed: a stop or look from "" moved the head and was
  // never answered.
  for (handeye_CommandKind k : {handeye_CMD_STOP, handeye_CMD_LOOK, handeye_CMD_STATUS,
                                handeye_CMD_SAVE, handeye_CMD_ESTOP, handeye_CMD_CLEAR_OBSTACLES}) {
    expect_rejected(command(k, ""), "the client name is empty");
  }
}

TEST(CommandRouter, ClearingTheObstacleMapIsTheManagersForItWritesItsFile) {
  // Never answered on Cyclone's receive thread: the map's file is written
  // (and synced) on the manager thread.
  const Routed r = route_of(command(handeye_CMD_CLEAR_OBSTACLES));
  EXPECT_EQ(r.route, Route::manager);
  EXPECT_STREQ(command_name(handeye_CMD_CLEAR_OBSTACLES), "obstacles clear");
}

TEST(CommandRouter, TheWorkspaceSurveyIsAGoalForTheBehaviours) {
  // The behaviour that knows the arm (reach) surveys it, a few predictions
  // a cycle; the latest kind on the wire.
  const Routed r = route_of(command(handeye_CMD_WORKSPACE));
  EXPECT_EQ(r.route, Route::goal);
  EXPECT_EQ(r.goal.kind, GoalKind::workspace);
  EXPECT_STREQ(command_name(handeye_CMD_WORKSPACE), "workspace");
  EXPECT_STREQ(goal_name(GoalKind::workspace), "workspace");
  EXPECT_EQ(command_name(handeye_CMD_WORKSPACE + 1), nullptr);
}

TEST(CommandRouter, EmbeddedNulsAndControlCharactersAreRefused) {
  handeye_Command c = command(handeye_CMD_STATUS, "alice");
  // "alice\0mallory": the wire's string, as the listener's zeroed sample has it.
  std::memcpy(c.client, "alice\0mallory", 14);
  expect_rejected(c, "the client name has an embedded NUL at byte 5");
  c = command(handeye_CMD_STATUS, "bad\nname");
  expect_rejected(c, "control character at byte 3");
  c = command(handeye_CMD_RELOAD);
  std::memcpy(c.name, "robot\0x", 8);
  expect_rejected(c, "the name has an embedded NUL");
  c = command(handeye_CMD_STATUS);
  std::memset(c.client, 'a', sizeof c.client);  // no terminator in the field
  expect_rejected(c, "is not terminated");
}

TEST(CommandRouter, PluginsAreNamesAndModelFilesAreFileNamesInTheStateDirectory) {
  handeye_Command c = command(handeye_CMD_SET_LEARNER);
  set(c.name, "forward");
  for (const char* bad : {"/some/dir/p", "../lwpr", "lib/evil", "p.so", "a b"}) {
    set(c.value, bad);
    expect_rejected(c, "is not a plugin name");
  }
  set(c.value, "issgpr");
  EXPECT_EQ(route_of(c).route, Route::manager);

  for (handeye_CommandKind k : {handeye_CMD_LOAD, handeye_CMD_SAVE}) {
    c = command(k);
    set(c.name, "forward");
    for (const char* bad : {"/etc/shadow", "../forward.lwpr", "..", ".hidden", "a/b", "x\\y"}) {
      set(c.value, bad);
      expect_rejected(c, "is not a file name in the state directory");
    }
    set(c.value, "forward-copy.lwpr");
    EXPECT_EQ(route_of(c).route, Route::manager);
    set(c.name, "");
    expect_rejected(c, "a file is for one network");
  }
  EXPECT_TRUE(is_state_file_name("forward.lwpr"));
  EXPECT_FALSE(is_state_file_name(std::string(65, 'a')));
}

TEST(CommandRouter, NumbersOutOfRangeAreRefused) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  handeye_Command c = command(handeye_CMD_BABBLE);
  c.count = 6;
  for (double t : {nan, -1.0, 1e9, std::numeric_limits<double>::infinity()}) {
    c.timeout_s = t;
    expect_rejected(c, "the timeout must be finite");
  }
  c.timeout_s = 1e-9;
  EXPECT_EQ(route_of(c).route, Route::goal) << "a tiny timeout is a timeout, honoured by babble";
  c.count = 0;
  expect_rejected(c, "how many movements");
  c.count = 1'000'001;
  expect_rejected(c, "how many movements");
  c.count = 6;
  c.seed = 0xFFFF'FFFF'FFFF'FFFFull;
  c.fixations_only = true;
  const Routed babble = route_of(c);
  ASSERT_EQ(babble.route, Route::goal) << "every seed is a seed";
  EXPECT_EQ(babble.goal.seed, 0xFFFF'FFFF'FFFF'FFFFull);
  EXPECT_TRUE(babble.goal.fixations_only);
  const unsigned char two = 2;  // a boolean's byte that no deserialiser should pass on
  std::memcpy(&c.fixations_only, &two, 1);
  expect_rejected(c, "fixations_only is 2, not true or false");

  c = command(handeye_CMD_TRAIN);
  c.count = 4294967295u;
  expect_rejected(c, "at most 10000000 in one run");
  c.count = 0;
  EXPECT_EQ(route_of(c).route, Route::manager) << "0: the paper's 44,800";

  c = command(handeye_CMD_REACH);
  c.target[0] = nan;
  expect_rejected(c, "not finite");
  c.target[0] = 5;
  expect_rejected(c, "outside the workspace");
  c.target[0] = 0.3;
  c.tolerance = -1;
  expect_rejected(c, "tolerance");
  c = command(handeye_CMD_LOOK);
  c.target[1] = std::numeric_limits<double>::infinity();
  expect_rejected(c, "not finite");
}

TEST(CommandRouter, UnknownKindsAndGoalsNobodyTakesAreRefused) {
  handeye_Command c = command(handeye_CMD_STATUS);
  const int unknown = 99;  // as a client on another data model sends it
  static_assert(sizeof c.kind == sizeof unknown);
  std::memcpy(&c.kind, &unknown, sizeof unknown);
  expect_rejected(c, "unknown command 99");
  FakeView view;
  view.takes = 0;
  c = command(handeye_CMD_EXPLORE);
  Routed r = route_of(c, view);
  EXPECT_EQ(r.route, Route::reply);
  EXPECT_EQ(r.reason, "explore: no active behaviour takes it");
  c = command(handeye_CMD_STOP);
  EXPECT_EQ(route_of(c, view).route, Route::goal) << "stop is always taken";
  view.loop = false;
  r = route_of(command(handeye_CMD_ESTOP), view);
  EXPECT_EQ(r.reply, handeye_REPLY_FAILED);
}

TEST(CommandRouter, AMoveNamesJointsOnceWithinTheirLimits) {
  handeye_Command c = command(handeye_CMD_MOVE);
  c.joint_count = 2;
  set(c.joints[0], "pan");
  set(c.joints[1], "J1");
  c.positions[0] = 0.25;
  c.positions[1] = -0.3;
  const Routed r = route_of(c);
  ASSERT_EQ(r.route, Route::goal) << r.reason;
  EXPECT_EQ(r.goal.kind, GoalKind::move);
  ASSERT_EQ(r.goal.joint_count, 2u);
  EXPECT_EQ(r.goal.joint[0], 3u);
  EXPECT_EQ(r.goal.joint[1], 0u);
  EXPECT_EQ(r.goal.position[0], 0.25);
  EXPECT_EQ(r.goal.position[1], -0.3);

  handeye_Command bad = c;
  bad.joint_count = 0;
  expect_rejected(bad, "move: how many joints? (joint_count 0, 1..8)");
  bad.joint_count = 9;
  expect_rejected(bad, "move: how many joints? (joint_count 9, 1..8)");
  bad = c;
  set(bad.joints[1], "elbow");
  expect_rejected(bad, "move: no joint named 'elbow'");
  bad = c;
  set(bad.joints[1], "pan");
  expect_rejected(bad, "move: joint 'pan' is given twice");
  bad = c;
  bad.positions[1] = 0.4;
  expect_rejected(bad, "move: J1=0.4 rad is outside its limits [-0.3, 0.32]");
  bad.positions[1] = std::numeric_limits<double>::quiet_NaN();
  expect_rejected(bad, "move: J1=nan rad is outside its limits");
  bad = c;
  bad.joints[0][10] = 'x';  // past the terminating NUL
  expect_rejected(bad, "move: joint 0's name has an embedded NUL at byte 3");
}

TEST(CommandRouter, StatusAndEstopAreAnsweredAtOnce) {
  Routed r = route_of(command(handeye_CMD_STATUS));
  EXPECT_EQ(r.route, Route::reply);
  EXPECT_EQ(r.reply, handeye_REPLY_DONE);
  EXPECT_EQ(r.reason, "robot hardware sim 1 active\n");
  EXPECT_EQ(route_of(command(handeye_CMD_ESTOP)).route, Route::estop);
  EXPECT_EQ(route_of(command(handeye_CMD_ESTOP_RELEASE)).route, Route::estop_release);
}

TEST(RequestTracker, AnIdInFlightIsRefusedUntilItsFinalReply) {
  RequestTracker t(3);
  SenderId a, b;
  a.bytes[0] = 1;
  b.bytes[0] = 2;
  EXPECT_EQ(t.begin("cli", 1, a, "babble"), RequestTracker::Begin::ok);
  EXPECT_EQ(t.begin("cli", 1, b, "status"), RequestTracker::Begin::in_flight);
  EXPECT_EQ(t.in_flight_as("cli", 1), "babble");
  EXPECT_EQ(t.begin("other", 1, b, "status"), RequestTracker::Begin::ok) << "ids are per client";
  ASSERT_TRUE(t.sender("cli", 1, false).has_value()) << "a progress reply keeps it";
  EXPECT_EQ(*t.sender("cli", 1, true), a);
  EXPECT_FALSE(t.sender("cli", 1, false).has_value());
  EXPECT_EQ(t.in_flight_as("cli", 1), "");
  // Bounded: the oldest goes.
  EXPECT_EQ(t.begin("c", 1, a, "x"), RequestTracker::Begin::ok);
  EXPECT_EQ(t.begin("c", 2, a, "x"), RequestTracker::Begin::ok);
  EXPECT_EQ(t.begin("c", 3, a, "x"), RequestTracker::Begin::evicted);
  EXPECT_EQ(t.size(), 3u);
  EXPECT_EQ(t.in_flight_as("other", 1), "");
}

}  // namespace
}  // namespace handeye
