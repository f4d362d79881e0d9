#include "plugin_loader.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <system_error>

namespace handeye {
namespace {

std::string refused(const std::string& path, const std::string& why) {
  return "plugin " + path + " refused: " + why;
}

std::string mismatch(const std::string& path, const char* field, const std::string& expected,
                     const std::string& found) {
  return refused(path, std::string(field) + ": expected " + expected + ", found " + found);
}

std::string text_or(const char* s, const char* fallback) { return s != nullptr ? s : fallback; }

bool known_kind(std::uint32_t k) {
  return k >= static_cast<std::uint32_t>(PluginKind::hardware) &&
         k <= static_cast<std::uint32_t>(PluginKind::behaviour);
}

}  // namespace

Expected<std::shared_ptr<PluginLibrary>> PluginLibrary::open(const std::string& path,
                                                             const HostFingerprint& host) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return Error{refused(path, "no such file")};
  }
  dlerror();
  void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (handle == nullptr) {
    return Error{refused(path, std::string("cannot be loaded: ") + text_or(dlerror(), "?"))};
  }
  auto fail = [&](std::string message) -> Expected<std::shared_ptr<PluginLibrary>> {
    dlclose(handle);
    return Error{std::move(message)};
  };
  void* sym = dlsym(handle, HANDEYE_PLUGIN_ENTRY_SYMBOL);
  if (sym == nullptr) {
    return fail(refused(path, "no entry symbol " HANDEYE_PLUGIN_ENTRY_SYMBOL
                              " (not a handeye plugin, or built without HANDEYE_PLUGIN)"));
  }
  auto entry = reinterpret_cast<handeye_entry_fn>(sym);
  const handeye_plugin_descriptor* d = entry();
  if (d == nullptr) return fail(refused(path, "entry symbol returned no descriptor"));

  if (d->magic != kPluginMagic) {
    std::array<char, 16> hex{};
    std::snprintf(hex.data(), hex.size(), "0x%08x", d->magic);
    return fail(mismatch(path, "magic", "0x45594548", hex.data()));
  }
  if (d->abi_major != host.abi_major) {
    return fail(mismatch(path, "ABI major", std::to_string(host.abi_major),
                         std::to_string(d->abi_major)));
  }
  if (d->struct_size < sizeof(handeye_plugin_descriptor)) {
    return fail(mismatch(path, "descriptor size",
                         "at least " + std::to_string(sizeof(handeye_plugin_descriptor)),
                         std::to_string(d->struct_size)));
  }
  if (d->abi_minor > host.abi_minor) {
    return fail(mismatch(path, "ABI minor", "at most " + std::to_string(host.abi_minor),
                         std::to_string(d->abi_minor)));
  }
  if (!known_kind(d->kind)) {
    return fail(mismatch(path, "kind", "hardware, vision, learner or behaviour",
                         std::to_string(d->kind)));
  }
  if (d->name == nullptr || d->name[0] == '\0') {
    return fail(refused(path, "descriptor has no name"));
  }
  const std::string compiler = text_or(d->compiler, "(none)");
  if (compiler != host.compiler) return fail(mismatch(path, "compiler", host.compiler, compiler));
  const std::string stdlib = text_or(d->stdlib_abi, "(none)");
  if (stdlib != host.stdlib_abi) {
    return fail(mismatch(path, "C++ standard library ABI", host.stdlib_abi, stdlib));
  }
  const std::string hash = text_or(d->sdk_hash, "(none)");
  if (hash != host.sdk_hash) return fail(mismatch(path, "SDK header hash", host.sdk_hash, hash));
  if (d->create == nullptr || d->destroy == nullptr) {
    return fail(refused(path, "descriptor has no factory"));
  }

  PluginInfo info;
  info.path = path;
  info.kind = static_cast<PluginKind>(d->kind);
  info.name = d->name;
  info.version = text_or(d->version, "");
  info.abi_major = d->abi_major;
  info.abi_minor = d->abi_minor;
  info.compiler = compiler;
  info.stdlib_abi = stdlib;
  info.sdk_hash = hash;
  return std::shared_ptr<PluginLibrary>(new PluginLibrary(handle, d, std::move(info)));
}

PluginLibrary::~PluginLibrary() {
  if (handle_ != nullptr) dlclose(handle_);
}

Expected<ComponentPtr> PluginLibrary::create() {
  std::array<char, 512> error{};
  Component* c = nullptr;
  try {
    c = descriptor_->create(error.data(), error.size());
  } catch (const std::exception& e) {
    return Error{"plugin " + info_.name + " (" + info_.path + "): factory threw: " + e.what()};
  } catch (...) {
    return Error{"plugin " + info_.name + " (" + info_.path + "): factory threw"};
  }
  if (c == nullptr) {
    const std::string why = error[0] != '\0' ? std::string(error.data()) : "returned nothing";
    return Error{"plugin " + info_.name + " (" + info_.path + "): factory failed: " + why};
  }
  auto self = shared_from_this();
  handeye_destroy_fn destroy = descriptor_->destroy;
  return ComponentPtr(c, [self, destroy](Component* p) { destroy(p); });
}

std::string default_plugin_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return HANDEYE_PLUGIN_SUBDIR;
  return (exe.parent_path().parent_path() / HANDEYE_PLUGIN_SUBDIR).lexically_normal().string();
}

std::vector<std::string> split_search_path(const std::string& path) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (start <= path.size()) {
    std::size_t end = path.find(':', start);
    if (end == std::string::npos) end = path.size();
    if (end > start) out.push_back(path.substr(start, end - start));
    start = end + 1;
  }
  return out;
}

bool is_plugin_name(std::string_view name) noexcept {
  if (name.empty() || name.size() > 64) return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}

Expected<std::string> find_plugin_file(const std::string& name,
                                       const std::vector<std::string>& search_path) {
  // A name, never a path: whatever names a plugin (a configuration, a remote
  // command) can only pick one of the .so files on the search path.
  if (!is_plugin_name(name)) {
    return Error{"'" + name +
                 "' is not a plugin name (letters, digits, '_' and '-', at most 64; a plugin "
                 "is found by name on the plugin path, never by a path)"};
  }
  std::string dirs;
  for (const std::string& dir : search_path) {
    const std::filesystem::path p = std::filesystem::path(dir) / (name + ".so");
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec)) return p.string();
    dirs += (dirs.empty() ? "" : ", ") + dir;
  }
  return Error{"plugin '" + name + "' not found (looked for " + name + ".so in " +
               (dirs.empty() ? std::string("an empty search path") : dirs) + ")"};
}

std::vector<ScanEntry> scan_plugins(const std::vector<std::string>& search_path,
                                    const HostFingerprint& host) {
  std::vector<ScanEntry> out;
  for (const std::string& dir : search_path) {
    std::error_code ec;
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec)) {
      if (e.path().extension() == ".so") files.push_back(e.path().string());
    }
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) {
      ScanEntry entry;
      entry.path = f;
      auto lib = PluginLibrary::open(f, host);
      if (lib) {
        entry.accepted = true;
        entry.info = lib.value()->info();
      } else {
        entry.error = lib.error();
      }
      out.push_back(std::move(entry));
    }
  }
  return out;
}

}  // namespace handeye
