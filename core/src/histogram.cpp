#include "histogram.hpp"

#include <cmath>

namespace handeye {

Histogram::Histogram(std::uint32_t range_us)
    : range_us_(range_us), buckets_(new std::atomic<std::uint32_t>[range_us]) {
  reset();
}

void Histogram::record(std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  const std::int64_t us = ns / 1000;
  // Single writer: load + store is enough and cheaper than a locked add.
  if (us < range_us_) {
    auto& b = buckets_[static_cast<std::size_t>(us)];
    b.store(b.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  } else {
    overflow_.store(overflow_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  if (ns > max_ns_.load(std::memory_order_relaxed)) max_ns_.store(ns, std::memory_order_relaxed);
  sum_ns_.store(sum_ns_.load(std::memory_order_relaxed) + ns, std::memory_order_relaxed);
  count_.store(count_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}

void Histogram::reset() noexcept {
  for (std::uint32_t i = 0; i < range_us_; ++i) buckets_[i].store(0, std::memory_order_relaxed);
  overflow_.store(0);
  count_.store(0);
  max_ns_.store(0);
  sum_ns_.store(0);
}

std::vector<std::pair<std::uint32_t, std::uint64_t>> Histogram::buckets(
    std::uint64_t* overflow) const {
  std::vector<std::pair<std::uint32_t, std::uint64_t>> out;
  for (std::uint32_t i = 0; i < range_us_; ++i) {
    const std::uint32_t n = buckets_[i].load(std::memory_order_relaxed);
    if (n != 0) out.emplace_back(i, n);
  }
  if (overflow != nullptr) *overflow = overflow_.load(std::memory_order_relaxed);
  return out;
}

LatencySummary Histogram::summary() const {
  LatencySummary s;
  std::uint64_t total = overflow_.load(std::memory_order_relaxed);
  for (std::uint32_t i = 0; i < range_us_; ++i) total += buckets_[i].load(std::memory_order_relaxed);
  s.count = total;
  s.max_us = static_cast<double>(max_ns_.load(std::memory_order_relaxed)) / 1000.0;
  if (total == 0) return s;
  s.mean_us = static_cast<double>(sum_ns_.load(std::memory_order_relaxed)) / 1000.0 /
              static_cast<double>(count_.load(std::memory_order_relaxed) > 0
                                      ? count_.load(std::memory_order_relaxed)
                                      : 1);
  // Percentile p: the smallest bucket whose cumulative count reaches
  // ceil(p * total); a value in the overflow range is reported as the max.
  auto at = [&](double p) {
    const auto need = static_cast<std::uint64_t>(std::ceil(p * static_cast<double>(total)));
    std::uint64_t cum = 0;
    for (std::uint32_t i = 0; i < range_us_; ++i) {
      cum += buckets_[i].load(std::memory_order_relaxed);
      if (cum >= need && cum > 0) return static_cast<double>(i);
    }
    return s.max_us;
  };
  s.p50_us = at(0.50);
  s.p99_us = at(0.99);
  s.p999_us = at(0.999);
  return s;
}

}  // namespace handeye
