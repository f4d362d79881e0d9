// handeye-servo: commissioning a servo controller without the daemon.
//
//   handeye-servo probe DEVICE [--protocol ssc32|maestro] [--baud B] [--channels N]
//                        [--pololu] [--crc] [--json]
//
// Prints what the controller says it is (SSC-32: its VER line; Maestro: its
// error flags) and every channel's position in microseconds (0: pulses
// off). It sends nothing that moves a servo. (Moving a joint by small steps
// to find its limits is `handeye move` against a running daemon, which holds
// it to the configured range.)
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "protocol.hpp"
#include "serial_port.hpp"

namespace {

int usage() {
  std::fprintf(stderr,
               "usage: handeye-servo probe DEVICE [--protocol ssc32|maestro] [--baud B] [--channels N]\n"
               "                            [--pololu] [--crc] [--json]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace handeye::servo;
  if (argc < 3 || std::string(argv[1]) != "probe") return usage();
  const std::string device = argv[2];
  std::string protocol = "ssc32";
  int baud = -1, channels = -1;
  bool json = false;
  MaestroOptions mo;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--protocol" && i + 1 < argc) {
      protocol = argv[++i];
    } else if (a == "--baud" && i + 1 < argc) {
      baud = std::atoi(argv[++i]);
    } else if (a == "--channels" && i + 1 < argc) {
      channels = std::atoi(argv[++i]);
    } else if (a == "--pololu") {
      mo.pololu = true;
    } else if (a == "--crc") {
      mo.crc = true;
    } else if (a == "--json") {
      json = true;
    } else {
      return usage();
    }
  }
  std::unique_ptr<Protocol> p;
  if (protocol == "ssc32") {
    p = make_ssc32();
  } else if (protocol == "maestro") {
    p = make_maestro(mo);
  } else {
    std::fprintf(stderr, "handeye-servo: --protocol: '%s' is not ssc32 or maestro\n", protocol.c_str());
    return 2;
  }
  if (baud < 0) baud = protocol == "ssc32" ? 9600 : 115200;
  if (channels < 0) channels = p->channels();
  if (channels < 1 || channels > p->channels()) {
    std::fprintf(stderr, "handeye-servo: --channels: 1..%d for %s\n", p->channels(), protocol.c_str());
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
    std::fprintf(stderr, "handeye-servo: %s: no answer to the identity query (is it %s at %d baud?)\n",
                 port.last_error().c_str(), protocol == "ssc32" ? "an SSC-32" : "a Maestro", baud);
    return 1;
  }
  const std::string identity = p->describe_identity(rx);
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
    std::printf("{\"device\": \"%s\", \"protocol\": \"%s\", \"identity\": \"%s\", \"positions_us\": [",
                device.c_str(), protocol.c_str(), identity.c_str());
    for (int c = 0; c < channels; ++c) std::printf("%s%.2f", c ? ", " : "", us[static_cast<std::size_t>(c)]);
    std::printf("]}\n");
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
