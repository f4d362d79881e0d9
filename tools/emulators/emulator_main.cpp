// handeye-servo-emulator: an SSC-32 or a Maestro on a pseudo-terminal, for
// trying the servo plugins and handeye-servo without the device.
//
//   handeye-servo-emulator --protocol ssc32|maestro --link PATH [--crc] [--seconds N]
//
// Prints the pseudo-terminal's path and serves until SIGINT/SIGTERM (or N s).
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>
#include <thread>

#include "servo_emulator.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  handeye::emulator::Options o;
  double seconds = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--protocol" && i + 1 < argc) {
      const std::string p = argv[++i];
      if (p == "ssc32") {
        o.kind = handeye::emulator::Kind::ssc32;
      } else if (p == "maestro") {
        o.kind = handeye::emulator::Kind::maestro;
      } else {
        std::fprintf(stderr, "handeye-servo-emulator: --protocol: '%s' is not ssc32 or maestro\n", p.c_str());
        return 2;
      }
    } else if (a == "--link" && i + 1 < argc) {
      o.link = argv[++i];
    } else if (a == "--crc") {
      o.crc = true;
    } else if (a == "--seconds" && i + 1 < argc) {
      seconds = std::atof(argv[++i]);
    } else {
      std::fprintf(stderr, "usage: handeye-servo-emulator --protocol ssc32|maestro --link PATH [--crc] [--seconds N]\n");
      return 2;
    }
  }
  if (o.link.empty()) {
    std::fprintf(stderr, "handeye-servo-emulator: --link PATH is needed\n");
    return 2;
  }
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  handeye::emulator::ServoEmulator emu(o);
  std::string error;
  if (!emu.start(error)) {
    std::fprintf(stderr, "handeye-servo-emulator: %s\n", error.c_str());
    return 1;
  }
  std::printf("%s on %s (link %s)\n", o.kind == handeye::emulator::Kind::ssc32 ? "SSC-32" : "Maestro",
              emu.slave_path().c_str(), o.link.c_str());
  std::fflush(stdout);
  const auto start = std::chrono::steady_clock::now();
  while (g_stop == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (seconds > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > seconds) break;
  }
  emu.unplug();
  return 0;
}
