#include "trial_daemon.hpp"

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "common/tool_support.hpp"

namespace handeye::experiment {

namespace fs = std::filesystem;

std::string trial_daemon_config(const std::string& dir, const TrialSetup& s, const std::string& reach_params,
                                const std::string& stop_to_fixate_params, const std::string& sim_params,
                                const std::string& eye_params, const std::string& learner_keys) {
  const std::string keys = learner_keys.empty() ? std::string() : ", " + learner_keys;
  std::ostringstream cfg;
  cfg << "daemon:\n  plugin_path: [" << (fs::path(s.bin).parent_path() / "lib/handeye/plugins").string()
      << "]\n  state_dir: " << dir << "/state\n  stats_period_s: 0\n"
      << "executive:\n  period_s: 0.001\n  time_scale: " << s.time_scale << "\n"
      << "dds:\n  config: " << fs::absolute(s.xml_path).string() << "\n"
      << "components:\n"
      << "  - {name: robot, plugin: sim, kind: hardware, params: {world: " << dir << "/world.yaml"
      << (sim_params.empty() ? std::string() : ", " + sim_params) << "}}\n"
      << "  - {name: eye, plugin: eye, kind: vision, depends_on: [robot], params: {colours: [red], "
         "threshold: 0.25, min_area: 20"
      << (eye_params.empty() ? std::string() : ", " + eye_params) << "}}\n"
      << "  - {name: forward, plugin: " << s.forward_plugin
      << ", kind: learner, inputs: [x, y, z, pan, tilt], outputs: [j1, j2, j3]" << keys << "}\n"
      << "  - {name: reverse, plugin: " << s.reverse_plugin
      << ", kind: learner, inputs: [j1, j2, j3], outputs: [x, y, z]" << keys << "}\n"
      << "  - {name: reach, plugin: reach, kind: behaviour"
      << (reach_params.empty() ? std::string() : ", params: {" + reach_params + "}") << "}\n"
      << "  - {name: stop_to_fixate, plugin: stop_to_fixate, kind: behaviour, params: {"
      << stop_to_fixate_params << "}}\n";
  return cfg.str();
}

TrialDaemon::~TrialDaemon() {
  if (pid_ > 0) tools::stop(pid_);
}

bool TrialDaemon::start(const TrialSetup& s, const std::string& xml, const std::string& dir,
                        const std::string& world_text, const std::string& config, std::string& error) {
  fs::create_directories(dir + "/state");
  std::error_code ec;
  for (const char* f : {"forward.model", "reverse.model"})
    fs::copy_file(s.models + "/" + f, dir + "/state/" + f, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    error = s.models + ": the trained models cannot be copied: " + ec.message();
    return false;
  }
  std::ofstream(dir + "/world.yaml") << world_text;
  std::ofstream(dir + "/handeyed.yaml") << config;
  pid_ = tools::spawn({s.bin + "/handeyed", "--config", dir + "/handeyed.yaml", "--domain", std::to_string(s.domain)},
                      dir + "/handeyed.log");
  if (pid_ <= 0) {
    error = s.bin + "/handeyed cannot be started";
    return false;
  }
  std::string state_dir;
  if (!client_.open(s.domain, xml, error)) return false;
  if (!client_.wait_daemon(30, state_dir)) {
    error = "the trial's daemon did not answer (" + dir + "/handeyed.log)";
    return false;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  client_.clear();
  return true;
}

}  // namespace handeye::experiment
