// The head's joint readings over the last second or so, stamped with the
// cycle's time: the RT thread records every cycle, a vision thread asks
// where the head was when a frame was captured (a camera that is not the
// head's own driver does not know; the frame comes later than the reading
// of its cycle, and the head may have moved since).
//
// A ring of seqlocked entries whose fields are sequentially consistent
// atomics (no fences, which ThreadSanitizer does not model; five locked
// stores a cycle cost nothing that matters): one writer, any number of
// readers, no lock, no allocation after construction.
// A reader that the writer laps retries, and gives up (false) rather than
// return a torn entry.
//
// Thread contract: record() from one thread (the RT thread); at() from any.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>

namespace handeye {

class HeadHistory {
 public:
  static constexpr std::size_t kSize = 1024;  ///< cycles kept (1 s at 1 kHz)

  /// RT: the head at `stamp_ns` (stamps increase).
  void record(std::int64_t stamp_ns, double pan, double tilt) noexcept {
    const std::uint64_t n = count_.load(std::memory_order_relaxed);
    Entry& e = ring_[n % kSize];
    const std::uint64_t s = e.seq.load();
    e.seq.store(s + 1);  // odd: being written
    e.stamp_ns.store(stamp_ns);
    e.pan.store(pan);
    e.tilt.store(tilt);
    e.seq.store(s + 2);
    count_.store(n + 1);
  }

  /// The head at `stamp_ns`: interpolated between the readings around it,
  /// the newest reading for a later time, the oldest kept for an earlier
  /// one. False when nothing was recorded yet (or the reader kept being
  /// lapped).
  bool at(std::int64_t stamp_ns, double& pan, double& tilt) const noexcept {
    for (int attempt = 0; attempt < 4; ++attempt) {
      const std::uint64_t n = count_.load();
      if (n == 0) return false;
      const std::uint64_t oldest = n > kSize ? n - kSize + 1 : 0;  // one slot of slack for the writer
      Sample later{}, earlier{};
      bool have_later = false, ok = true;
      for (std::uint64_t i = n; i-- > oldest;) {
        Sample s{};
        if (!read(i, s)) {
          ok = false;
          break;
        }
        if (s.stamp_ns <= stamp_ns) {
          earlier = s;
          if (!have_later) {
            pan = s.pan;  // newer than every reading
            tilt = s.tilt;
            return true;
          }
          const double f = static_cast<double>(stamp_ns - earlier.stamp_ns) /
                           static_cast<double>(later.stamp_ns - earlier.stamp_ns);
          pan = earlier.pan + f * (later.pan - earlier.pan);
          tilt = earlier.tilt + f * (later.tilt - earlier.tilt);
          return true;
        }
        later = s;
        have_later = true;
      }
      if (ok && have_later) {  // older than every reading kept
        pan = later.pan;
        tilt = later.tilt;
        return true;
      }
    }
    return false;
  }

 private:
  struct Sample {
    std::int64_t stamp_ns;
    double pan, tilt;
  };
  struct Entry {
    std::atomic<std::uint64_t> seq{0};
    std::atomic<std::int64_t> stamp_ns{0};
    std::atomic<double> pan{0}, tilt{0};
  };
  bool read(std::uint64_t i, Sample& out) const noexcept {
    const Entry& e = ring_[i % kSize];
    // All loads and stores sequentially consistent: a reader that saw any
    // field of a write in progress sees its odd sequence after.
    const std::uint64_t s0 = e.seq.load();
    if (s0 & 1) return false;
    out.stamp_ns = e.stamp_ns.load();
    out.pan = e.pan.load();
    out.tilt = e.tilt.load();
    // The entry must still be the i-th: written (i / kSize + 1) times.
    return e.seq.load() == s0 && s0 == 2 * (i / kSize + 1);
  }

  std::array<Entry, kSize> ring_{};
  std::atomic<std::uint64_t> count_{0};
};

}  // namespace handeye
