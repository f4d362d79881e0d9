// handeye::client against the real handeyed (a child process on the
// simulated robot and hold, loopback, a domain of this test's own): the
// status, joint states, a goal's progress and end, a rejection, streams
// from several threads, and a client destroyed with commands in flight.
#include "handeye/client.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <future>
#include <thread>
#include <vector>

#include "support/child_process.hpp"
#include "support/test_paths.hpp"

namespace handeye::client {
namespace {

constexpr std::uint32_t kDomain = 5;  // tests/CMakeLists.txt (and 6: nobody there)

class ClientTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = test::temp_dir("client-test");
    xml_ = test::source_dir() + "/etc/cyclonedds.xml";
    const std::string config = test::write_file(dir_, "handeyed.yaml",
        "daemon:\n  plugin_path: [" + test::plugin_dir() + "]\n  state_dir: " + dir_ +
        "/state\n  stats_period_s: 0\nexecutive:\n  period_s: 0.001\ndds:\n  config: " + xml_ +
        "\ncomponents:\n  - {name: robot, plugin: sim, kind: hardware, params: {world: " +
        test::source_dir() + "/etc/worlds/default.yaml}}\n  - {name: hold, plugin: hold, kind: behaviour}\n");
    daemon_ = new test::ChildProcess(
        {test::bin_dir() + "/handeyed", "--config", config, "--domain", std::to_string(kDomain)},
        {"CYCLONEDDS_URI=file://" + xml_}, dir_ + "/handeyed.log");
  }
  static void TearDownTestSuite() {
    daemon_->signal(SIGTERM);
    EXPECT_EQ(daemon_->wait(std::chrono::seconds(30)), 0) << test::read_file(dir_ + "/handeyed.log");
    delete daemon_;
  }
  static Options options() {
    Options o;
    o.domain = kDomain;
    o.config_file = xml_;
    return o;
  }
  static std::string dir_, xml_;
  static test::ChildProcess* daemon_;
};

std::string ClientTest::dir_, ClientTest::xml_;
test::ChildProcess* ClientTest::daemon_ = nullptr;

TEST_F(ClientTest, StatusAndJointStates) {
  Client c(options());
  ASSERT_TRUE(c.connected()) << c.error();
  const auto st = c.status(10.0);
  ASSERT_TRUE(st.has_value());
  EXPECT_EQ(st->state, "running");
  EXPECT_EQ(st->data_model_version, 9u);
  EXPECT_NE(st->components.find("robot hardware sim"), std::string::npos) << st->components;
  // read, not take: a second call sees the latched status again.
  EXPECT_TRUE(c.status(1.0).has_value());
  const auto js = c.joints(5.0);
  ASSERT_TRUE(js.has_value());
  EXPECT_EQ(js->position.size(), 5u);
}

TEST_F(ClientTest, AGoalReportsItsProgressAndEnds) {
  Client c(options());
  ASSERT_TRUE(c.connected()) << c.error();
  ASSERT_TRUE(c.status(10.0).has_value());
  std::atomic<int> accepted{0};
  Progress p;
  p.accepted = [&](const std::string& why) {
    EXPECT_NE(why.find("move"), std::string::npos) << why;
    ++accepted;
  };
  const Outcome o = c.call(Command::move({{"J2", 0.2}}), p, 5.0);
  EXPECT_EQ(o.kind, Outcome::Kind::done) << o.reason;
  EXPECT_EQ(o.reason, "move: arrived");
  EXPECT_GE(accepted.load(), 1);
  const Outcome back = c.call(Command::move({{"J2", 0.0}}), {}, 5.0);
  EXPECT_TRUE(back.ok()) << back.reason;
}

TEST_F(ClientTest, ARejectionSaysWhy) {
  Client c(options());
  ASSERT_TRUE(c.connected()) << c.error();
  const Outcome o = c.call(Command::reach(5, 0, 0), {}, 10.0);
  EXPECT_EQ(o.kind, Outcome::Kind::rejected);
  EXPECT_NE(o.reason.find("outside the workspace"), std::string::npos) << o.reason;
  const Outcome unknown = c.call(Command::move({{"nosuch", 0.1}}), {}, 10.0);
  EXPECT_EQ(unknown.kind, Outcome::Kind::rejected) << unknown.reason;
  EXPECT_NE(unknown.reason.find("nosuch"), std::string::npos) << unknown.reason;
}

