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
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <thread>

#include "common/cli.hpp"
#include "servo_emulator.hpp"

namespace {
volatile std::sig_atomic_t g_stop = 0, g_plug = 0, g_touch = 0;
void on_signal(int) {
  g_stop = 1;
}
void on_usr1(int) {
  g_plug = g_plug + 1;
}
void on_usr2(int) {
  g_touch = g_touch + 1;
}
}  // namespace

int main(int argc, char** argv) {
  handeye::emulator::Options o;
  double seconds = 0;
  int input = 0;
  std::string protocol;
  CLI::App app(
      "handeye-servo-emulator: an SSC-32 or a Maestro on a pseudo-terminal, for trying the servo "
      "plugins "
      "without one (SIGUSR1 unplugs and replugs it, SIGUSR2 toggles the touch input).",
      "handeye-servo-emulator");
  handeye::tools::configure(app);
  app.add_option("--protocol", protocol, "the controller emulated")
      ->required()
      ->check(CLI::IsMember({"ssc32", "maestro"}));
  app.add_option("--link", o.link, "the symbolic link made to the pseudo-terminal")->required();
  app.add_flag("--crc", o.crc, "Maestro: with CRC-7");
  app.add_option("--input", input, "Maestro: the touch input's channel")->check(CLI::Range(0, 23));
  handeye::tools::no_default(
      app.add_option("--seconds", seconds, "how long it runs (default: until SIGTERM)"))
      ->check(handeye::tools::positive());
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  o.kind = protocol == "ssc32" ? handeye::emulator::Kind::ssc32 : handeye::emulator::Kind::maestro;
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
  std::printf("%s on %s (link %s)\n",
              o.kind == handeye::emulator::Kind::ssc32 ? "SSC-32" : "Maestro",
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
    if (seconds > 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() > seconds)
      break;
  }
  emu.unplug();
  return 0;
}
