// A plugin that needs a symbol nothing provides: dlopen(RTLD_NOW) refuses it.
#include "handeye/plugin.hpp"

extern "C" int handeye_test_symbol_that_does_not_exist(void);

extern "C" __attribute__((visibility("default"))) const handeye_plugin_descriptor*
handeye_plugin_entry(void) {
  static int x = handeye_test_symbol_that_does_not_exist();
  (void)x;
  return nullptr;
}
