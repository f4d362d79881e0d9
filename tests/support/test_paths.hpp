// Where the tests find the build's binaries and plugins.
#pragma once

#include <string>

namespace handeye::test {

std::string plugin_dir();       ///< the shipped plugins of this build
std::string test_plugin_dir();  ///< plugins built only for the tests
std::string bin_dir();
std::string source_dir();
/// A fresh directory under the test's temporary area.
std::string temp_dir(const std::string& name);
/// Writes `text` to `dir/name`; returns the path.
std::string write_file(const std::string& dir, const std::string& name, const std::string& text);
std::string read_file(const std::string& path);

}  // namespace handeye::test
