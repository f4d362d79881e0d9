// Lock-free channels between two threads (one producer, one consumer).
//
// SpscQueue: bounded FIFO where every message matters (commands, samples,
// events). Wait-free push and pop, fixed capacity, no allocation after
// construction: boost::lockfree::spsc_queue with compile-time capacity, the
// fastest of the SPSC queues measured on this class of machine.
//
// Latest: a latest-value channel (triple buffer) where only the newest value
// matters (percepts, state snapshots). The writer never waits for the reader
// and the reader never sees a torn value; T is copied, so it should be a
// fixed-size type.
//
// Thread contract: exactly one producer thread and one consumer thread per
// channel; both sides are RT-safe (no allocation, no lock, no system call).
#pragma once

#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <type_traits>

#include <boost/lockfree/policies.hpp>
#include <boost/lockfree/spsc_queue.hpp>

namespace handeye {

template <typename T, std::size_t Capacity>
class SpscQueue {
  static_assert(std::is_trivially_copyable_v<T> || std::is_nothrow_copy_assignable_v<T>,
                "SpscQueue items are copied on the RT path and must not throw");

 public:
  /// Producer: false when full (the item is not queued; count it as a drop).
  bool try_push(const T& item) noexcept { return queue_.push(item); }
  /// Consumer: false when empty.
  bool try_pop(T& out) noexcept { return queue_.pop(out); }
  /// Consumer only: items waiting.
  std::size_t size_approx() const noexcept { return queue_.read_available(); }
  /// Producer only: room left.
  std::size_t room_approx() const noexcept { return queue_.write_available(); }
  static constexpr std::size_t capacity() noexcept { return Capacity; }

 private:
  boost::lockfree::spsc_queue<T, boost::lockfree::capacity<Capacity>> queue_;
};

template <typename T>
class Latest {
  static_assert(std::is_nothrow_copy_assignable_v<T>, "Latest values are copied on the RT path");

 public:
  /// Producer: publishes a new value, replacing any the reader has not taken.
  void write(const T& value) noexcept {
    slots_[back_].value = value;
    const std::uint8_t old = middle_.exchange(static_cast<std::uint8_t>(back_ | kFresh),
                                              std::memory_order_acq_rel);
    back_ = old & kIndexMask;
  }

  /// Consumer: copies the newest value into `out` and returns true if a value
  /// was written since the last read; returns false (and leaves `out`) if not.
  bool try_read(T& out) noexcept {
    if ((middle_.load(std::memory_order_acquire) & kFresh) == 0) return false;
    const std::uint8_t old = middle_.exchange(front_, std::memory_order_acq_rel);
    front_ = old & kIndexMask;
    out = slots_[front_].value;
    return true;
  }

  /// Consumer: the newest value (the last one read if nothing new came).
  const T& read() noexcept {
    if ((middle_.load(std::memory_order_acquire) & kFresh) != 0) {
      const std::uint8_t old = middle_.exchange(front_, std::memory_order_acq_rel);
      front_ = old & kIndexMask;
    }
    return slots_[front_].value;
  }

 private:
  static constexpr std::uint8_t kFresh = 0x4;
  static constexpr std::uint8_t kIndexMask = 0x3;
  struct alignas(64) Slot {
    T value{};
  };
  std::array<Slot, 3> slots_{};
  alignas(64) std::atomic<std::uint8_t> middle_{1};
  alignas(64) std::uint8_t back_ = 0;   // producer's slot
  alignas(64) std::uint8_t front_ = 2;  // consumer's slot
};

}  // namespace handeye
