// handeye-bench servo: the servo drivers' device cycle against the emulated
// SSC-32 and Maestro (a pseudo-terminal), at 9600 and 115200 baud.
//
// A pseudo-terminal has no baud rate: the bytes a cycle puts on the line are
// counted and their line time computed (10 bits a byte), the host's own cost
// of a write and of a position query is measured on the pseudo-terminal, and
// the achievable rate is the line's. The RT thread's share is read() + write()
// of the driver: two channel operations and the unit conversions.
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "bench.hpp"
#include "servo_emulator.hpp"
#include "servo_hardware.hpp"

namespace handeye::bench {
namespace {

using handeye::servo::Family;

struct Row {
  std::string protocol;
  int baud = 0;
  std::size_t out = 0, in = 0;
  double line_ms = 0, max_rate_hz = 0, default_rate_hz = 0;
  Percentiles write_us, query_us;
};

// Paper A's five joints (Table I) and the touch input.
Params table_one(Family f, const std::string& device, int baud) {
  Params p("bench", "bench");
  p.add_scalar("device", device, "bench");
  p.add_scalar("baud", std::to_string(baud), "bench");
  const char* names[] = {"J1", "J2", "J3", "pan", "tilt"};
  const double lo[] = {430, 430, 372, 453, 651}, hi[] = {535, 674, 808, 616, 698};
  for (int i = 0; i < 5; ++i) {
    const std::string k = "joints[" + std::to_string(i) + "].";
    p.add_scalar(k + "name", names[i], "bench");
    p.add_scalar(k + "channel", std::to_string(i), "bench");
    p.add_scalar(k + "min_pw", std::to_string(lo[i]), "bench");
    p.add_scalar(k + "max_pw", std::to_string(hi[i]), "bench");
    p.add_scalar(k + "zero_pw", std::to_string((lo[i] + hi[i]) / 2), "bench");
    p.add_scalar(k + "us_per_unit", "2.5", "bench");
    p.add_scalar(k + "rad_per_unit", "0.0061087", "bench");
  }
  p.add_scalar("touch.input", f == Family::ssc32 ? "A" : "6", "bench");
  return p;
}

bool measure(Family f, int baud, int rounds, Row& row, std::string& error) {
  emulator::Options o;
  o.kind = f == Family::ssc32 ? emulator::Kind::ssc32 : emulator::Kind::maestro;
  o.link = "/tmp/handeye-bench-" + std::string(f == Family::ssc32 ? "ssc32" : "maestro") + "-" +
           std::to_string(::getpid());
  o.input_channels = {6};
  emulator::ServoEmulator emu(o);
  if (!emu.start(error)) return false;
  servo::ServoHardware hw(f);
  Params p = table_one(f, o.link, baud);
  if (Result r = hw.on_configure(p); !r) {
    error = r.message();
    return false;
  }
  const servo::ServoConfig& c = hw.config();
  const auto proto = servo::make_protocol(c);
  std::vector<servo::ChannelTarget> targets;
  std::vector<int> channels;
  for (const auto& j : c.joints) {
    targets.push_back({j.channel, 1500, f == Family::ssc32 ? j.speed_us_s() : 0});
    channels.push_back(j.channel);
  }
  std::string move, query, input;
  proto->group_move(targets, move);
  proto->position_query(channels, query);
  proto->input_query(c.touch_input, input);
  row.protocol = f == Family::ssc32 ? "ssc32" : "maestro";
  row.baud = baud;
  row.out = move.size() + query.size() + input.size();
  row.in = proto->position_reply_size(channels.size()) + proto->input_reply_size();
  row.line_ms = 1000.0 * static_cast<double>(row.out + row.in) * 10 / baud;
  row.max_rate_hz = c.max_rate_hz(*proto);
  row.default_rate_hz = c.rate_hz;
  (void)hw.on_cleanup();

  servo::SerialPort port;
  if (Result r = port.open(o.link, baud); !r) {
    error = r.message();
    return false;
  }
  std::vector<double> w, q;
  std::string reply;
  for (int i = 0; i < rounds; ++i) {
    targets[0].us = 1400 + (i % 2) * 100;
    move.clear();
    proto->group_move(targets, move);
    double t0 = now_ms();
    if (port.write_all(move, 500) != servo::IoStatus::ok) {
      error = port.last_error();
      return false;
    }
    w.push_back((now_ms() - t0) * 1000);
    t0 = now_ms();
    if (port.write_all(query, 500) != servo::IoStatus::ok ||
        port.read_exact(proto->position_reply_size(channels.size()), reply, 500) !=
            servo::IoStatus::ok) {
      error = port.last_error();
      return false;
    }
    q.push_back((now_ms() - t0) * 1000);
  }
  row.write_us = percentiles(w);
  row.query_us = percentiles(q);
  return true;
}

struct Options {
  bool json = false;
  int rounds = 300;
};

void define(CLI::App& sub, Options& o) {
  sub.add_flag("--json", o.json, "one JSON line");
  sub.add_option("--rounds", o.rounds, "device cycles timed per controller and rate")
      ->check(CLI::Range(10, 1000000));
}

int servo(const Options& args) {
  const bool json = args.json;
  const int rounds = args.rounds;
  std::vector<Row> rows;
  for (Family f : {Family::ssc32, Family::maestro}) {
    for (int baud : {9600, 115200}) {
      Row r;
      std::string error;
      if (!measure(f, baud, rounds, r, error)) {
        std::fprintf(stderr, "handeye-bench servo: %s\n", error.c_str());
        return 1;
      }
      rows.push_back(r);
    }
  }

  // The RT thread's share: read() + write() of an active driver (the device
  // thread runs beside it at its own rate).
  emulator::Options o;
  o.link = "/tmp/handeye-bench-rt-" + std::to_string(::getpid());
  emulator::ServoEmulator emu(o);
  std::string error;
  if (!emu.start(error)) {
    std::fprintf(stderr, "handeye-bench servo: %s\n", error.c_str());
    return 1;
  }
  servo::ServoHardware hw(Family::ssc32);
  Params p = table_one(Family::ssc32, o.link, 115200);
  if (Result r = hw.on_configure(p); !r || !(r = hw.on_activate())) {
    std::fprintf(stderr, "handeye-bench servo: %s\n", r.message().c_str());
    return 1;
  }
  std::vector<JointState> state(5);
  std::vector<double> target(5, 0.0);
  std::vector<double> per_call;
  for (int batch = 0; batch < 200; ++batch) {
    const double t0 = now_ms();
    for (int i = 0; i < 1000; ++i) {
      timespec t{};
      clock_gettime(CLOCK_MONOTONIC, &t);
      const CycleContext ctx{static_cast<std::int64_t>(t.tv_sec) * 1'000'000'000 + t.tv_nsec,
                             1'000'000, static_cast<std::uint64_t>(batch * 1000 + i)};
      target[0] = 0.001 * (i % 7);
      if (hw.read(ctx, state) != ReturnType::ok || hw.write(ctx, target) != ReturnType::ok) {
        std::fprintf(stderr, "handeye-bench servo: %s\n", hw.fault().c_str());
        return 1;
      }
    }
    per_call.push_back((now_ms() - t0) * 1e6 / 1000);
  }
  (void)hw.on_deactivate();
  (void)hw.on_cleanup();
  const Percentiles rt = percentiles(per_call);

  if (json) {
    tools::Json drivers = tools::Json::array();
    for (const Row& r : rows) {
      drivers.push_back({{"protocol", r.protocol},
                         {"baud", r.baud},
                         {"joints", 5},
                         {"bytes_out", r.out},
                         {"bytes_in", r.in},
                         {"line_ms", tools::rounded(r.line_ms, 3)},
                         {"max_rate_hz", tools::rounded(r.max_rate_hz, 1)},
                         {"default_rate_hz", tools::rounded(r.default_rate_hz, 1)},
                         {"pty_write_us_p50", tools::rounded(r.write_us.p50, 1)},
                         {"pty_write_us_p99", tools::rounded(r.write_us.p99, 1)},
                         {"pty_query_us_p50", tools::rounded(r.query_us.p50, 1)},
                         {"pty_query_us_p99", tools::rounded(r.query_us.p99, 1)}});
    }
    tools::print_json({{"servo", drivers},
                       {"rt_read_write_ns_p50", tools::rounded(rt.p50, 1)},
                       {"rt_read_write_ns_p99", tools::rounded(rt.p99, 1)}});
  } else {
    std::printf(
        "servo drivers against the emulator (5 joints of Table I and the touch input a cycle):\n");
    std::printf("  %-8s %6s  %5s %4s  %8s  %9s %9s  %12s %12s\n", "protocol", "baud", "out", "in",
                "line ms", "max Hz", "default", "write us p50", "query us p50");
    for (const Row& r : rows) {
      std::printf("  %-8s %6d  %5zu %4zu  %8.2f  %9.1f %9.1f  %12.1f %12.1f\n", r.protocol.c_str(),
                  r.baud, r.out, r.in, r.line_ms, r.max_rate_hz, r.default_rate_hz, r.write_us.p50,
                  r.query_us.p50);
    }
    std::printf(
        "  (a pseudo-terminal has no baud rate: line ms is computed, write and query are the "
        "host's cost)\n");
    std::printf("RT thread, read() + write() of the driver: p50 %.1f ns, p99 %.1f ns\n", rt.p50,
                rt.p99);
  }
  return 0;
}

}  // namespace

void add_servo(CLI::App& app, Run& chosen) {
  add<Options>(
      app, chosen, "servo",
      "the servo drivers' device cycle against the emulated controllers at 9600 and 115200 baud",
      define, servo);
}

}  // namespace handeye::bench
