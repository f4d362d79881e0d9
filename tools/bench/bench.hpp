// handeye-bench subcommands.
#pragma once

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

namespace handeye::bench {

struct Percentiles {
  double p50 = 0, p99 = 0;
};

/// The 50th and 99th percentiles (nearest rank) of samples.
inline Percentiles percentiles(std::vector<double> v) {
  if (v.empty()) return {};
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::min(i == 0 ? 0 : i - 1, v.size() - 1)];
  };
  return {at(0.50), at(0.99)};
}

/// Milliseconds on the steady clock.
inline double now_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

/// `handeye-bench vision [--json] [--frames N] [--png DIR]`: the eye's
/// per-frame pipeline (salience, 3-D, retina) on a 1024 x 768 sim frame, and
/// one hand-tracking step; with --png, the frame with the retina drawn on it.
int vision(const std::vector<std::string>& args);

/// `handeye-bench servo [--json] [--rounds N]`: the servo drivers' device
/// cycle against the emulated controllers at 9600 and 115200 baud (bytes
/// each way, line time, achievable rate, the host's cost of a write and of a
/// position query) and the RT thread's share (the driver's read + write).
int servo(const std::vector<std::string>& args);

/// `handeye-bench camera [--json] [--frames N]`: the uvc_stereo camera at
/// 1024 x 768 on an image sequence: decoding, rectification, per-pixel
/// depth (BM, SGBM), a whole grab, and the eye's frame time on its output.
int camera(const std::vector<std::string>& args);

/// `handeye-bench dds [--json] [--count N] [--domain N]`: a command's round
/// trip through a handeyed it starts (sim, loopback), beside ddsperf's
/// ping-pong, and the RT thread's share of publishing joint states.
int dds(const std::vector<std::string>& args);

/// `handeye-bench behaviours [--json] [--babble N] [--time-scale S]`: the
/// RT tasks' execution times while the shipped behaviours run their goals
/// (babble, track, explore, confirm, grasp, release) on the simulated robot.
int behaviours(const std::vector<std::string>& args);

/// `handeye-bench reachability --models DIR [--json] [--targets N]`: reach's
/// nearest reachable point and workspace survey on a trained reverse
/// network, each RT cycle's share timed.
int reachability(const std::vector<std::string>& args);

/// `handeye-bench executive [--seconds N] [--period-us P] [--priority P]
/// [--cpu C] [--json] [--histogram]`: the executive with a trivial task; its wake-up
/// latency and execution time percentiles.
int executive(const std::vector<std::string>& args);

/// `handeye-bench sim [--json] [--frames N] [--world FILE] [--png DIR]`:
/// stereo render time and contact query cost of the simulator.
int sim(const std::vector<std::string>& args);

/// `handeye-bench learner [--json] [--rounds N] [--data DIR] [--learner NAME]
/// [--plugin-path DIR] [--dataset cross_A1|handeye_6x3]`: a learner plugin on
/// the reference's cross A1 replay and the 6-in/3-out hand-eye map.
int learner(const std::vector<std::string>& args);

}  // namespace handeye::bench
