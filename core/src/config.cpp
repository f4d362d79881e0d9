#include "config.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <set>
#include <sstream>

#include "handeye/files.hpp"

namespace handeye {
namespace {

class Checker {
 public:
  explicit Checker(std::string file) : file_(std::move(file)) {}

  std::string where(const YAML::Node& n) const {
    if (!n.IsDefined()) return file_;  // an absent key has no line (Mark() would throw)
    const YAML::Mark m = n.Mark();
    return file_ + ":" + std::to_string(m.line >= 0 ? m.line + 1 : 0);
  }
  void error(const YAML::Node& n, const std::string& key, const std::string& what) {
    errors_.push_back(where(n) + ": " + key + ": " + what);
  }
  void error_at(const std::string& where, const std::string& key, const std::string& what) {
    errors_.push_back(where + ": " + key + ": " + what);
  }
  const std::vector<std::string>& errors() const { return errors_; }

  /// Reports keys of map `n` (at path `key`) that are not in `allowed`.
  bool map(const YAML::Node& n, const std::string& key,
           std::initializer_list<const char*> allowed) {
    if (!n.IsMap()) {
      error(n, key, "expected a map");
      return false;
    }
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) {
        error(kv.first, key, "a key must be a plain name, got a " + kind(kv.first));
        continue;
      }
      const std::string k = kv.first.Scalar();
      bool known = false;
      for (const char* a : allowed) known = known || k == a;
      if (!known) error(kv.first, join(key, k), "unknown key");
    }
    return true;
  }

  static std::string join(const std::string& a, const std::string& b) {
    return a.empty() ? b : a + "." + b;
  }

  bool number(const YAML::Node& parent, const std::string& path, const char* key, double min,
              double max, double& out) {
    const YAML::Node n = parent[key];
    if (!n) return false;
    const std::string k = join(path, key);
    if (!n.IsScalar()) return error(n, k, "expected a number"), false;
    double v = 0;
    if (!YAML::convert<double>::decode(n, v) || !std::isfinite(v)) {
      return error(n, k, "expected a number, got '" + n.Scalar() + "'"), false;
    }
    if (v < min || v > max) {
      std::ostringstream s;
      s << "must be in [" << min << ", " << max << "], got " << n.Scalar();
      return error(n, k, s.str()), false;
    }
    out = v;
    return true;
  }

  bool integer(const YAML::Node& parent, const std::string& path, const char* key, long long min,
               long long max, long long& out) {
    const YAML::Node n = parent[key];
    if (!n) return false;
    const std::string k = join(path, key);
    long long v = 0;
    if (!n.IsScalar() || !YAML::convert<long long>::decode(n, v)) {
      return error(n, k,
                   "expected a whole number, got '" + (n.IsScalar() ? n.Scalar() : "a " + kind(n)) +
                       "'"),
             false;
    }
    if (v < min || v > max) {
      return error(n, k,
                   "must be in [" + std::to_string(min) + ", " + std::to_string(max) + "], got " +
                       n.Scalar()),
             false;
    }
    out = v;
    return true;
  }

  bool boolean(const YAML::Node& parent, const std::string& path, const char* key, bool& out) {
    const YAML::Node n = parent[key];
    if (!n) return false;
    const std::string k = join(path, key);
    if (!n.IsScalar() || (n.Scalar() != "true" && n.Scalar() != "false")) {
      return error(n, k, "expected true or false"), false;
    }
    out = n.Scalar() == "true";
    return true;
  }

  bool string(const YAML::Node& parent, const std::string& path, const char* key,
              std::string& out) {
    const YAML::Node n = parent[key];
    if (!n) return false;
    if (!n.IsScalar()) return error(n, join(path, key), "expected a string"), false;
    out = n.Scalar();
    return true;
  }

  bool strings(const YAML::Node& parent, const std::string& path, const char* key,
               std::vector<std::string>& out) {
    const YAML::Node n = parent[key];
    if (!n) return false;
    if (!n.IsSequence()) return error(n, join(path, key), "expected a sequence of strings"), false;
    out.clear();
    for (std::size_t i = 0; i < n.size(); ++i) {
      if (!n[i].IsScalar()) {
        error(n[i], join(path, key) + "[" + std::to_string(i) + "]", "expected a string");
        return false;
      }
      out.push_back(n[i].Scalar());
    }
    return true;
  }

