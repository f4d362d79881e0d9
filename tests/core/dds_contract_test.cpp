// The command contract over DDS, as an outside client written from the IDL
// alone sees it: several raw Cyclone participants against the real handeyed
// (a child process on the simulated robot, loopback, domain 7).
// - Every command gets exactly one final reply: a move taken over by another
//   client's move ends, saying by whom.
// - A refusal of a command that reuses a request id in flight answers that
//   command alone (Reply.reused_id, Reply.command_kind).
// - The goals of a client that left the domain end after the grace.
// - train cancel of an unknown network fails naming it; a stop says what
//   training it ended.
// - The joint states keep coming under a command flood (the state publisher
//   has a thread of its own).
#include <dds/dds.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "handeye.h"
#include "handeye/files.hpp"
#include "handeye_dds.hpp"
#include "sample_store.hpp"
#include "support/child_process.hpp"
#include "support/test_paths.hpp"

namespace handeye {
namespace {

constexpr std::uint32_t kDomain = 7;  // tests/CMakeLists.txt
using Clock = std::chrono::steady_clock;
namespace m = ddsmodel;

std::string xml_path() { return test::source_dir() + "/etc/cyclonedds.xml"; }

// One outside client: a participant of its own, with the command writer and
// the reply and event readers as the IDL's QoS says.
class RawClient {
 public:
  /// `keep_all`: replies are kept however many arrive between takes (a
  /// flood's), where the IDL's client reader keeps the last 256.
  explicit RawClient(std::string name, bool keep_all = false) : name_(std::move(name)) {
    std::string xml;
    EXPECT_TRUE(read_file(xml_path(), xml).ok());
    domain_ = dds_create_domain(kDomain, xml.c_str());
    participant_ = dds_create_participant(kDomain, nullptr, nullptr);
    EXPECT_GT(participant_, 0);
    const dds_entity_t pub = m::publisher(participant_), sub = m::subscriber(participant_);
    writer_ = m::writer(pub, m::create_topic(participant_, m::Topic::command), m::Topic::command);
    const dds_entity_t reply_topic = m::create_topic(participant_, m::Topic::reply);
    if (keep_all) {
      dds_qos_t* q = dds_create_qos();
      dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
      dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
      replies_ = dds_create_reader(sub, reply_topic, q, nullptr);
      dds_delete_qos(q);
    } else {
      replies_ = m::reader(sub, reply_topic, m::Topic::reply);
    }
    events_ = m::reader(sub, m::create_topic(participant_, m::Topic::events), m::Topic::events);
    joints_ = m::reader(sub, m::create_topic(participant_, m::Topic::joints), m::Topic::joints);
  }
  ~RawClient() { leave(); }
  RawClient(const RawClient&) = delete;
  RawClient& operator=(const RawClient&) = delete;

  const std::string& name() const { return name_; }

  /// Deletes the participant (it leaves the domain), as a client that
  /// exits does.
  void leave() {
    if (participant_ > 0) dds_delete(participant_);
    participant_ = 0;
    if (domain_ > 0) dds_delete(domain_);
    domain_ = 0;
  }

