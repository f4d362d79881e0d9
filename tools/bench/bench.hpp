// handeye-bench subcommands.
#pragma once

#include <string>
#include <vector>

namespace handeye::bench {

/// `handeye-bench executive [--seconds N] [--period-us P] [--priority P]
/// [--cpu C] [--json] [--histogram]`: the executive with a trivial task; its wake-up
/// latency and execution time percentiles.
int executive(const std::vector<std::string>& args);

}  // namespace handeye::bench