  static std::string kind(const YAML::Node& n) {
    if (n.IsMap()) return "map";
    if (n.IsSequence()) return "sequence";
    if (n.IsNull()) return "null";
    return "scalar";
  }

  /// Flattens a component's params map into dotted keys.
  void flatten(const YAML::Node& n, const std::string& prefix, const std::string& path,
               Params& out) {
    for (const auto& kv : n) {
      if (!kv.first.IsScalar()) {
        error(kv.first, prefix.empty() ? path : path + "." + prefix,
              "a key must be a plain name, got a " + kind(kv.first));
        continue;
      }
      const std::string k = kv.first.Scalar();
      const std::string key = prefix.empty() ? k : prefix + "." + k;
      const YAML::Node& v = kv.second;
      if (v.IsScalar()) {
        out.add_scalar(key, v.Scalar(), where(v));
      } else if (v.IsSequence()) {
        std::vector<std::string> items;
        std::size_t scalars = 0, maps = 0;
        for (const auto& item : v) {
          if (item.IsScalar()) {
            ++scalars;
            items.push_back(item.Scalar());
          } else if (item.IsMap()) {
            ++maps;
          }
        }
        if (maps > 0 && maps == v.size()) {
          // A list of maps (a servo controller's joints): key[0].name, ...
          for (std::size_t i = 0; i < v.size(); ++i) {
            flatten(v[i], key + "[" + std::to_string(i) + "]", path, out);
          }
        } else if (scalars != v.size()) {
          error(v, path + "." + key, "a parameter sequence holds scalars only, or maps only");
        } else {
          out.add_sequence(key, std::move(items), where(v));
        }
      } else if (v.IsMap()) {
        flatten(v, key, path, out);
      } else {
        error(v, path + "." + key, "has no value");
      }
    }
  }

 private:
  std::string file_;
  std::vector<std::string> errors_;
};

bool valid_identifier(const std::string& s) {
  if (s.empty() || s.size() > 64) return false;
  for (char c : s) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
    if (!ok) return false;
  }
  return s[0] < '0' || s[0] > '9';
}

