#include "learner_plugin.hpp"

namespace handeye {
namespace {

Expected<LoadedLearner> create(const std::string& file) {
  auto lib = PluginLibrary::open(file);
  if (!lib) return Error{lib.error()};
  if (lib.value()->info().kind != PluginKind::learner) {
    return Error{"plugin " + file + " is not a learner"};
  }
  auto c = lib.value()->create();
  if (!c) return Error{c.error()};
  Learner* l = c.value()->as_learner();
  if (l == nullptr)
    return Error{"plugin " + file + " says it is a learner but its component is not one"};
  return LoadedLearner{c.value(), l, lib.value()->info()};
}

}  // namespace

Expected<LoadedLearner> open_learner(const std::string& name,
                                     const std::vector<std::string>& search_path, Params params) {
  auto file = find_plugin_file(name, search_path);
  if (!file) return Error{file.error()};
  auto l = create(file.value());
  if (!l) return l;
  if (const Result r = l.value().learner->on_configure(params); !r) return Error{r.message()};
  return l;
}

Expected<LoadedLearner> load_model(const std::string& model_path, const std::string& name,
                                   const std::vector<std::string>& search_path) {
  if (!name.empty()) {
    auto l = open_learner(name, search_path, Params("params"));
    if (!l) return l;
    if (const Result r = l.value().learner->load(model_path); !r) return Error{r.message()};
    return l;
  }
  std::string reasons;
  for (const ScanEntry& e : scan_plugins(search_path)) {
    if (!e.accepted || e.info.kind != PluginKind::learner) continue;
    auto l = create(e.path);
    if (!l) continue;
    Params none("params");
    if (!l.value().learner->on_configure(none)) continue;
    const Result r = l.value().learner->load(model_path);
    if (r) return l;
    reasons += "\n  " + e.info.name + ": " + r.message();
  }
  if (reasons.empty())
    return Error{model_path + ": no learner plugin on the plugin path to read it"};
  return Error{model_path + ": no learner plugin reads this file:" + reasons};
}

}  // namespace handeye
