// handeye-servo: commissioning a servo controller without the daemon.
//
//   handeye-servo probe DEVICE [OPTIONS] [--channels N] [--json]
//   handeye-servo sweep DEVICE --channel C --min US --max US [--step US] [OPTIONS]
//   OPTIONS: --protocol ssc32|maestro, --baud B, --pololu, --crc
//
// probe prints what the controller says it is (SSC-32: its VER line;
// Maestro: its error flags) and every channel's position in microseconds
// (0: pulses off). It sends nothing that moves a servo.
//
// sweep finds a joint's limits by hand, without the daemon: it starts where
// the channel stands (clamped into [--min, --max]), and reads keys from the
// terminal (or a pipe): '+' or 'k' one step up, '-' or 'j' one step down,
// 'p' print, 'q' quit. It never sends a pulse outside [--min, --max]: a step
// past an end is refused and said. Each position is printed as it is sent,
// so the ends the user stops at are the joint's min_pw and max_pw (divide by
// us_per_unit).
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "protocol.hpp"
#include "serial_port.hpp"

namespace {

// The terminal in raw mode while sweep reads keys, restored after.
class RawTerminal {
 public:
  RawTerminal() {
    if (isatty(STDIN_FILENO) && tcgetattr(STDIN_FILENO, &saved_) == 0) {
      termios raw = saved_;
      raw.c_lflag &= ~static_cast<tcflag_t>(ICANON | ECHO);
      raw.c_cc[VMIN] = 1;
      raw.c_cc[VTIME] = 0;
      active_ = tcsetattr(STDIN_FILENO, TCSANOW, &raw) == 0;
    }
  }
  ~RawTerminal() {
    if (active_) tcsetattr(STDIN_FILENO, TCSANOW, &saved_);
  }
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;

 private:
  termios saved_{};
  bool active_ = false;
};

}  // namespace