void check_components(Checker& c, const YAML::Node& list, const std::string& base_dir,
                      DaemonConfig& cfg) {
  if (!list.IsSequence()) {
    c.error(list, "components", "expected a sequence of components");
    return;
  }
  std::set<std::string> names;
  std::vector<std::string> paths;  // each component's key path, for later messages
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node n = list[i];
    const std::string path = "components[" + std::to_string(i) + "]";
    if (!c.map(n, path,
               {"name", "plugin", "kind", "required", "every", "depends_on", "params", "inputs",
                "outputs", "model", "online", "replay"})) {
      continue;
    }
    ComponentSpec spec;
    spec.where = c.where(n);
    if (!c.string(n, path, "name", spec.name)) {
      c.error(n, path + ".name", "missing");
    } else if (!valid_identifier(spec.name)) {
      c.error(n["name"], path + ".name",
              "'" + spec.name + "' is not a name (lower case letters, digits and _)");
    } else if (!names.insert(spec.name).second) {
      c.error(n["name"], path + ".name", "'" + spec.name + "' is used twice");
    }
    const std::string cpath = spec.name.empty() ? path : "components." + spec.name;
    if (!c.string(n, cpath, "plugin", spec.plugin)) {
      c.error(n, cpath + ".plugin", "missing");
    } else if (!valid_identifier(spec.plugin)) {
      c.error(n["plugin"], cpath + ".plugin",
              "'" + spec.plugin + "' is not a plugin name (lower case letters, digits and _)");
    }
    std::string kind;
    if (!c.string(n, cpath, "kind", kind)) {
      c.error(n, cpath + ".kind", "missing (hardware, vision, learner or behaviour)");
    } else if (kind == "hardware") {
      spec.kind = PluginKind::hardware;
    } else if (kind == "vision") {
      spec.kind = PluginKind::vision;
    } else if (kind == "learner") {
      spec.kind = PluginKind::learner;
    } else if (kind == "behaviour") {
      spec.kind = PluginKind::behaviour;
    } else {
      c.error(n["kind"], cpath + ".kind",
              "'" + kind + "' is not one of hardware, vision, learner, behaviour");
    }
    c.boolean(n, cpath, "required", spec.required);
    long long every = 1;
    if (c.integer(n, cpath, "every", 1, 1000, every))
      spec.every = static_cast<std::uint32_t>(every);
    spec.depends_on_given = c.strings(n, cpath, "depends_on", spec.depends_on);
    // A learner learns one network: its inputs and outputs by name, and the
    // file its model lives in.
    const bool has_in = c.strings(n, cpath, "inputs", spec.inputs);
    const bool has_out = c.strings(n, cpath, "outputs", spec.outputs);
    const bool has_model = c.string(n, cpath, "model", spec.model);
    c.boolean(n, cpath, "online", spec.online);
    long long replay = 0;
    if (c.integer(n, cpath, "replay", 0, 1000, replay)) spec.replay = static_cast<std::uint32_t>(replay);
    if (spec.kind == PluginKind::learner) {
      if (!has_in || spec.inputs.empty())
        c.error(n, cpath + ".inputs", "a learner needs its network's inputs");
      if (!has_out || spec.outputs.empty())
        c.error(n, cpath + ".outputs", "a learner needs its network's outputs");
      if (spec.inputs.size() > 32 || spec.outputs.size() > 32) {
        c.error(n, cpath + ".inputs", "at most 32 inputs and 32 outputs");
      }
      if (!has_model) spec.model = spec.name + ".model";
      if (spec.model.empty() || spec.model.find('/') != std::string::npos) {
        c.error(has_model ? n["model"] : n, cpath + ".model",
                "'" + spec.model + "' is not a file name in state_dir");
      }
    } else {
      for (const char* k : {"inputs", "outputs", "model", "online", "replay"}) {
        if (n[k]) c.error(n[k], cpath + "." + k, "only learners have " + std::string(k));
      }
    }
    spec.params = Params(cpath + ".params", c.where(n));
    spec.params.set_base_dir(base_dir);
    if (const YAML::Node p = n["params"]) {
      if (p.IsMap()) {
        c.flatten(p, "", cpath + ".params", spec.params);
      } else if (!p.IsNull()) {
        c.error(p, cpath + ".params", "expected a map");
      }
    }
    cfg.components.push_back(std::move(spec));
    paths.push_back(cpath);
  }
  // Dependencies name configured components, and no component needs itself.
  for (std::size_t i = 0; i < cfg.components.size(); ++i) {
    const ComponentSpec& s = cfg.components[i];
    for (const std::string& d : s.depends_on) {
      if (d == s.name) {
        c.error_at(s.where, paths[i] + ".depends_on", "a component cannot depend on itself");
      } else if (names.count(d) == 0) {
        c.error_at(s.where, paths[i] + ".depends_on", "'" + d + "' is not a configured component");
      }
    }
  }
}

