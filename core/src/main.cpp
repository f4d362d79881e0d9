// handeyed: the handeye real-time daemon.
#include <signal.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "common/cli.hpp"
#include "config.hpp"
#include "daemon.hpp"
#include "dds_bridge.hpp"
#include "handeye_dds.hpp"
#include "log.hpp"
#include "plugin_loader.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitUsage = 2;

const char* const kFooter =
    "Runs the handeye daemon in the foreground; logs to stderr. SIGINT or SIGTERM stop it\n"
    "gracefully; SIGHUP recovers components that are in the error state.\n"
    "The DDS domain is --domain, else HANDEYE_DDS_DOMAIN, else the configuration's dds.domain.\n"
    "Exit status: 0 stopped by a signal, 1 failed to start, 2 a bad argument or configuration.";

struct Options {
  std::string config = HANDEYE_SYSCONF_CONFIG;
  bool config_given = false;
  std::string plugin_path;
  std::string check_config;
  bool list_plugins = false;
  std::string log_level = "info";
  std::string domain;     ///< --domain, else HANDEYE_DDS_DOMAIN, else the configuration's
  std::string state_dir;  ///< --state-dir, else the configuration's
};

int parse(int argc, char** argv, Options& o) {
  CLI::App app("handeyed: the handeye real-time daemon.", "handeyed");
  handeye::tools::configure(app);
  app.footer(kFooter);
  CLI::Option* config = app.add_option("--config", o.config, "the configuration file");
  app.add_option("--plugin-path", o.plugin_path, "where plugins are looked for, DIR[:DIR...]");
  app.add_option("--check-config", o.check_config,
                 "check a configuration file (each component's parameters by its plugin) and exit")
      ->excludes(config);
  app.add_flag("--list-plugins", o.list_plugins,
               "list the plugins found on the search path and exit");
  app.add_option("--log-level", o.log_level, "the least level logged")
      ->check(CLI::IsMember({"error", "warning", "info", "debug"}));
  app.add_option("--domain", o.domain, "the DDS domain (0..232)")
      ->check(handeye::tools::whole_in(0, 232));
  app.add_option("--state-dir", o.state_dir,
                 "replaces the configuration's daemon.state_dir (models, samples, curves)");
  app.set_version_flag("--version", [] {
    char v[256];
    std::snprintf(v, sizeof v, "handeyed %s (plugin ABI %u.%u, SDK %s, %s, %s)", HANDEYE_VERSION,
                  handeye::kAbiMajor, handeye::kAbiMinor, HANDEYE_SDK_HASH, HANDEYE_COMPILER_ID,
                  HANDEYE_STDLIB_ID);
    return std::string(v);
  });
  if (const int rc = handeye::tools::parse(app, argc, argv); rc >= 0) return rc;
  o.config_given = config->count() > 0;
  return -1;
}

std::vector<std::string> search_path(const Options& o, const handeye::DaemonConfig* cfg) {
  if (!o.plugin_path.empty()) return handeye::split_search_path(o.plugin_path);
  if (cfg != nullptr && !cfg->plugin_path.empty()) return cfg->plugin_path;
  return {handeye::default_plugin_dir()};
}

int list_plugins(const Options& o) {
  handeye::DaemonConfig cfg;
  bool have_cfg = false;
  if (o.config_given) {
    auto c = handeye::load_config(o.config);
    if (!c) {
      std::fprintf(stderr, "%s\n", c.error().c_str());
      return kExitUsage;
    }
    cfg = c.value();
    have_cfg = true;
  }
  const auto path = search_path(o, have_cfg ? &cfg : nullptr);
  std::printf("plugin search path:");
  for (const auto& d : path) std::printf(" %s", d.c_str());
  std::printf("\n");
  int refused = 0;
  for (const auto& e : handeye::scan_plugins(path)) {
    if (e.accepted) {
      std::printf("accepted  %-10s %-20s %-10s ABI %u.%u  %s\n", handeye::to_string(e.info.kind),
                  e.info.name.c_str(), e.info.version.c_str(), e.info.abi_major, e.info.abi_minor,
                  e.path.c_str());
    } else {
      ++refused;
      std::printf("refused   %s\n", e.error.c_str());
    }
  }
  return kExitOk;
}

