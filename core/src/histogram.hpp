// Fixed-bucket latency histogram for RT statistics: 1 us buckets up to a
// configured range, an overflow count, and the exact maximum.
//
// Thread contract: record() from one writer thread (RT-safe: no allocation,
// relaxed atomics only); summary() from any thread at any time (a snapshot
// that may straddle a record, never torn per bucket).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace handeye {

struct LatencySummary {
  std::uint64_t count = 0;
  double p50_us = 0, p99_us = 0, p999_us = 0, max_us = 0, mean_us = 0;
};

class Histogram {
 public:
  /// @param range_us values from 0 to range_us-1 us get their own bucket.
  explicit Histogram(std::uint32_t range_us = 20000);

  void record(std::int64_t ns) noexcept;
  void reset() noexcept;  ///< not concurrent with record()
  LatencySummary summary() const;
  /// Non-empty 1 us buckets as (us, count), ascending; the overflow count is
  /// returned separately (values >= the range).
  std::vector<std::pair<std::uint32_t, std::uint64_t>> buckets(std::uint64_t* overflow) const;
  std::uint64_t count() const noexcept { return count_.load(std::memory_order_relaxed); }

 private:
  std::uint32_t range_us_;
  std::unique_ptr<std::atomic<std::uint32_t>[]> buckets_;
  std::atomic<std::uint64_t> overflow_{0};
  std::atomic<std::uint64_t> count_{0};
  std::atomic<std::int64_t> max_ns_{0};
  std::atomic<std::int64_t> sum_ns_{0};
};

}  // namespace handeye
