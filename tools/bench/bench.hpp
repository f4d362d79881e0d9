// handeye-bench subcommands.
#pragma once

#include <string>
#include <vector>

namespace handeye::bench {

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
