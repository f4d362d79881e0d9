#include "support/test_paths.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace handeye::test {

std::string plugin_dir() { return HANDEYE_PLUGIN_DIR; }
std::string test_plugin_dir() { return HANDEYE_TEST_PLUGIN_DIR; }
std::string bin_dir() { return HANDEYE_BIN_DIR; }
std::string source_dir() { return HANDEYE_SOURCE_DIR; }

std::string temp_dir(const std::string& name) {
  const auto base = std::filesystem::temp_directory_path() /
                    ("handeye-test-" + std::to_string(getpid()) + "-" + name);
  std::filesystem::remove_all(base);
  std::filesystem::create_directories(base);
  return base.string();
}

std::string write_file(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string path = (std::filesystem::path(dir) / name).string();
  std::ofstream(path, std::ios::binary) << text;
  return path;
}

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace handeye::test
