// libFuzzer target: an LWPR model file (HEYELWPR). A file that loads is a
// model that predicts and writes itself back byte for byte.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "lwpr_file.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  std::string error;
  auto model = handeye::lwpr::deserialize(bytes, "fuzz.lwpr", error);
  if (!model) {
    if (error.empty()) __builtin_trap();
    return 0;
  }
  std::vector<double> x(static_cast<std::size_t>(model->parameters().n_in), 0.1);
  std::vector<double> y(static_cast<std::size_t>(model->parameters().n_out), 0.0);
  model->predict(x.data(), y.data(), nullptr);
  if (handeye::lwpr::serialize(*model) != bytes) __builtin_trap();  // a round trip is exact
  return 0;
}