  /// Waits until the daemon's command reader and reply writer match ours.
  bool matched(std::chrono::seconds within = std::chrono::seconds(30)) {
    const auto end = Clock::now() + within;
    while (Clock::now() < end) {
      dds_publication_matched_status_t pm{};
      dds_subscription_matched_status_t sm{};
      dds_get_publication_matched_status(writer_, &pm);
      dds_get_subscription_matched_status(replies_, &sm);
      if (pm.current_count > 0 && sm.current_count > 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }

  handeye_Command command(handeye_CommandKind kind, std::uint64_t id) const {
    handeye_Command c{};
    m::copy(c.client, name_);
    c.request_id = id;
    c.kind = kind;
    return c;
  }
  handeye_Command move(std::uint64_t id, const char* joint, double position) const {
    handeye_Command c = command(handeye_CMD_MOVE, id);
    c.joint_count = 1;
    m::copy(c.joints[0], std::string(joint));
    c.positions[0] = position;
    return c;
  }
  void send(const handeye_Command& c) { ASSERT_GE(dds_write(writer_, &c), 0); }

  /// Every reply to this client taken so far (and kept).
  const std::vector<handeye_Reply>& replies() {
    handeye_Reply r{};
    void* samples[1] = {&r};
    dds_sample_info_t info[1];
    while (dds_take(replies_, samples, info, 1, 1) > 0) {
      if (info[0].valid_data && name_ == r.client) got_.push_back(r);
    }
    return got_;
  }
  /// Waits for a reply that `pred` accepts, and returns it.
  std::optional<handeye_Reply> reply(const std::function<bool(const handeye_Reply&)>& pred,
                                     std::chrono::seconds within = std::chrono::seconds(30)) {
    const auto end = Clock::now() + within;
    for (;;) {
      for (const handeye_Reply& r : replies()) {
        if (pred(r)) return r;
      }
      if (Clock::now() > end) return std::nullopt;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }
  std::optional<handeye_Reply> final_of(std::uint64_t id, std::chrono::seconds within = std::chrono::seconds(30)) {
    return reply([id](const handeye_Reply& r) { return r.request_id == id && r.kind != handeye_REPLY_ACCEPTED && !r.reused_id; },
                 within);
  }
  int finals_of(std::uint64_t id) {
    int n = 0;
    for (const handeye_Reply& r : replies()) n += r.request_id == id && r.kind != handeye_REPLY_ACCEPTED && !r.reused_id;
    return n;
  }

  /// Waits for an event that `pred` accepts.
  std::optional<handeye_Event> event(const std::function<bool(const handeye_Event&)>& pred,
                                     std::chrono::seconds within) {
    const auto end = Clock::now() + within;
    handeye_Event e{};
    void* samples[1] = {&e};
    dds_sample_info_t info[1];
    while (Clock::now() < end) {
      while (dds_take(events_, samples, info, 1, 1) > 0) {
        if (info[0].valid_data && pred(e)) return e;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return std::nullopt;
  }

  /// Joint `i`'s newest measured position.
  std::optional<double> joint(std::uint32_t i) {
    handeye_JointStates js{};
    void* samples[1] = {&js};
    dds_sample_info_t info[1];
    const auto end = Clock::now() + std::chrono::seconds(30);
    while (Clock::now() < end) {
      if (dds_take(joints_, samples, info, 1, 1) > 0 && info[0].valid_data && i < js.count)
        return js.position[i];
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return std::nullopt;
  }
  /// The arrival times of the joint states taken.
  std::size_t take_joints(std::vector<Clock::time_point>& at) {
    handeye_JointStates js{};
    void* samples[1] = {&js};
    dds_sample_info_t info[1];
    std::size_t n = 0;
    while (dds_take(joints_, samples, info, 1, 1) > 0) {
      if (!info[0].valid_data) continue;
      at.push_back(Clock::now());
      ++n;
    }
    return n;
  }

 private:
  std::string name_;
  dds_entity_t domain_ = 0, participant_ = 0, writer_ = 0, replies_ = 0, events_ = 0, joints_ = 0;
  std::vector<handeye_Reply> got_;
};

class DdsContract : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test::temp_dir("dds-contract-test");
    std::filesystem::create_directories(dir_ + "/state");
    // Stored samples for the forward network, so that a training run has
    // something to take long over.
    {
      SampleStore store;
      ASSERT_TRUE(store.open(dir_ + "/state/forward.samples", 2, 1).ok());
      for (int k = 0; k < 300; ++k) {
        const double x[2] = {std::sin(k * 0.37), std::cos(k * 0.91)};
        const double y[1] = {x[0] * x[1]};
        ASSERT_TRUE(store.append(x, y).ok());
      }
      ASSERT_TRUE(store.sync().ok());
    }
    // hold moves slowly (0.02 rad/s: a move of 0.3 rad takes 28 s), so that
    // a move is still under way when the next command comes.
    const std::string config = test::write_file(dir_, "handeyed.yaml",
        "daemon:\n  plugin_path: [" + test::plugin_dir() + "]\n  state_dir: " + dir_ +
        "/state\n  stats_period_s: 0\nexecutive:\n  period_s: 0.001\ndds:\n  config: " + xml_path() +
        "\n  orphan_grace_s: 0.5\ncomponents:\n"
        "  - {name: robot, plugin: sim, kind: hardware, params: {world: " + test::source_dir() +
        "/etc/worlds/default.yaml}}\n"
        "  - {name: hold, plugin: hold, kind: behaviour, params: {move_speed: 0.02}}\n"
        "  - {name: forward, plugin: lwpr, kind: learner, inputs: [x, y], outputs: [j1],\n"
        "     params: {init_D: 25, init_alpha: 100, w_gen: 0.2}}\n");
    daemon_ = new test::ChildProcess(
        {test::bin_dir() + "/handeyed", "--config", config, "--domain", std::to_string(kDomain)},
        {"CYCLONEDDS_URI=file://" + xml_path()}, dir_ + "/handeyed.log");
  }
  static void TearDownTestSuite() {
    daemon_->signal(SIGTERM);
    EXPECT_EQ(daemon_->wait(std::chrono::seconds(30)), 0) << test::read_file(dir_ + "/handeyed.log");
    delete daemon_;
  }
  // Ends whatever runs, and waits until the stop is answered.
  static void stop_all(RawClient& c, std::uint64_t id) {
    c.send(c.command(handeye_CMD_STOP, id));
    ASSERT_TRUE(c.final_of(id).has_value());
  }
  static std::string log() { return test::read_file(dir_ + "/handeyed.log"); }
  static std::string dir_;
  static test::ChildProcess* daemon_;
};

std::string DdsContract::dir_;
test::ChildProcess* DdsContract::daemon_ = nullptr;

TEST_F(DdsContract, AMoveTakenOverByAnotherClientsMoveEndsSayingByWhom) {
  RawClient a("client-a"), b("client-b");
  ASSERT_TRUE(a.matched() && b.matched());
  a.send(a.move(1, "J1", 0.3));
  ASSERT_TRUE(a.reply([](const handeye_Reply& r) { return r.request_id == 1 && r.kind == handeye_REPLY_ACCEPTED; }))
      << log();
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  const auto j2 = b.joint(1);
  ASSERT_TRUE(j2.has_value());
  b.send(b.move(7, "J2", *j2 + 0.002));  // a short move: done in well under a second
  const auto a_end = a.final_of(1);
  ASSERT_TRUE(a_end.has_value()) << "the first move got no final reply\n" << log();
  EXPECT_EQ(a_end->kind, handeye_REPLY_FAILED);
  EXPECT_STREQ(a_end->reason, "move: preempted by client-b's move (request 7)");
  EXPECT_EQ(a_end->command_kind, handeye_CMD_MOVE);
  const auto b_end = b.final_of(7, std::chrono::seconds(60));
  ASSERT_TRUE(b_end.has_value());
  EXPECT_EQ(b_end->kind, handeye_REPLY_DONE) << b_end->reason;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(a.finals_of(1), 1) << "exactly one final reply";
  EXPECT_EQ(b.finals_of(7), 1);
}

TEST_F(DdsContract, ARefusalOfAReusedRequestIdAnswersTheRefusedCommandOnly) {
  RawClient c("client-reuse");
  ASSERT_TRUE(c.matched());
  constexpr std::uint64_t kId = 18446744073709551615ull;  // 2^64 - 1
  c.send(c.move(kId, "J1", -0.3));
  ASSERT_TRUE(c.reply([](const handeye_Reply& r) { return r.request_id == kId && r.kind == handeye_REPLY_ACCEPTED; }))
      << log();
  handeye_Command look = c.command(handeye_CMD_LOOK, kId);
  look.target[0] = 0.3;
  c.send(c.command(handeye_CMD_STATUS, kId));
  c.send(look);
  const auto refused = [](handeye_CommandKind k) {
    return [k](const handeye_Reply& r) { return r.request_id == kId && r.reused_id && r.command_kind == k; };
  };
  const auto status = c.reply(refused(handeye_CMD_STATUS));
  ASSERT_TRUE(status.has_value()) << log();
  EXPECT_EQ(status->kind, handeye_REPLY_REJECTED);
  EXPECT_NE(std::string(status->reason).find("is still in flight (move)"), std::string::npos) << status->reason;
  ASSERT_TRUE(c.reply(refused(handeye_CMD_LOOK)).has_value());
  // The move goes on: its own replies are not refusals, and its final one
  // comes when it is stopped.
  for (const handeye_Reply& r : c.replies()) {
    if (r.request_id == kId && !r.reused_id) {
      EXPECT_EQ(r.command_kind, handeye_CMD_MOVE);
      EXPECT_EQ(r.kind, handeye_REPLY_ACCEPTED) << r.reason;
    }
  }
  stop_all(c, 5);
  const auto end = c.final_of(kId);
  ASSERT_TRUE(end.has_value());
  EXPECT_EQ(end->kind, handeye_REPLY_FAILED);
  EXPECT_STREQ(end->reason, "move: stopped");
  EXPECT_EQ(end->command_kind, handeye_CMD_MOVE);
}

TEST_F(DdsContract, AGoalWhoseClientLeftTheDomainEndsAfterTheGrace) {
  RawClient watcher("watcher");
  ASSERT_TRUE(watcher.matched());
  auto gone = std::make_unique<RawClient>("client-gone");
  ASSERT_TRUE(gone->matched());
  gone->send(gone->move(3, "J1", 0.3));
  ASSERT_TRUE(gone->reply([](const handeye_Reply& r) { return r.request_id == 3 && r.kind == handeye_REPLY_ACCEPTED; }));
  const auto left = Clock::now();
  gone->leave();
  const auto ended = watcher.event(
      [](const handeye_Event& e) {
        return std::string(e.client) == "client-gone" && e.request_id == 3 && e.kind == handeye_EV_GOAL_FAILED;
      },
      std::chrono::seconds(60));
  ASSERT_TRUE(ended.has_value()) << "the goal ran on after its client left\n" << log();
  EXPECT_NE(std::string(ended->text).find("its client left the domain"), std::string::npos) << ended->text;
  EXPECT_GE(Clock::now() - left, std::chrono::milliseconds(500)) << "not before the grace";
}

TEST_F(DdsContract, TrainCancelNamesAnUnknownNetworkAndAStopSaysWhatTrainingItEnded) {
  RawClient c("client-train");
  ASSERT_TRUE(c.matched());
  handeye_Command cancel = c.command(handeye_CMD_TRAIN_CANCEL, 1);
  m::copy(cancel.name, std::string("nosuch"));
  c.send(cancel);
  const auto refused = c.final_of(1);
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->kind, handeye_REPLY_FAILED);
  EXPECT_STREQ(refused->reason, "train cancel: no network named 'nosuch' (the networks: forward)");

  handeye_Command train = c.command(handeye_CMD_TRAIN, 2);
  train.count = 10'000'000;
  c.send(train);
  ASSERT_TRUE(c.reply([](const handeye_Reply& r) { return r.request_id == 2 && r.kind == handeye_REPLY_ACCEPTED; }))
      << log();
  c.send(c.command(handeye_CMD_STOP, 3));
  const auto stopped = c.final_of(3);
  ASSERT_TRUE(stopped.has_value());
  EXPECT_EQ(stopped->kind, handeye_REPLY_DONE);
  EXPECT_STREQ(stopped->reason, "stop: cancelled training on forward (nothing ran on the arm)");
  const auto trained = c.final_of(2);
  ASSERT_TRUE(trained.has_value());
  EXPECT_EQ(trained->kind, handeye_REPLY_FAILED);
  EXPECT_NE(std::string(trained->reason).find("cancelled"), std::string::npos) << trained->reason;

  // With nothing running, a stop says so.
  c.send(c.command(handeye_CMD_STOP, 4));
  const auto idle = c.final_of(4);
  ASSERT_TRUE(idle.has_value());
  EXPECT_STREQ(idle->reason, "stop: nothing was running");
}

TEST_F(DdsContract, TheJointStatesKeepComingUnderACommandFlood) {
  // 100 Hz joint states while 20,000 commands arrive as fast as the writer
  // sends them: the state publisher has a thread of its own, so no gap is
  // long. (The figure, against the rate: handeye-bench dds --flood.)
  RawClient flood("flood", true), reader("joint-reader");
  ASSERT_TRUE(flood.matched() && reader.matched());
  std::vector<Clock::time_point> at;
  const auto start = Clock::now();
  while (reader.take_joints(at) == 0 && Clock::now() - start < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  ASSERT_FALSE(at.empty());
  at.clear();
  std::atomic<bool> sending{true};
  std::thread sender([&] {
    for (std::uint64_t i = 0; i < 20'000; ++i) {
      handeye_Command c = flood.command(i % 2 == 0 ? handeye_CMD_STATUS : handeye_CMD_REACH, 1000 + i);
      c.target[0] = 5;  // outside the workspace: refused at once
      flood.send(c);
    }
    sending = false;
  });
  while (sending) {
    reader.take_joints(at);
    (void)flood.replies();  // the client's reply reader keeps the last 256: take them as they come
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  sender.join();
  reader.take_joints(at);
  ASSERT_GE(at.size(), 5u);
  std::chrono::nanoseconds worst{0};
  for (std::size_t i = 1; i < at.size(); ++i) worst = std::max(worst, at[i] - at[i - 1]);
  // Generous (the machine is shared): 50 periods.
  EXPECT_LT(worst, std::chrono::milliseconds(500)) << at.size() << " joint states";
  // Every command answered, none twice.
  ASSERT_TRUE(flood.reply([](const handeye_Reply& r) { return r.request_id == 1000 + 19'999; },
                          std::chrono::seconds(60)))
      << flood.replies().size() << " replies";
  std::vector<int> seen(20'000, 0);
  for (const handeye_Reply& r : flood.replies()) {
    if (r.request_id >= 1000 && r.request_id < 21'000) ++seen[r.request_id - 1000];
  }
  EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), 20'000);
  // The thread is there, by name.
  bool found = false;
  for (const auto& t : std::filesystem::directory_iterator("/proc/" + std::to_string(daemon_->pid()) + "/task")) {
    found = found || test::read_file(t.path().string() + "/comm").rfind("handeye-state", 0) == 0;
  }
  EXPECT_TRUE(found) << "no handeye-state thread";
}

}  // namespace
}  // namespace handeye
