// A network's training samples on disk (paper A Fig. 5 step 5's "temporal
// memory", kept across restarts): a header, then one fixed-size record per
// sample, each with its own CRC-32, appended and synced by the trainer
// thread.
//
// File: "HEYESMPL" (8 bytes), u32 version (1), u32 n_in, u32 n_out, then
// records of n_in + n_out little-endian doubles and a u32 CRC-32 of them.
// A crash can only leave the last record short or unsynced: open() cuts
// such a tail off (and says so). Anything else wrong (a foreign file,
// other dimensions, a bad record before the last) is an error naming the
// file, and the file is left as it is.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "expected.hpp"
#include "handeye/result.hpp"

namespace handeye {

class SampleStore {
 public:
  SampleStore() = default;
  ~SampleStore();
  SampleStore(const SampleStore&) = delete;
  SampleStore& operator=(const SampleStore&) = delete;

  /// Opens (or creates) `path` for samples of this shape. `note` gets a
  /// line when a torn tail was cut off.
  Result open(const std::string& path, int n_in, int n_out, std::string* note = nullptr);
  bool is_open() const noexcept { return fd_ >= 0; }
  /// Appends one sample (n_in x values, n_out y values).
  Result append(std::span<const double> x, std::span<const double> y);
  /// Makes what was appended durable.
  Result sync();
  void close() noexcept;
  std::uint64_t count() const noexcept { return count_; }
  const std::string& path() const noexcept { return path_; }

  /// Every sample in `path`: rows of n_in inputs then n_out outputs.
  static Expected<std::vector<std::vector<double>>> read_all(const std::string& path, int n_in,
                                                             int n_out);

 private:
  std::string path_;
  int fd_ = -1;
  int n_in_ = 0, n_out_ = 0;
  std::uint64_t count_ = 0;
  bool dirty_ = false;
};

}  // namespace handeye
