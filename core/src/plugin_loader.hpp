// Finding, opening and checking plugin shared objects.
//
// Thread contract: lifecycle/setup threads only (dlopen, allocation).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "expected.hpp"
#include "handeye/plugin.hpp"

namespace handeye {

struct PluginInfo {
  std::string path;
  PluginKind kind = PluginKind::hardware;
  std::string name;
  std::string version;
  std::uint16_t abi_major = 0;
  std::uint16_t abi_minor = 0;
  std::string compiler;
  std::string stdlib_abi;
  std::string sdk_hash;
};

/// What this host expects of a plugin; the defaults are the host's own build.
struct HostFingerprint {
  std::uint16_t abi_major = kAbiMajor;
  std::uint16_t abi_minor = kAbiMinor;
  std::string compiler = HANDEYE_COMPILER_ID;
  std::string stdlib_abi = HANDEYE_STDLIB_ID;
  std::string sdk_hash = HANDEYE_SDK_HASH;
};

class PluginLibrary;
/// A component created by a plugin: destroyed through the plugin's own
/// destroy function, and keeps the plugin loaded while it lives.
using ComponentPtr = std::shared_ptr<Component>;

class PluginLibrary : public std::enable_shared_from_this<PluginLibrary> {
 public:
  /// dlopen(RTLD_NOW | RTLD_LOCAL) and checks the descriptor against `host`.
  /// An error names the file and, for a mismatch, the field, the expected
  /// and the found value.
  static Expected<std::shared_ptr<PluginLibrary>> open(const std::string& path,
                                                       const HostFingerprint& host = {});
  ~PluginLibrary();
  PluginLibrary(const PluginLibrary&) = delete;
  PluginLibrary& operator=(const PluginLibrary&) = delete;

  const PluginInfo& info() const noexcept { return info_; }
  /// Calls the factory; a factory that fails, throws or returns nothing is an
  /// error naming the plugin.
  Expected<ComponentPtr> create();

 private:
  PluginLibrary(void* handle, const handeye_plugin_descriptor* d, PluginInfo info)
      : handle_(handle), descriptor_(d), info_(std::move(info)) {}
  void* handle_;
  const handeye_plugin_descriptor* descriptor_;
  PluginInfo info_;
};

/// <prefix>/lib/handeye/plugins for the running executable's <prefix>/bin:
/// the build tree's plugins for a built binary, the installed ones for an
/// installed one.
std::string default_plugin_dir();

/// Splits "a:b:c" into directories.
std::vector<std::string> split_search_path(const std::string& path);

/// Whether `name` can name a plugin: 1 to 64 of [A-Za-z0-9_-], so never a path.
bool is_plugin_name(std::string_view name) noexcept;
/// The file for plugin `name`: the first <dir>/<name>.so on the search path.
/// A `name` that is not a plugin name (a path, `..`) is refused.
Expected<std::string> find_plugin_file(const std::string& name,
                                       const std::vector<std::string>& search_path);

struct ScanEntry {
  std::string path;
  bool accepted = false;
  PluginInfo info;    ///< when accepted
  std::string error;  ///< when refused
};

/// Every *.so on the search path, opened and checked, in path then name order.
std::vector<ScanEntry> scan_plugins(const std::vector<std::string>& search_path,
                                    const HostFingerprint& host = {});

}  // namespace handeye
