// The plugin ABI: one extern "C" entry symbol returning a descriptor.
//
// A plugin is a shared object that exports exactly one symbol,
// `handeye_plugin_entry`, built with hidden visibility (handeye_add_plugin()
// in CMake does this). The host dlopen()s it with RTLD_NOW | RTLD_LOCAL,
// checks every descriptor field against its own, and refuses a mismatch
// naming the file, the field, what it expected and what it found.
//
// Usage, in one .cpp of the plugin:
//   HANDEYE_PLUGIN(hardware, MyArm, "my_arm", "1.2.0")
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <exception>
#include <type_traits>

#include "handeye/component.hpp"
#include "handeye/sdk_fingerprint.hpp"
#include "handeye/version.hpp"

namespace handeye {

/// "HEYE" in little-endian byte order.
inline constexpr std::uint32_t kPluginMagic = 0x45594548u;

enum class PluginKind : std::uint32_t { hardware = 1, vision = 2, learner = 3, behaviour = 4 };

inline const char* to_string(PluginKind k) noexcept {
  switch (k) {
    case PluginKind::hardware: return "hardware";
    case PluginKind::vision: return "vision";
    case PluginKind::learner: return "learner";
    case PluginKind::behaviour: return "behaviour";
  }
  return "unknown";
}

#define HANDEYE_DETAIL_STR2(x) #x
#define HANDEYE_DETAIL_STR(x) HANDEYE_DETAIL_STR2(x)

// Compiler family and major version: objects of one major share a C++ ABI.
#if defined(__clang__)
#define HANDEYE_COMPILER_ID "clang " HANDEYE_DETAIL_STR(__clang_major__)
#elif defined(__GNUC__)
#define HANDEYE_COMPILER_ID "gcc " HANDEYE_DETAIL_STR(__GNUC__)
#else
#define HANDEYE_COMPILER_ID "unknown"
#endif

// The C++ standard library and its string/list ABI: std::string and
// std::vector cross the plugin boundary in Params and JointInfo.
#if defined(_GLIBCXX_USE_CXX11_ABI)
#define HANDEYE_STDLIB_ID "libstdc++ cxx11-abi=" HANDEYE_DETAIL_STR(_GLIBCXX_USE_CXX11_ABI)
#elif defined(_LIBCPP_VERSION)
#define HANDEYE_STDLIB_ID "libc++ abi=" HANDEYE_DETAIL_STR(_LIBCPP_ABI_VERSION)
#else
#define HANDEYE_STDLIB_ID "unknown"
#endif

}  // namespace handeye

extern "C" {

/// Factory: returns a new component, or nullptr with a message in `error`.
typedef handeye::Component* (*handeye_create_fn)(char* error, std::size_t error_size);
typedef void (*handeye_destroy_fn)(handeye::Component* component);

/// The descriptor of ABI kAbiMajor.kAbiMinor (version.hpp). Later minors
/// append fields; struct_size tells the host how much of it the plugin knows.
struct handeye_plugin_descriptor {
  std::uint32_t magic;
  std::uint16_t abi_major;
  std::uint16_t abi_minor;
  std::uint32_t struct_size;
  std::uint32_t kind;         ///< handeye::PluginKind
  const char* name;           ///< plugin name, as used in configuration
  const char* version;        ///< the plugin's own version
  const char* compiler;       ///< HANDEYE_COMPILER_ID
  const char* stdlib_abi;     ///< HANDEYE_STDLIB_ID
  const char* sdk_hash;       ///< HANDEYE_SDK_HASH of the headers it was built against
  handeye_create_fn create;
  handeye_destroy_fn destroy;
};

typedef const handeye_plugin_descriptor* (*handeye_entry_fn)(void);

}  // extern "C"

#define HANDEYE_PLUGIN_ENTRY_SYMBOL "handeye_plugin_entry"

namespace handeye::detail {
inline void copy_error(char* out, std::size_t size, const char* what) noexcept {
  if (out == nullptr || size == 0) return;
  std::strncpy(out, what != nullptr ? what : "", size - 1);
  out[size - 1] = '\0';
}
}  // namespace handeye::detail

/// Defines the plugin's entry symbol. KIND is hardware, vision, learner or
/// behaviour; TYPE is default-constructible and derives from the matching
/// interface. A constructor that throws is reported, never propagated.
#define HANDEYE_PLUGIN(KIND, TYPE, NAME, VERSION)                                              \
  namespace {                                                                                  \
  handeye::Component* handeye_plugin_create(char* error, std::size_t error_size) {             \
    try {                                                                                      \
      return new TYPE();                                                                       \
    } catch (const std::exception& e) {                                                        \
      handeye::detail::copy_error(error, error_size, e.what());                                \
    } catch (...) {                                                                            \
      handeye::detail::copy_error(error, error_size, "unknown exception");                     \
    }                                                                                          \
    return nullptr;                                                                            \
  }                                                                                            \
  void handeye_plugin_destroy(handeye::Component* c) { delete c; }                             \
  const handeye_plugin_descriptor handeye_plugin_descriptor_v = {                              \
      handeye::kPluginMagic,                                                                   \
      handeye::kAbiMajor,                                                                      \
      handeye::kAbiMinor,                                                                      \
      sizeof(handeye_plugin_descriptor),                                                       \
      static_cast<std::uint32_t>(handeye::PluginKind::KIND),                                   \
      NAME,                                                                                    \
      VERSION,                                                                                 \
      HANDEYE_COMPILER_ID,                                                                     \
      HANDEYE_STDLIB_ID,                                                                       \
      HANDEYE_SDK_HASH,                                                                        \
      &handeye_plugin_create,                                                                  \
      &handeye_plugin_destroy};                                                                \
  static_assert(std::is_base_of_v<handeye::Component, TYPE>, "a plugin type is a Component"); \
  }                                                                                            \
  extern "C" __attribute__((visibility("default"))) const handeye_plugin_descriptor*          \
  handeye_plugin_entry(void) {                                                                 \
    return &handeye_plugin_descriptor_v;                                                       \
  }