TEST_F(ClientTest, CommandsFromSeveralThreadsEachGetTheirOwnEnd) {
  Client c(options());
  ASSERT_TRUE(c.connected()) << c.error();
  ASSERT_TRUE(c.status(10.0).has_value());
  std::atomic<long> joints{0};
  auto sub = c.on_joints([&](const JointStates&) { ++joints; });
  std::vector<std::thread> threads;
  std::atomic<int> done{0}, wrong{0};
  for (int t = 0; t < 4; ++t) {
    threads.emplace_back([&] {
      for (int k = 0; k < 25; ++k) {
        const Outcome o = c.call(Command::simple(Command::Kind::status), {}, 10.0);
        if (o.ok() && o.reason.find("robot hardware sim") != std::string::npos) ++done;
        else ++wrong;
      }
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_EQ(done.load(), 100);
  EXPECT_EQ(wrong.load(), 0);
  // The joint states stream on beside the commands (within their discovery).
  for (int i = 0; i < 500 && joints.load() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_GT(joints.load(), 0);
  sub.reset();
  const long after = joints.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(joints.load(), after) << "no callback after its subscription is gone";
}

TEST_F(ClientTest, ADestroyedClientEndsWhatIsInFlight) {
  std::future<Outcome> f;
  {
    Client c(options());
    ASSERT_TRUE(c.connected()) << c.error();
    // A goal that takes a while; the client goes before its end.
    f = c.send(Command::move({{"J2", 0.4}}), {}, 5.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(f.wait_for(std::chrono::seconds(1)), std::future_status::ready);
  const Outcome o = f.get();
  EXPECT_TRUE(o.kind == Outcome::Kind::no_daemon || o.ok()) << o.reason;
  Client again(options());
  ASSERT_TRUE(again.connected());
  EXPECT_TRUE(again.call(Command::move({{"J2", 0.0}}), {}, 10.0).ok());
}

TEST_F(ClientTest, ACommandSentAndNotAnsweredSaysTheDaemonMayHaveStartedIt) {
  Client c(options());
  ASSERT_TRUE(c.connected()) << c.error();
  // Answered once: the daemon's command reader and reply writer match.
  ASSERT_TRUE(c.call(Command::simple(Command::Kind::stop), {}, 10.0).ok());
  // A daemon that stops answering (stopped, its readers still matched: it
  // may have taken the command) is told apart from one that is not there.
  if (!daemon_->stop(std::chrono::seconds(10))) {
    daemon_->resume();  // the suite's other tests share it
    FAIL() << "the daemon did not stop";
  }
  const Outcome o = c.call(Command::simple(Command::Kind::stop), {}, 0.3);
  daemon_->resume();
  EXPECT_EQ(o.kind, Outcome::Kind::no_daemon);
  EXPECT_NE(o.reason.find("after the command was sent; the daemon may have started it"),
            std::string::npos)
      << o.reason;
  EXPECT_TRUE(c.call(Command::simple(Command::Kind::stop), {}, 10.0).ok());
}

TEST(Client, NoDaemonAndBadInputSayWhat) {
  Options o;
  o.domain = kDomain + 1;  // nobody there
  o.config_file = test::source_dir() + "/etc/cyclonedds.xml";
  Client c(o);
  ASSERT_TRUE(c.connected()) << c.error();
  EXPECT_EQ(c.failure(), Client::Failure::none);
  EXPECT_FALSE(c.status(0.2).has_value());
  const Outcome out = c.call(Command::simple(Command::Kind::home), {}, 0.2);
  EXPECT_EQ(out.kind, Outcome::Kind::no_daemon);
  EXPECT_NE(out.reason.find("no daemon answered on domain"), std::string::npos) << out.reason;

  Options bad = o;
  bad.config_file = "/nonexistent/cyclonedds.xml";
  Client b(bad);
  EXPECT_FALSE(b.connected());
  EXPECT_NE(b.error().find("/nonexistent/cyclonedds.xml"), std::string::npos) << b.error();
  EXPECT_EQ(b.failure(), Client::Failure::options);
  EXPECT_EQ(b.call(Command::simple(Command::Kind::stop)).kind, Outcome::Kind::no_daemon);

  Options id = o;
  id.identity = "/nonexistent/alice";
  Client i(id);
  EXPECT_FALSE(i.connected());
  EXPECT_NE(i.error().find("/nonexistent"), std::string::npos) << i.error();
  EXPECT_EQ(i.failure(), Client::Failure::options);

  Options name = o;
  name.name = std::string(49, 'x');
  Client n(name);
  EXPECT_FALSE(n.connected());
  EXPECT_NE(n.error().find("longer than 48"), std::string::npos) << n.error();
  EXPECT_EQ(n.failure(), Client::Failure::options);

  // A configuration DDS does not take is DDS refusing it, not bad options.
  const std::string xml = ::testing::TempDir() + "/handeye-client-bad.xml";
  {
    std::ofstream f(xml);
    f << "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"no-such-if0\"/>"
         "</Interfaces></General></Domain></CycloneDDS>\n";
  }
  Options refused = o;
  refused.config_file = xml;
  Client r(refused);
  EXPECT_FALSE(r.connected());
  EXPECT_EQ(r.failure(), Client::Failure::dds) << r.error();
  std::remove(xml.c_str());
}

}  // namespace
}  // namespace handeye::client
