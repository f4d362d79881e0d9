// handeye-servo-emulator: an SSC-32 or a Maestro on a pseudo-terminal, for
// trying the servo plugins and handeye-servo without the device.
//
//   handeye-servo-emulator --protocol ssc32|maestro --link PATH [--crc]
//                          [--input N] [--seconds N]
//
// Prints the pseudo-terminal's path and serves until SIGINT/SIGTERM (or N s).
// SIGUSR1 unplugs it (the link goes away) and, sent again, plugs it back in;
// SIGUSR2 toggles input N (SSC-32: 0-3 for A-D; Maestro: a channel read as
// an input, 0 or 1023): the touch sensor pressed and released.
#include <csignal>
#include <cstdio>
#include <cstring>
#include <string>
#include <chrono>
#include <cstdlib>
#include <thread>

#include "servo_emulator.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0, g_plug = 0, g_touch = 0;
void on_signal(int) { g_stop = 1; }
void on_usr1(int) { g_plug = g_plug + 1; }
void on_usr2(int) { g_touch = g_touch + 1; }
}  // namespace

int main(int argc, char** argv) {
  handeye::emulator::Options o;
  double seconds = 0;
  int input = 0;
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
    } else if (a == "--input" && i + 1 < argc) {
      input = std::atoi(argv[++i]);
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
  std::signal(SIGUSR1, on_usr1);
  std::signal(SIGUSR2, on_usr2);
  if (o.kind == handeye::emulator::Kind::maestro) o.input_channels = {input};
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
  int plug_seen = 0, touch_seen = 0;
  bool plugged = true, touched = false;
  while (g_stop == 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (g_plug != plug_seen) {
      plug_seen = g_plug;
      if (plugged) {
        emu.unplug();
        std::printf("unplugged\n");
      } else if (!emu.replug(error)) {
        std::fprintf(stderr, "handeye-servo-emulator: %s\n", error.c_str());
        return 1;
      } else {
        std::printf("plugged in on %s\n", emu.slave_path().c_str());
      }
      plugged = !plugged;
      std::fflush(stdout);
    }
    if (g_touch != touch_seen) {
      touch_seen = g_touch;
      touched = !touched;
      const bool ssc = o.kind == handeye::emulator::Kind::ssc32;
      emu.set_input(input, touched ? (ssc ? 1.0 : 1023.0) : 0.0);
      std::printf("input %d %s\n", input, touched ? "high" : "low");
      std::fflush(stdout);
    }
    if (seconds > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > seconds) break;
  }
  emu.unplug();
  return 0;
}
