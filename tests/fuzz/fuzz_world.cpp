// libFuzzer target: a simulator world file (etc/worlds/*.yaml) as text.
#include <cstddef>
#include <cstdint>
#include <string>

#include "world.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  handeye::sim::World world;
  std::string error;
  if (!handeye::sim::parse_world(text, "fuzz.yaml", world, error) && error.empty())
    __builtin_trap();
  return 0;
}
