// libFuzzer target: handeyed.yaml as text. Any input gives a configuration
// or an error that names where; nothing else (no crash, leak or hang).
#include <cstddef>
#include <cstdint>
#include <string>

#include "config.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto cfg = handeye::parse_config(text, "fuzz.yaml");
  if (!cfg.ok() && cfg.error().empty()) __builtin_trap();  // an error always says what
  return 0;
}