Expected<DaemonConfig> check(const YAML::Node& root, const std::string& name) {
  Checker c(name);
  DaemonConfig cfg;
  cfg.path = name;
  if (!root || root.IsNull()) {
    return Error{name + ":1: the configuration is empty"};
  }
  if (c.map(root, "", {"daemon", "executive", "components", "dds"})) {
    if (const YAML::Node d = root["dds"]) {
      if (c.map(d, "dds", {"enabled", "domain", "partition", "config", "joint_rate_hz", "image_rate_hz",
                                "image_quality", "security", "orphan_grace_s", "workspace_radius_m"})) {
        c.boolean(d, "dds", "enabled", cfg.dds_enabled);
        long long domain = 0;
        if (c.integer(d, "dds", "domain", 0, 232, domain)) cfg.dds_domain = static_cast<std::uint32_t>(domain);
        if (c.string(d, "dds", "partition", cfg.dds_partition) &&
            (cfg.dds_partition.empty() || cfg.dds_partition.size() > 64 ||
             cfg.dds_partition.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz"
                                                 "0123456789_.-") != std::string::npos)) {
          // Clients' command partitions are P.client.NAME and the reader's
          // P.client.*: a wildcard or separator here would widen them.
          c.error(d["partition"], "dds.partition",
                  "'" + cfg.dds_partition + "': use 1-64 letters, digits, _ . or -");
        }
        cfg.dds_config_given = c.string(d, "dds", "config", cfg.dds_config);
        c.number(d, "dds", "joint_rate_hz", 0.0, 1000.0, cfg.dds_joint_rate_hz);
        c.number(d, "dds", "image_rate_hz", 0.0, 60.0, cfg.dds_image_rate_hz);
        c.number(d, "dds", "orphan_grace_s", 0.0, 86400.0, cfg.dds_orphan_grace_s);
        c.number(d, "dds", "workspace_radius_m", 0.01, 100.0, cfg.dds_workspace_radius_m);
        long long quality = cfg.dds_image_quality;
        if (c.integer(d, "dds", "image_quality", 1, 100, quality)) cfg.dds_image_quality = static_cast<int>(quality);
        if (const YAML::Node sec = d["security"]) {
          if (c.map(sec, "dds.security", {"dir", "identity"})) {
            const bool has_dir = c.string(sec, "dds.security", "dir", cfg.dds_security_dir);
            const bool has_id = c.string(sec, "dds.security", "identity", cfg.dds_security_identity);
            if (!has_dir || cfg.dds_security_dir.empty())
              c.error(sec, "dds.security.dir", "is required (the directory handeye-security init made)");
            if (!has_id || cfg.dds_security_identity.empty() ||
                cfg.dds_security_identity.find('/') != std::string::npos) {
              c.error(sec, "dds.security.identity",
                      "is required: the daemon's identity's NAME in DIR (handeye-security identity DIR NAME --role daemon)");
            }
          }
        }
      }
    }
    if (const YAML::Node d = root["daemon"]) {
      if (c.map(d, "daemon",
                {"plugin_path", "state_dir", "transition_timeout_s", "stats_period_s"})) {
        c.strings(d, "daemon", "plugin_path", cfg.plugin_path);
        c.string(d, "daemon", "state_dir", cfg.state_dir);
        c.number(d, "daemon", "transition_timeout_s", 0.001, 600.0, cfg.transition_timeout_s);
        c.number(d, "daemon", "stats_period_s", 0.0, 86400.0, cfg.stats_period_s);
      }
    }
    if (const YAML::Node e = root["executive"]) {
      if (c.map(e, "executive", {"period_s", "priority", "cpu", "lock_memory", "time_scale"})) {
        double period = 0.001;
        if (c.number(e, "executive", "period_s", 1e-5, 1.0, period)) {
          cfg.period_ns = static_cast<std::int64_t>(std::llround(period * 1e9));
        }
        long long v = 0;
        if (c.integer(e, "executive", "priority", 0, 99, v)) cfg.priority = static_cast<int>(v);
        if (c.integer(e, "executive", "cpu", -1, 1023, v)) cfg.cpu = static_cast<int>(v);
        c.boolean(e, "executive", "lock_memory", cfg.lock_memory);
        c.number(e, "executive", "time_scale", 0.0, 1000.0, cfg.time_scale);
        if (cfg.time_scale == 0.0 && cfg.priority > 0) {
          c.error(e["time_scale"], "executive.time_scale",
                  "0 (free-running) never sleeps and must not run at SCHED_FIFO: set priority: 0");
        }
      }
    }
    std::string base_dir = std::filesystem::path(name).parent_path().string();
    if (base_dir.empty()) base_dir = ".";
    if (const YAML::Node comps = root["components"]) check_components(c, comps, base_dir, cfg);
  }
  if (!c.errors().empty()) {
    std::string all;
    for (const std::string& e : c.errors()) all += (all.empty() ? "" : "\n") + e;
    return Error{all};
  }
  // Relative plugin directories (and the DDS configuration) are relative to
  // the configuration file.
  const std::filesystem::path base = std::filesystem::path(name).parent_path();
  if (cfg.dds_config.empty()) cfg.dds_config = "cyclonedds.xml";
  if (cfg.dds_config[0] != '/') cfg.dds_config = (base / cfg.dds_config).lexically_normal().string();
  if (!cfg.dds_security_dir.empty() && cfg.dds_security_dir[0] != '/')
    cfg.dds_security_dir = (base / cfg.dds_security_dir).lexically_normal().string();
  for (std::string& dir : cfg.plugin_path) {
    if (!dir.empty() && dir[0] != '/') dir = (base / dir).lexically_normal().string();
  }
  return cfg;
}

}  // namespace

