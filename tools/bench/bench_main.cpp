// handeye-bench: measurements of the parts of handeye, printed as JSON for
// comparison with reference tools run in the same script.
#include <cstdio>
#include <string>
#include <vector>

#include "bench.hpp"

int main(int argc, char** argv) {
  const char* usage =
      "usage: handeye-bench SUBCOMMAND [options]\n"
      "  executive [--seconds N] [--period-us P] [--priority P] [--cpu C] [--json] [--histogram]\n"
      "  sim [--json] [--frames N] [--world FILE] [--png DIR]\n"
      "  learner [--json] [--rounds N] [--data DIR] [--learner NAME] [--plugin-path DIR] [--dataset NAME]\n"
      "  vision [--json] [--frames N] [--png DIR]\n"
      "  dds [--json] [--count N] [--domain N] [--secure] [--goal | --status]\n"
      "  behaviours [--json] [--babble N] [--time-scale S]\n"
      "  servo [--json] [--rounds N]\n"
      "  camera [--json] [--frames N]\n"
      "  reachability --models DIR [--json] [--targets N]\n";
  if (argc < 2) {
    std::fputs(usage, stderr);
    return 2;
  }
  const std::string sub = argv[1];
  std::vector<std::string> args(argv + 2, argv + argc);
  if (sub == "executive") return handeye::bench::executive(args);
  if (sub == "sim") return handeye::bench::sim(args);
  if (sub == "learner") return handeye::bench::learner(args);
  if (sub == "vision") return handeye::bench::vision(args);
  if (sub == "dds") return handeye::bench::dds(args);
  if (sub == "behaviours") return handeye::bench::behaviours(args);
  if (sub == "servo") return handeye::bench::servo(args);
  if (sub == "camera") return handeye::bench::camera(args);
  if (sub == "reachability") return handeye::bench::reachability(args);
  if (sub == "--help" || sub == "-h") {
    std::fputs(usage, stdout);
    return 0;
  }
  std::fprintf(stderr, "handeye-bench: unknown subcommand '%s'\n%s", sub.c_str(), usage);
  return 2;
}
