// libFuzzer target: the reference LWPR library's XML model files.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "lwpr_xml.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::string error;
  auto model = handeye::lwpr::parse_reference_xml(text, "fuzz.xml", error);
  if (!model) {
    if (error.empty()) __builtin_trap();
    return 0;
  }
  std::vector<double> x(static_cast<std::size_t>(model->parameters().n_in), 0.1);
  std::vector<double> y(static_cast<std::size_t>(model->parameters().n_out), 0.0);
  model->predict(x.data(), y.data(), nullptr);
  return 0;
}