Expected<DaemonConfig> parse_config(const std::string& text, const std::string& name) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    return Error{name + ":" + std::to_string(e.mark.line + 1) + ": syntax: " + e.msg};
  }
  return check(root, name);
}

Expected<DaemonConfig> load_config(const std::string& path) {
  std::string text;
  if (const Result r = read_file(path, text); !r) return Error{r.message()};
  return parse_config(text, path);
}

}  // namespace handeye

namespace handeye {

Expected<Params> load_params(const std::string& path, const std::vector<std::string>& overrides,
                             const std::string& prefix) {
  Params out(prefix, path);
  Checker c(path);
  if (!path.empty()) {
    std::string text;
    if (const Result r = read_file(path, text); !r) return Error{r.message()};
    YAML::Node root;
    try {
      root = YAML::Load(text);
    } catch (const YAML::Exception& e) {
      return Error{path + ":" + std::to_string(e.mark.line + 1) + ": syntax: " + e.msg};
    }
    if (root.IsMap()) {
      c.flatten(root, "", prefix, out);
    } else if (!root.IsNull()) {
      c.error(root, prefix, "expected a map of parameters");
    }
    out.set_base_dir(std::filesystem::absolute(path).parent_path().string());
  }
  // Overrides replace the file's entry of the same key.
  Params merged(prefix, path);
  merged.set_base_dir(out.base_dir());
  std::vector<Params::Entry> extra;
  for (const std::string& o : overrides) {
    const auto eq = o.find('=');
    const std::string where = "--set " + o;
    if (eq == std::string::npos || eq == 0) {
      c.error_at("--set", o, "expected key=value");
      continue;
    }
    const std::string key = o.substr(0, eq);
    YAML::Node v;
    try {
      v = YAML::Load(o.substr(eq + 1));
    } catch (const YAML::Exception& e) {
      c.error_at("--set", key, "cannot read the value: " + e.msg);
      continue;
    }
    Params::Entry e{key, {}, v.IsSequence(), where, false};
    if (v.IsScalar()) {
      e.items.push_back(v.Scalar());
    } else if (v.IsSequence()) {
      for (const auto& item : v) {
        if (item.IsScalar()) e.items.push_back(item.Scalar());
      }
      if (e.items.size() != v.size())
        c.error_at("--set", key, "a parameter sequence holds scalars only");
    } else {
      c.error_at("--set", key, "expected a value or a [sequence]");
      continue;
    }
    extra.push_back(std::move(e));
  }
  for (const Params::Entry& e : out.entries()) {
    bool replaced = false;
    for (const Params::Entry& x : extra) replaced = replaced || x.key == e.key;
    if (replaced) continue;
    if (e.is_sequence)
      merged.add_sequence(e.key, e.items, e.where);
    else
      merged.add_scalar(e.key, e.items[0], e.where);
  }
  for (Params::Entry& e : extra) {
    if (e.is_sequence)
      merged.add_sequence(std::move(e.key), std::move(e.items), std::move(e.where));
    else
      merged.add_scalar(std::move(e.key), std::move(e.items[0]), std::move(e.where));
  }
  if (!c.errors().empty()) {
    std::string all;
    for (const std::string& m : c.errors()) all += (all.empty() ? "" : "\n") + m;
    return Error{all};
  }
  return merged;
}

}  // namespace handeye
