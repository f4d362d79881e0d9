// The vision thread of one vision component: grabs the camera's frames,
// has the component turn each into percepts, and publishes the newest
// percepts to the RT thread through a Latest (never waiting for it).
//
// Thread contract: start()/stop() and the counters from the manager thread;
// percepts().read() from one reader (the RT thread).
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <thread>

#include "handeye/channel.hpp"
#include "handeye/component.hpp"
#include "handeye/devices.hpp"
#include "handeye/percepts.hpp"
#include "head_history.hpp"

namespace handeye {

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
  std::thread thread_;
};

}  // namespace handeye
