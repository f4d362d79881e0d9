#include "support/plugin_component.hpp"

#include <gtest/gtest.h>

#include "support/test_paths.hpp"

namespace handeye::test {

ComponentPtr make_component(const std::string& name) {
  auto lib = PluginLibrary::open(plugin_dir() + "/" + name + ".so");
  EXPECT_TRUE(lib.ok()) << lib.error();
  if (!lib.ok()) return nullptr;
  auto c = lib.value()->create();
  EXPECT_TRUE(c.ok()) << c.error();
  return c.ok() ? c.value() : nullptr;
}

}  // namespace handeye::test