// The watchdog is fed only while the RT cycle counter advances: a stalled RT
// thread makes systemd restart the service.
class Watchdog {
 public:
  Watchdog() {
    std::uint64_t usec = 0;
    if (sd_watchdog_enabled(0, &usec) > 0 && usec > 0) {
      interval_ = std::chrono::microseconds(usec / 2);
    }
  }
  void tick(std::uint64_t cycles) {
    if (interval_.count() == 0) return;
    const auto now = std::chrono::steady_clock::now();
    if (now - last_ < interval_) return;
    last_ = now;
    if (cycles != last_cycles_) {
      sd_notify(0, "WATCHDOG=1");
      last_cycles_ = cycles;
    } else {
      handeye::log::error("RT cycle counter stalled at ", cycles, ": watchdog not fed");
    }
  }

 private:
  std::chrono::microseconds interval_{0};
  std::chrono::steady_clock::time_point last_{};
  std::uint64_t last_cycles_ = ~0ull;
};

int run(const Options& o) {
  auto cfg = handeye::load_config(o.config);
  if (!cfg) {
    std::fprintf(stderr, "%s\n", cfg.error().c_str());
    return kExitUsage;
  }
  if (!o.state_dir.empty()) cfg.value().state_dir = o.state_dir;
  // Signals are taken synchronously by the main thread; every thread the
  // daemon starts inherits the mask, so none is interrupted by them.
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGHUP);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);

  // The DDS domain: --domain, else HANDEYE_DDS_DOMAIN, else the file's.
  std::string domain = o.domain;
  if (domain.empty() && std::getenv("HANDEYE_DDS_DOMAIN") != nullptr)
    domain = std::getenv("HANDEYE_DDS_DOMAIN");
  std::uint32_t dds_domain = cfg.value().dds_domain;
  if (!domain.empty()) {
    char* end = nullptr;
    const long d = std::strtol(domain.c_str(), &end, 10);
    if (*end != '\0' || d < 0 || d > 232) {
      std::fprintf(stderr,
                   "handeyed: --domain / HANDEYE_DDS_DOMAIN: '%s' is not a domain id in [0, 232]\n",
                   domain.c_str());
      return kExitUsage;
    }
    dds_domain = static_cast<std::uint32_t>(d);
  }
  // Never a participant without the configuration that keeps it on its
  // interface: a missing default file means no DDS; a named one must be
  // there.
  std::string dds_xml;
  bool dds = cfg.value().dds_enabled;
  if (dds) {
    std::error_code ec;
    if (!cfg.value().dds_config_given && !std::filesystem::exists(cfg.value().dds_config, ec)) {
      handeye::log::warning("dds: no ", cfg.value().dds_config, ": running without DDS");
      dds = false;
    } else {
      auto xml = handeye::read_dds_config(cfg.value().dds_config);
      if (!xml) {
        std::fprintf(stderr, "handeyed: dds.config: %s\n", xml.error().c_str());
        return kExitUsage;
      }
      dds_xml = std::move(xml.value());
    }
  }
  // DDS Security: checked before anything starts, so that a daemon meant to
  // be secure never runs open (nor silently without DDS).
  handeye::ddsmodel::Identity identity;
  if (dds && !cfg.value().dds_security_identity.empty()) {
    identity = {cfg.value().dds_security_dir, cfg.value().dds_security_identity};
    std::string why;
    if (!handeye::ddsmodel::check_identity(identity, why)) {
      std::fprintf(stderr, "handeyed: %s: dds.security: %s\n", cfg.value().path.c_str(),
                   why.c_str());
      return kExitUsage;
    }
  }

  handeye::Daemon daemon(cfg.value(), search_path(o, &cfg.value()));
  handeye::Result started = daemon.start();
  if (!started) {
    handeye::log::error("not started: ", started.message());
    return kExitFailure;
  }
  std::unique_ptr<handeye::DdsBridge> bridge;
  if (dds) {
    handeye::DdsOptions opts;
    opts.domain = dds_domain;
    opts.partition = cfg.value().dds_partition;
    opts.config_xml = dds_xml;
    opts.identity = identity;
    opts.joint_rate_hz = cfg.value().dds_joint_rate_hz;
    opts.image_rate_hz = cfg.value().dds_image_rate_hz;
    opts.image_quality = cfg.value().dds_image_quality;
    opts.orphan_grace_s = cfg.value().dds_orphan_grace_s;
    opts.workspace_radius_m = cfg.value().dds_workspace_radius_m;
    opts.state_dir = cfg.value().state_dir;
    bridge = std::make_unique<handeye::DdsBridge>(daemon, opts, daemon.components_summary(),
                                                  cfg.value().path);
    if (handeye::Result r = bridge->start(); !r) {
      if (!identity.empty()) {
        // Secure or not at all: a refused identity stops the daemon.
        handeye::log::error(r.message());
        daemon.stop();
        return kExitUsage;
      }
      handeye::log::error(r.message(), ": running without DDS");
      bridge.reset();
    }
  }
  sd_notify(0, "READY=1\nSTATUS=running");

  Watchdog watchdog;
  const double stats_period = cfg.value().stats_period_s;
  auto next_stats = std::chrono::steady_clock::now() +
                    std::chrono::milliseconds(static_cast<long>(stats_period * 1000));
  for (;;) {
    timespec wait{0, 20'000'000};
    siginfo_t info{};
    const int sig = sigtimedwait(&set, &info, &wait);
    if (sig == SIGINT || sig == SIGTERM) {
      handeye::log::info("signal ", strsignal(sig), ": stopping");
      break;
    }
    if (sig == SIGHUP) {
      handeye::log::info("SIGHUP: recovering components in error");
      daemon.recover_all();
    }
    daemon.poll();
    daemon.retry_reconnects();
    if (bridge) bridge->serve_manager();
    watchdog.tick(daemon.executive().cycles());
    if (stats_period > 0 && std::chrono::steady_clock::now() >= next_stats) {
      handeye::log::info(daemon.stats_line());
      next_stats += std::chrono::milliseconds(static_cast<long>(stats_period * 1000));
    }
  }
  sd_notify(0, "STOPPING=1");
  if (bridge) bridge->stop();
  daemon.stop();
  handeye::log::info("stopped: ", daemon.stats_line());
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (int rc = parse(argc, argv, o); rc >= 0) return rc;
  // --log-level is one of these (its option checks it).
  using handeye::log::Level;
  handeye::log::set_threshold(o.log_level == "error"     ? Level::error
                              : o.log_level == "warning" ? Level::warning
                              : o.log_level == "debug"   ? Level::debug
                                                         : Level::info);
  if (!o.check_config.empty()) {
    auto cfg = handeye::load_config(o.check_config);
    if (!cfg) {
      std::fprintf(stderr, "%s\n", cfg.error().c_str());
      return kExitUsage;
    }
    // Each component's parameters, by its plugin's own check (no device is
    // opened): a plugin that cannot be loaded here is said, not fatal.
    const auto path = search_path(o, &cfg.value());
    int bad = 0, unchecked = 0;
    for (const handeye::ComponentSpec& spec : cfg.value().components) {
      auto created = handeye::Daemon::create_component(spec, path);
      if (!created) {
        ++unchecked;
        std::fprintf(stderr, "parameters not checked: %s\n", created.error().c_str());
        continue;
      }
      handeye::Params params = spec.params;
      if (handeye::Result r = created.value().component->check_params(params); !r) {
        ++bad;
        std::fprintf(stderr, "%s\n", r.message().c_str());
      }
    }
    if (bad > 0) return kExitUsage;
    std::printf("%s: ok (%zu components%s)\n", o.check_config.c_str(),
                cfg.value().components.size(),
                unchecked > 0 ? ", some parameters not checked" : "");
    return kExitOk;
  }
  if (o.list_plugins) return list_plugins(o);
  return run(o);
}
