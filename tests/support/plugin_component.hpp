// A component made from a built plugin file, for tests of one plugin.
#pragma once

#include <string>

#include "plugin_loader.hpp"

namespace handeye::test {

/// Opens `<plugin_dir()>/<name>.so` and creates one component; fails the
/// calling test (and returns null) when that does not work.
ComponentPtr make_component(const std::string& name);

}  // namespace handeye::test
