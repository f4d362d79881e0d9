// Sends N commands to handeyed in one burst over DDS and counts the replies:
// every command must get exactly one. Prints "sent N replies M duplicates D".
// The commands are status and malformed reaches in turn, or with `stop`,
// stop goals (each goes through the RT thread and back as an event).
//
//   dds_flood DOMAIN CONFIG.xml N [stop]
#include <dds/dds.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>
#include <vector>

#include "handeye.h"
#include "handeye/files.hpp"
#include "handeye_dds.hpp"

int main(int argc, char** argv) {
  if (argc != 4 && !(argc == 5 && std::strcmp(argv[4], "stop") == 0)) {
    std::fprintf(stderr, "usage: dds_flood DOMAIN CONFIG.xml N [stop]\n");
    return 2;
  }
  const bool stops = argc == 5;
  const auto domain = static_cast<std::uint32_t>(std::atoi(argv[1]));
  const long n = std::atol(argv[3]);
  std::string xml;
  if (!handeye::read_file(argv[2], xml)) return 2;
  const dds_entity_t d = dds_create_domain(domain, xml.c_str());
  const dds_entity_t p = dds_create_participant(domain, nullptr, nullptr);
  if (d < 0 || p < 0) return 1;
  namespace m = handeye::ddsmodel;
  const dds_entity_t pub = m::publisher(p), sub = m::subscriber(p);
  const dds_entity_t ct = m::create_topic(p, m::Topic::command);
  const dds_entity_t rt = m::create_topic(p, m::Topic::reply);
  // Not the topics' keep-last 256: a burst must neither drop nor be dropped.
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_history(q, DDS_HISTORY_KEEP_ALL, 0);
  const dds_entity_t w = dds_create_writer(pub, ct, q, nullptr);
  const dds_entity_t r = dds_create_reader(sub, rt, q, nullptr);
  dds_delete_qos(q);
  dds_publication_matched_status_t pm{};
  dds_subscription_matched_status_t sm{};
  for (int i = 0; i < 2000; ++i) {
    dds_get_publication_matched_status(w, &pm);
    dds_get_subscription_matched_status(r, &sm);
    if (pm.current_count > 0 && sm.current_count > 0) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  if (pm.current_count == 0) {
    std::fprintf(stderr, "dds_flood: no daemon\n");
    return 3;
  }
  const std::string client = "flood-" + std::to_string(getpid());
  std::vector<int> seen(static_cast<std::size_t>(n), 0);
  long replies = 0, duplicates = 0;
  handeye_Reply reply{};
  void* samples[1] = {&reply};
  dds_sample_info_t info[1];
  auto drain = [&] {
    while (dds_take(r, samples, info, 1, 1) > 0) {
      if (!info[0].valid_data || client != reply.client ||
          reply.request_id >= static_cast<std::uint64_t>(n))
        continue;
      if (seen[reply.request_id]++ > 0) ++duplicates;
      ++replies;
    }
  };
  for (long i = 0; i < n; ++i) {
    handeye_Command c{};
    m::copy(c.client, client);
    c.request_id = static_cast<std::uint64_t>(i);
    c.kind = stops ? handeye_CMD_STOP : (i % 2 == 0) ? handeye_CMD_STATUS : handeye_CMD_REACH;
    c.target[0] = 0.3;
    c.target[1] = (i % 3 == 0) ? NAN : 0.0;
    if (dds_write(w, &c) < 0) {
      std::fprintf(stderr, "dds_flood: write %ld failed\n", i);
      return 1;
    }
    drain();
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (replies < n && std::chrono::steady_clock::now() < end) {
    drain();
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  std::printf("sent %ld replies %ld duplicates %ld\n", n, replies, duplicates);
  int shown = 0;
  for (long i = 0; i < n && shown < 10; ++i) {
    if (seen[static_cast<std::size_t>(i)] == 0) {
      std::printf("no reply to %ld\n", i);
      ++shown;
    }
  }
  dds_delete(d);
  return replies == n && duplicates == 0 ? 0 : 1;
}