int main(int argc, char** argv) {
  using namespace handeye::servo;
  std::string device;
  int channel = -1;
  double lo = -1, hi = -1, step = 10;
  std::string protocol = "ssc32";
  int baud = -1, channels = -1;
  bool json = false;
  MaestroOptions mo;
  CLI::App app("handeye-servo: commissioning a servo controller without the daemon.",
               "handeye-servo");
  handeye::tools::configure(app);
  app.require_subcommand(1);
  CLI::App* probe = app.add_subcommand(
      "probe",
      "what the controller says it is, and each channel's position in us (0: off); moves nothing");
  CLI::App* sweep = app.add_subcommand(
      "sweep",
      "find a joint's limits by hand: +/k one step up, -/j down, p print, q quit; never outside "
      "[--min, --max]");
  for (CLI::App* sub : {probe, sweep}) {
    sub->add_option("DEVICE", device, "the serial device")->required();
    sub->add_option("--protocol", protocol, "the controller")
        ->check(CLI::IsMember({"ssc32", "maestro"}));
    handeye::tools::no_default(
        sub->add_option("--baud", baud, "the line's rate (default 9600 SSC-32, 115200 Maestro)"))
        ->check(CLI::Range(300, 4000000));
    sub->add_flag("--pololu", mo.pololu, "Maestro: the Pololu protocol (device number 12)");
    sub->add_flag("--crc", mo.crc, "Maestro: with CRC-7");
  }
  handeye::tools::no_default(
      probe->add_option("--channels", channels, "channels read (default: all)"))
      ->check(CLI::Range(1, 64));
  probe->add_flag("--json", json, "one JSON line");
  sweep->add_option("--channel", channel, "the channel")->required()->check(CLI::Range(0, 63));
  sweep->add_option("--min", lo, "the lowest pulse sent (us)")
      ->required()
      ->check(handeye::tools::positive());
  sweep->add_option("--max", hi, "the highest pulse sent (us)")
      ->required()
      ->check(handeye::tools::positive());
  sweep->add_option("--step", step, "one key's step (us)")->check(handeye::tools::positive());
  sweep->callback([&] {
    if (!(hi > lo) || step > hi - lo)
      throw CLI::ValidationError("--min < --max, and --step <= max - min");
  });
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  const std::string verb = sweep->parsed() ? "sweep" : "probe";
  std::unique_ptr<Protocol> p;
  if (protocol == "ssc32") {
    p = make_ssc32();
  } else if (protocol == "maestro") {
    p = make_maestro(mo);
  }
  if (baud < 0) baud = protocol == "ssc32" ? 9600 : 115200;
  if (channels < 0) channels = p->channels();
  if (channels < 1 || channels > p->channels()) {
    std::fprintf(stderr, "handeye-servo: --channels: 1..%d for %s\n", p->channels(),
                 protocol.c_str());
    return 2;
  }
  SerialPort port;
  if (handeye::Result r = port.open(device, baud); !r) {
    std::fprintf(stderr, "handeye-servo: %s\n", r.message().c_str());
    return 1;
  }
  const int timeout_ms = 200 + 20000 * channels / baud;
  std::string tx, rx;
  p->identity_query(tx);
  IoStatus st = port.write_all(tx, timeout_ms);
  if (st == IoStatus::ok) {
    st = p->identity_reply_size() == 0 ? port.read_until('\r', 64, rx, timeout_ms)
                                       : port.read_exact(p->identity_reply_size(), rx, timeout_ms);
  }
  if (st != IoStatus::ok) {
    std::fprintf(stderr,
                 "handeye-servo: %s: no answer to the identity query (is it %s at %d baud?)\n",
                 port.last_error().c_str(), protocol == "ssc32" ? "an SSC-32" : "a Maestro", baud);
    return 1;
  }
  const std::string identity = p->describe_identity(rx);
  if (verb == "sweep") {
    if (channel >= p->channels()) {
      std::fprintf(stderr, "handeye-servo sweep: --channel: 0..%d for %s\n", p->channels() - 1,
                   protocol.c_str());
      return 2;
    }
    const int ch[] = {channel};
    double at = 0;
    tx.clear();
    p->position_query(ch, tx);
    if (port.write_all(tx, timeout_ms) != IoStatus::ok ||
        port.read_exact(p->position_reply_size(1), rx, timeout_ms) != IoStatus::ok ||
        !p->decode_positions(rx, {&at, 1})) {
      std::fprintf(stderr, "handeye-servo: channel %d: %s\n", channel,
                   port.last_error().empty() ? "a malformed reply" : port.last_error().c_str());
      return 1;
    }
    const double start = at == 0 ? (lo + hi) / 2 : std::clamp(at, lo, hi);
    auto send = [&](double v) {
      tx.clear();
      const ChannelTarget t[] = {{channel, v, 0}};
      p->group_move(t, tx);
      if (port.write_all(tx, timeout_ms) != IoStatus::ok) {
        std::fprintf(stderr, "handeye-servo: %s\n", port.last_error().c_str());
        return false;
      }
      std::printf("channel %d: %.2f us\n", channel, v);
      std::fflush(stdout);
      return true;
    };
    std::printf(
        "%s: channel %d stands at %.2f us; sweeping in [%.2f, %.2f] by %.2f us "
        "(+/k up, -/j down, p print, q quit)\n",
        identity.c_str(), channel, at, lo, hi, step);
    if (!send(start)) return 1;
    at = start;
    RawTerminal raw;
    char key = 0;
    while (::read(STDIN_FILENO, &key, 1) == 1 && key != 'q') {
      double next = at;
      if (key == '+' || key == 'k')
        next = at + step;
      else if (key == '-' || key == 'j')
        next = at - step;
      else if (key == 'p') {
        std::printf("channel %d: %.2f us\n", channel, at);
        std::fflush(stdout);
        continue;
      } else {
        continue;
      }
      if (next > hi + 1e-9 || next < lo - 1e-9) {
        std::printf("channel %d: %.2f us is the end of [%.2f, %.2f]: not sent\n", channel, at, lo,
                    hi);
        std::fflush(stdout);
        continue;
      }
      if (!send(next)) return 1;
      at = next;
    }
    std::printf("channel %d ends at %.2f us\n", channel, at);
    return 0;
  }
  std::vector<double> us(static_cast<std::size_t>(channels));
  // In groups of 8: short replies, and one bad channel does not hide the rest.
  for (int first = 0; first < channels; first += 8) {
    const int n = std::min(8, channels - first);
    std::vector<int> chs;
    for (int c = first; c < first + n; ++c) chs.push_back(c);
    tx.clear();
    p->position_query(chs, tx);
    if (port.write_all(tx, timeout_ms) != IoStatus::ok ||
        port.read_exact(p->position_reply_size(chs.size()), rx, timeout_ms) != IoStatus::ok ||
        !p->decode_positions(rx, {us.data() + first, static_cast<std::size_t>(n)})) {
      std::fprintf(stderr, "handeye-servo: channels %d-%d: %s\n", first, first + n - 1,
                   port.last_error().empty() ? "a malformed reply" : port.last_error().c_str());
      return 1;
    }
  }
  if (json) {
    handeye::tools::Json positions = handeye::tools::Json::array();
    for (const double v : us) positions.push_back(handeye::tools::rounded(v, 2));
    handeye::tools::print_json({{"device", device},
                                {"protocol", protocol},
                                {"identity", identity},
                                {"positions_us", positions}});
  } else {
    std::printf("%s on %s: %s\n", protocol.c_str(), device.c_str(), identity.c_str());
    for (int c = 0; c < channels; ++c) {
      const double v = us[static_cast<std::size_t>(c)];
      if (v == 0) {
        std::printf("  channel %2d: off\n", c);
      } else {
        std::printf("  channel %2d: %7.2f us\n", c, v);
      }
    }
  }
  return 0;
}
