// One plugin source, compiled once per test variant with -D overrides of
// descriptor fields.
#include <stdexcept>

#include "handeye/plugin.hpp"

namespace {

class VariantHardware final : public handeye::Hardware {
 public:
  handeye::Result on_configure(handeye::Params& p) override { return p.finish(); }
  std::span<const handeye::JointInfo> joints() const noexcept override { return {}; }
  handeye::ReturnType read(const handeye::CycleContext&,
                           std::span<handeye::JointState>) noexcept override {
    return handeye::ReturnType::ok;
  }
  handeye::ReturnType write(const handeye::CycleContext&,
                            std::span<const double>) noexcept override {
    return handeye::ReturnType::ok;
  }
};

#ifdef VARIANT_THROWING_FACTORY
struct Exploding final : handeye::Hardware {
  Exploding() { throw std::runtime_error("no device on /dev/ttyUSB9"); }
  handeye::Result on_configure(handeye::Params&) override { return {}; }
  std::span<const handeye::JointInfo> joints() const noexcept override { return {}; }
  handeye::ReturnType read(const handeye::CycleContext&,
                           std::span<handeye::JointState>) noexcept override {
    return handeye::ReturnType::ok;
  }
  handeye::ReturnType write(const handeye::CycleContext&,
                            std::span<const double>) noexcept override {
    return handeye::ReturnType::ok;
  }
};
#endif

}  // namespace

#ifdef VARIANT_THROWING_FACTORY
HANDEYE_PLUGIN(hardware, Exploding, HANDEYE_VARIANT_NAME, "1.0")
#else

#ifndef VARIANT_MAGIC
#define VARIANT_MAGIC handeye::kPluginMagic
#endif
#ifndef VARIANT_ABI_MAJOR
#define VARIANT_ABI_MAJOR handeye::kAbiMajor
#endif
#ifndef VARIANT_ABI_MINOR
#define VARIANT_ABI_MINOR handeye::kAbiMinor
#endif
#ifndef VARIANT_STRUCT_SIZE
#define VARIANT_STRUCT_SIZE sizeof(handeye_plugin_descriptor)
#endif
#ifndef VARIANT_KIND
#define VARIANT_KIND 1
#endif
#ifndef VARIANT_COMPILER
#define VARIANT_COMPILER HANDEYE_COMPILER_ID
#endif
#ifndef VARIANT_STDLIB
#define VARIANT_STDLIB HANDEYE_STDLIB_ID
#endif
#ifndef VARIANT_SDK_HASH
#define VARIANT_SDK_HASH HANDEYE_SDK_HASH
#endif
#ifndef VARIANT_VERSION
#define VARIANT_VERSION "1.0"
#endif
#ifndef VARIANT_DECLARED_NAME
#define VARIANT_DECLARED_NAME HANDEYE_VARIANT_NAME
#endif

namespace {
handeye::Component* create(char*, std::size_t) {
#ifdef VARIANT_RAW_THROWING_FACTORY
  // Bypasses HANDEYE_PLUGIN's guard: the host must catch it.
  throw std::runtime_error("raw factory exception");
#else
  return new VariantHardware();
#endif
}
void destroy(handeye::Component* c) { delete c; }

const handeye_plugin_descriptor descriptor = {
    VARIANT_MAGIC,
    static_cast<std::uint16_t>(VARIANT_ABI_MAJOR),
    static_cast<std::uint16_t>(VARIANT_ABI_MINOR),
    static_cast<std::uint32_t>(VARIANT_STRUCT_SIZE),
    VARIANT_KIND,
    VARIANT_DECLARED_NAME,
    VARIANT_VERSION,
    VARIANT_COMPILER,
    VARIANT_STDLIB,
    VARIANT_SDK_HASH,
#ifdef VARIANT_NO_FACTORY
    nullptr,
#else
    &create,
#endif
    &destroy};
}  // namespace

extern "C" __attribute__((visibility("default"))) const handeye_plugin_descriptor*
handeye_plugin_entry(void) {
#ifdef VARIANT_NULL_DESCRIPTOR
  return nullptr;
#else
  return &descriptor;
#endif
}
#endif
