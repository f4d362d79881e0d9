// libFuzzer target: a network's sample file (HEYESMPL records with CRCs),
// as the trainer opens it at start and an offline run reads it. Any input
// is read, cut at a torn tail, or refused with a message naming the file;
// a file that opens takes one more record and reads back with it.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include "handeye/files.hpp"
#include "sample_store.hpp"

namespace {

const std::string& path() {
  static const std::string p = [] {
    char dir[] = "/tmp/handeye-fuzz-samples.XXXXXX";
    if (mkdtemp(dir) == nullptr) __builtin_trap();
    return std::string(dir) + "/forward.samples";
  }();
  return p;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  if (!handeye::write_file_atomically(path(), bytes)) __builtin_trap();
  auto rows = handeye::SampleStore::read_all(path(), 5, 3);
  if (!rows.ok() && rows.error().empty()) __builtin_trap();
  handeye::SampleStore store;
  std::string note;
  if (handeye::Result r = store.open(path(), 5, 3, &note); r) {
    const std::uint64_t before = store.count();
    const double x[5] = {0.1, 0.2, 0.3, 0.4, 0.5}, y[3] = {1, 2, 3};
    if (!store.append(x, y) || !store.sync()) __builtin_trap();
    store.close();
    auto after = handeye::SampleStore::read_all(path(), 5, 3);
    if (!after.ok() || after.value().size() != before + 1) __builtin_trap();
  }
  std::remove(path().c_str());
  return 0;
}
