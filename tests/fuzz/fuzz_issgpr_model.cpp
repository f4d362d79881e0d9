// libFuzzer target: an I-SSGPR model file (HEYESSGP). A file that loads
// predicts and writes itself back byte for byte.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "issgpr_model.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  std::string error;
  auto model = handeye::issgpr::Model::deserialize(bytes, "fuzz.ssgp", error);
  if (!model) {
    if (error.empty()) __builtin_trap();
    return 0;
  }
  if (model->serialize() != bytes) __builtin_trap();  // a round trip is exact
  model->solve();
  const auto& p = model->parameters();
  std::vector<double> x(static_cast<std::size_t>(p.n_in), 0.1);
  std::vector<double> y(static_cast<std::size_t>(p.n_out), 0.0);
  model->predict(x.data(), y.data(), nullptr, nullptr);
  return 0;
}
