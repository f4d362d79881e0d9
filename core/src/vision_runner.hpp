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

namespace handeye {

class VisionRunner {
 public:
  /// Both must outlive the runner (it is stopped before either goes).
  VisionRunner(Vision& vision, StereoCamera& camera);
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
  /// Longest time one frame took in process(), ns.
  std::int64_t max_process_ns() const noexcept { return max_ns_.load(std::memory_order_relaxed); }

 private:
  void run();

  Vision& vision_;
  StereoCamera& camera_;
  StereoFrame frame_;
  PerceptSet out_;
  Latest<PerceptSet> percepts_, rt_percepts_;
  std::atomic<bool> running_{false};
  std::atomic<std::uint64_t> frames_{0};
  std::atomic<std::int64_t> max_ns_{0};
  std::thread thread_;
};

}  // namespace handeye
