// A client of handeyed written with eProsima Fast DDS 2.9 (a ROS 2 user's
// usual DDS) from idl/handeye.idl alone, with types from fastddsgen (no
// -typeobject: see docs/architecture.md, "Other vendors"), default resource
// limits, on loopback only:
//
//   fastdds_client DOMAIN status            the latched status (exit 0, or 3)
//   fastdds_client DOMAIN move NAME RAD     a goal: its replies, then the end
//   fastdds_client DOMAIN reach X Y Z       a reach (rejections say why)
//   fastdds_client DOMAIN estop [release]   the e-stop and its release
//   fastdds_client DOMAIN burst N           N commands one after another
//
// Prints each reply as "KIND: REASON"; exit 0 done, 1 rejected or failed,
// 3 nothing answered.
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>

#include "handeyePubSubTypes.h"

using namespace eprosima::fastdds::dds;
using eprosima::fastdds::rtps::UDPv4TransportDescriptor;
using eprosima::fastrtps::rtps::IPLocator;
using eprosima::fastrtps::rtps::Locator_t;
using Clock = std::chrono::steady_clock;

namespace {

// What a Fast DDS participant must set to meet the daemon on its loopback
// profile (etc/cyclonedds.xml): UDPv4 on 127.0.0.1 only (no shared memory,
// which Cyclone does not speak), and unicast discovery of 127.0.0.1, since
// lo carries no multicast.
DomainParticipantQos loopback_qos() {
  DomainParticipantQos q;
  q.name("fastdds_client");
  auto udp = std::make_shared<UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.emplace_back("127.0.0.1");
  q.transport().user_transports.push_back(udp);
  q.transport().use_builtin_transports = false;
  // Unicast discovery to 127.0.0.1: Fast DDS tries the ports of the first
  // participant ids there (Cyclone's "auto" indices start at 0).
  Locator_t peer;
  IPLocator::setIPv4(peer, 127, 0, 0, 1);
  q.wire_protocol().builtin.initialPeersList.push_back(peer);
  q.wire_protocol().builtin.avoid_builtin_multicast = true;
  q.wire_protocol().builtin.discovery_config.initial_announcements.count = 5;
  q.wire_protocol().builtin.discovery_config.initial_announcements.period = {0, 100'000'000};
  return q;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: fastdds_client DOMAIN status|move NAME RAD|reach X Y Z|estop [release]|burst N\n");
    return 2;
  }
  const int domain = std::atoi(argv[1]);
  const std::string verb = argv[2];
  const DomainParticipantQos pq = loopback_qos();
  DomainParticipant* p = DomainParticipantFactory::get_instance()->create_participant(domain, pq);
  if (p == nullptr) {
    std::fprintf(stderr, "fastdds_client: no participant\n");
    return 1;
  }
  TypeSupport command_type(new handeye::CommandPubSubType());
  TypeSupport reply_type(new handeye::ReplyPubSubType());
  TypeSupport status_type(new handeye::DaemonStatusPubSubType());
  command_type.register_type(p);
  reply_type.register_type(p);
  status_type.register_type(p);
  Topic* command_topic = p->create_topic("handeye/command", command_type.get_type_name(), TOPIC_QOS_DEFAULT);
  Topic* reply_topic = p->create_topic("handeye/reply", reply_type.get_type_name(), TOPIC_QOS_DEFAULT);
  Topic* status_topic = p->create_topic("handeye/status", status_type.get_type_name(), TOPIC_QOS_DEFAULT);

  // The data model's partition and QoS (idl/handeye.idl), with Fast DDS's
  // default resource limits everywhere else.
  PublisherQos pubq;
  pubq.partition().push_back("handeye");
  SubscriberQos subq;
  subq.partition().push_back("handeye");
  Publisher* pub = p->create_publisher(pubq);
  Subscriber* sub = p->create_subscriber(subq);
  DataWriterQos wq = DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = RELIABLE_RELIABILITY_QOS;
  wq.history().kind = KEEP_LAST_HISTORY_QOS;
  wq.history().depth = 8;
  DataWriter* writer = pub->create_datawriter(command_topic, wq);
  DataReaderQos rq = DATAREADER_QOS_DEFAULT;
  rq.reliability().kind = RELIABLE_RELIABILITY_QOS;
  rq.history().kind = KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 64;
  DataReader* replies = sub->create_datareader(reply_topic, rq);
  DataReaderQos sq = DATAREADER_QOS_DEFAULT;
  sq.reliability().kind = RELIABLE_RELIABILITY_QOS;
  sq.durability().kind = TRANSIENT_LOCAL_DURABILITY_QOS;
  sq.history().kind = KEEP_LAST_HISTORY_QOS;
  sq.history().depth = 1;
  DataReader* status = sub->create_datareader(status_topic, sq);
  if (writer == nullptr || replies == nullptr || status == nullptr) {
    std::fprintf(stderr, "fastdds_client: endpoints refused\n");
    return 1;
  }

