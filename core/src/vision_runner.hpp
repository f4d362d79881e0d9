// The vision thread of one vision component: grabs the camera's frames,
// has the component turn each into percepts, and publishes the newest
// percepts to the RT thread through a Latest (never waiting for it). While
// images are wanted (the camera topic has a reader), it also has the
// component draw what it saw on a frame, at most at the rate asked, and
// keeps the newest image for the DDS bridge.
//
// Thread contract: start()/stop() and the counters from the manager thread;
// percepts().read() from one reader (the RT thread); ImageExchange from any
// thread but the RT one (a mutex, held for a swap).
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "handeye/channel.hpp"
#include "handeye/component.hpp"
#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"
#include "head_history.hpp"

namespace handeye {

/// One drawn frame, encoded (Vision::draw).
struct ViewImage {
  std::uint64_t sequence = 0;  ///< the runner's count of images, from 1
  std::uint64_t frame = 0;     ///< the frame's sequence
  std::int64_t stamp_ns = 0;
  double head_pan = 0, head_tilt = 0;
  int width = 0, height = 0;
  double draw_us = 0;  ///< the vision thread's time to draw and encode it
  std::array<double, 12> camera_in_root{};  ///< the left camera at capture, row-major [R | t]
  std::array<double, 4> intrinsics{};       ///< fx, fy, cx, cy
  std::vector<std::uint8_t> jpeg;
};

/// Images between the vision thread that draws them and the DDS bridge that
/// publishes them: what is wanted, and the newest image. The daemon owns it
/// (it outlives every runner); one runner at a time draws into it.
class ImageExchange {
 public:
  /// Images drawn every period_s at least apart (JPEG quality 1-100), or
  /// none (period_s <= 0).
  void want(double period_s, int quality) noexcept {
    quality_.store(quality, std::memory_order_relaxed);
    period_ns_.store(period_s > 0 ? static_cast<std::int64_t>(period_s * 1e9) : 0, std::memory_order_release);
  }
  std::int64_t period_ns() const noexcept { return period_ns_.load(std::memory_order_acquire); }
  int quality() const noexcept { return quality_.load(std::memory_order_relaxed); }
  /// Vision thread: `image` becomes the newest (swapped: `image` gets the
  /// old buffer back to reuse).
  void put(ViewImage& image);
  /// The newest image, when its sequence is after `after`: swapped into
  /// `out` (whose buffer the exchange reuses). False when none is newer.
  bool take(ViewImage& out, std::uint64_t after);
  /// Images drawn so far, and the vision thread's time for them (ns).
  std::uint64_t images() const noexcept { return images_.load(std::memory_order_relaxed); }
  std::int64_t ns_total() const noexcept { return ns_total_.load(std::memory_order_relaxed); }
  std::int64_t ns_max() const noexcept { return ns_max_.load(std::memory_order_relaxed); }

 private:
  std::atomic<std::int64_t> period_ns_{0};
  std::atomic<int> quality_{80};
  std::mutex mutex_;
  ViewImage newest_;  // under mutex_
  std::uint64_t sequence_ = 0;  // under mutex_
  std::atomic<std::uint64_t> images_{0};
  std::atomic<std::int64_t> ns_total_{0}, ns_max_{0};
};

class VisionRunner {
 public:
  /// All must outlive the runner (it is stopped before any goes). A camera
  /// that does not read the head leaves a frame's head_pan and head_tilt
  /// NaN: they are filled in from `head` at the frame's capture time (0
  /// without a head: a fixed mount); a frame older than the history goes.
  VisionRunner(Vision& vision, StereoCamera& camera, const HeadHistory* head = nullptr);
  ~VisionRunner();
  VisionRunner(const VisionRunner&) = delete;
  VisionRunner& operator=(const VisionRunner&) = delete;

  void start();
  void stop();

  /// The newest percepts, for one reader (the DDS bridge, tests).
  Latest<PerceptSet>& percepts() noexcept { return percepts_; }
  /// The same, for the RT thread (the behaviours' host).
  Latest<PerceptSet>& rt_percepts() noexcept { return rt_percepts_; }
  std::uint64_t frames() const noexcept { return frames_.load(std::memory_order_relaxed); }
  /// Frames left out because the head's reading at their time was not known.
  std::uint64_t unplaced() const noexcept { return unplaced_.load(std::memory_order_relaxed); }
  /// Longest time one frame took in process(), ns.
  std::int64_t max_process_ns() const noexcept { return max_ns_.load(std::memory_order_relaxed); }

  /// Draws images into `images` as it wants them (null: none). Before
  /// start() or after stop().
  void set_images(ImageExchange* images) noexcept { images_ = images; }

 private:
  void run();

  Vision& vision_;
  StereoCamera& camera_;
  const HeadHistory* head_;
  StereoFrame frame_;
  PerceptSet out_;
  Latest<PerceptSet> percepts_, rt_percepts_;
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> frames_{0}, unplaced_{0};
  std::atomic<std::int64_t> max_ns_{0};
  // Images: where they go, and the vision thread's scratch.
  void draw_image();
  ImageExchange* images_ = nullptr;
  std::int64_t last_image_ns_ = 0;
  ViewImage scratch_;
  std::thread thread_;
};

}  // namespace handeye
