// reach_goal X Y Z [--domain N] [--identity DIR/NAME]: sends a reach goal to
// handeyed and prints its progress and end, with handeye::client alone.
#include <handeye/client.hpp>

#include <cstdio>
#include <cstdlib>
#include <string>

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: reach_goal X Y Z [--domain N] [--identity DIR/NAME]\n");
    return 2;
  }
  handeye::client::Options options;
  for (int i = 4; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--domain") options.domain = static_cast<std::uint32_t>(std::atoi(argv[i + 1]));
    else if (a == "--identity") options.identity = argv[i + 1];
  }
  handeye::client::Client client(options);
  if (!client.connected()) {
    std::fprintf(stderr, "reach_goal: %s\n", client.error().c_str());
    return 1;
  }
  const auto status = client.status(5.0);
  if (!status) {
    std::fprintf(stderr, "reach_goal: no daemon on domain %u\n", options.domain);
    return 3;
  }
  std::printf("daemon %s, %s\n", status->version.c_str(), status->state.c_str());

  handeye::client::Progress progress;
  progress.accepted = [](const std::string& why) { std::printf("accepted: %s\n", why.c_str()); };
  progress.event = [](const handeye::client::Event& e) {
    std::printf("event from %s: %s (%.2f)\n", e.source.c_str(), e.text.c_str(), e.value);
  };
  auto outcome = client.send(handeye::client::Command::reach(std::atof(argv[1]), std::atof(argv[2]),
                                                             std::atof(argv[3])),
                             progress, 5.0);
  const handeye::client::Outcome o = outcome.get();
  static const char* const kinds[] = {"done", "failed", "rejected", "no daemon", "not allowed"};
  std::printf("%s: %s\n", kinds[static_cast<int>(o.kind)], o.reason.c_str());
  return o.ok() ? 0 : 1;
}