  auto cleanup = [&](int rc) {
    p->delete_contained_entities();
    DomainParticipantFactory::get_instance()->delete_participant(p);
    return rc;
  };

  // The latched status: the daemon is there.
  handeye::DaemonStatus st;
  SampleInfo info;
  bool have_status = false;
  for (auto end = Clock::now() + std::chrono::seconds(10); Clock::now() < end && !have_status;) {
    if (status->take_next_sample(&st, &info) == ReturnCode_t::RETCODE_OK && info.valid_data) {
      have_status = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (!have_status) {
    std::fprintf(stderr, "fastdds_client: no status on domain %d\n", domain);
    return cleanup(3);
  }
  std::printf("status: handeyed %s %s, data model %u\n", st.version().c_str(), st.state().c_str(),
              st.data_model_version());
  if (verb == "status") return cleanup(0);

  // Both directions matched before the first command, as any client must.
  for (auto end = Clock::now() + std::chrono::seconds(10); Clock::now() < end;) {
    PublicationMatchedStatus pm;
    SubscriptionMatchedStatus sm;
    writer->get_publication_matched_status(pm);
    replies->get_subscription_matched_status(sm);
    if (pm.current_count > 0 && sm.current_count > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  const std::string name = "fastdds-" + std::to_string(getpid());
  int count = 1;
  handeye::Command c;
  c.client(name);
  if (verb == "move" && argc == 5) {
    c.kind(handeye::CMD_MOVE);
    c.joint_count(1);
    c.joints()[0] = argv[3];
    c.positions()[0] = std::atof(argv[4]);
  } else if (verb == "reach" && argc == 6) {
    c.kind(handeye::CMD_REACH);
    c.target({std::atof(argv[3]), std::atof(argv[4]), std::atof(argv[5])});
    c.tolerance(0.01);
    c.timeout_s(30);
  } else if (verb == "estop") {
    c.kind(argc > 3 && std::string(argv[3]) == "release" ? handeye::CMD_ESTOP_RELEASE : handeye::CMD_ESTOP);
  } else if (verb == "burst" && argc == 4) {
    c.kind(handeye::CMD_ESTOP_RELEASE);
    count = std::atoi(argv[3]);
  } else {
    std::fprintf(stderr, "fastdds_client: bad command\n");
    return cleanup(2);
  }

  int rc = 3, answered = 0;
  for (int k = 0; k < count; ++k) {
    c.request_id(static_cast<uint64_t>(Clock::now().time_since_epoch().count()));
    if (!writer->write(&c)) {
      std::fprintf(stderr, "fastdds_client: write %d failed\n", k);
      return cleanup(1);
    }
    bool final_reply = false;
    auto end = Clock::now() + std::chrono::seconds(10);
    while (!final_reply && Clock::now() < end) {
      handeye::Reply r;
      if (replies->take_next_sample(&r, &info) == ReturnCode_t::RETCODE_OK && info.valid_data) {
        if (r.client() != name || r.request_id() != c.request_id()) continue;
        const char* kind = r.kind() == handeye::REPLY_DONE       ? "done"
                           : r.kind() == handeye::REPLY_ACCEPTED ? "accepted"
                           : r.kind() == handeye::REPLY_REJECTED ? "rejected"
                                                                 : "failed";
        if (count == 1) std::printf("%s: %s\n", kind, r.reason().c_str());
        if (r.kind() == handeye::REPLY_ACCEPTED) {
          end = Clock::now() + std::chrono::seconds(60);  // the goal runs
          continue;
        }
        final_reply = true;
        ++answered;
        rc = r.kind() == handeye::REPLY_DONE ? 0 : 1;
      } else {
        std::this_thread::sleep_for(std::chrono::microseconds(200));
      }
    }
    if (!final_reply) break;
  }
  if (count > 1) std::printf("burst: %d of %d answered\n", answered, count);
  if (answered < count) rc = 3;
  std::fflush(stdout);
  return cleanup(rc);
}
