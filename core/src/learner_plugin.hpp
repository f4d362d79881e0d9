// Learner plugins outside the daemon's lifecycle: opened by name for tools
// (handeye-learn, handeye-bench) and tests, or found by the model file they
// can read.
//
// Thread contract: setup threads only (dlopen, allocation).
#pragma once

#include <string>
#include <vector>

#include "expected.hpp"
#include "handeye/component.hpp"
#include "plugin_loader.hpp"

namespace handeye {

/// A configured learner and the plugin that keeps its code loaded.
struct LoadedLearner {
  ComponentPtr component;
  Learner* learner = nullptr;
  PluginInfo plugin;
};

/// Opens learner plugin `name` from `search_path` and configures it with
/// `params` (unknown keys are errors).
Expected<LoadedLearner> open_learner(const std::string& name,
                                     const std::vector<std::string>& search_path, Params params);

/// The learner that reads `model_path`: plugin `name` when given, else the
/// first learner plugin on the search path whose load() accepts the file.
/// When none does, the error gives every plugin's reason.
Expected<LoadedLearner> load_model(const std::string& model_path, const std::string& name,
                                   const std::vector<std::string>& search_path);

}  // namespace handeye
