#include "vision_runner.hpp"

#include <pthread.h>
#include <time.h>

#include <cmath>

#include "handeye/stereo_geometry.hpp"

namespace handeye {

namespace {
std::int64_t monotonic_ns() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}
}  // namespace

VisionRunner::VisionRunner(Vision& vision, StereoCamera& camera, const HeadHistory* head)
    : vision_(vision), camera_(camera), head_(head) {
  camera_.prepare(frame_);
}

VisionRunner::~VisionRunner() {
  stop();
}

void VisionRunner::start() {
  if (running_.exchange(true)) return;
  thread_ = std::thread([this] {
    pthread_setname_np(pthread_self(), "handeye-vision");
    run();
  });
}

void VisionRunner::stop() {
  if (!running_.exchange(false)) return;
  if (thread_.joinable()) thread_.join();
}

void VisionRunner::run() {
  while (running_.load(std::memory_order_acquire)) {
    // A bounded wait, so that stop() is seen within it.
    if (!camera_.grab(frame_, 100'000'000)) continue;
    if (std::isnan(frame_.head_pan) || std::isnan(frame_.head_tilt)) {
      // Where the head was when the frame was captured.
      double pan = 0, tilt = 0;
      if (head_ != nullptr && !head_->at(frame_.stamp_ns, pan, tilt)) {
        unplaced_.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      frame_.head_pan = pan;
      frame_.head_tilt = tilt;
    }
    const std::int64_t t0 = monotonic_ns();
    vision_.process(frame_, out_);
    const std::int64_t dt = monotonic_ns() - t0;
    if (dt > max_ns_.load(std::memory_order_relaxed)) max_ns_.store(dt, std::memory_order_relaxed);
    percepts_.write(out_);
    rt_percepts_.write(out_);
    frames_.fetch_add(1, std::memory_order_relaxed);
    draw_image();
  }
}

void VisionRunner::draw_image() {
  if (images_ == nullptr) return;
  const std::int64_t period = images_->period_ns();
  if (period <= 0) return;
  const std::int64_t t0 = monotonic_ns();
  if (last_image_ns_ != 0 && t0 - last_image_ns_ < period) return;
  if (!vision_.draw(frame_, out_, images_->quality(), scratch_.jpeg, scratch_.width, scratch_.height) ||
      scratch_.jpeg.empty())
    return;
  last_image_ns_ = t0;
  scratch_.frame = frame_.sequence;
  scratch_.stamp_ns = frame_.stamp_ns;
  scratch_.head_pan = frame_.head_pan;
  scratch_.head_tilt = frame_.head_tilt;
  scratch_.draw_us = static_cast<double>(monotonic_ns() - t0) * 1e-3;
  // Where the camera was, so that a viewer can take a pixel to its ray.
  const StereoModel& model = camera_.stereo_model();
  const Eigen::Isometry3d pose = left_camera_in_root(model, frame_.head_pan, frame_.head_tilt);
  for (std::size_t r = 0; r < 3; ++r) {
    const auto row = static_cast<Eigen::Index>(r);
    for (std::size_t c = 0; c < 3; ++c) scratch_.camera_in_root[r * 4 + c] = pose.linear()(row, static_cast<Eigen::Index>(c));
    scratch_.camera_in_root[r * 4 + 3] = pose.translation()(row);
  }
  scratch_.intrinsics = {model.intrinsics.fx, model.intrinsics.fy, model.intrinsics.cx, model.intrinsics.cy};
  images_->put(scratch_);
}

void ImageExchange::put(ViewImage& image) {
  const auto ns = static_cast<std::int64_t>(image.draw_us * 1e3);
  ns_total_.fetch_add(ns, std::memory_order_relaxed);
  if (ns > ns_max_.load(std::memory_order_relaxed)) ns_max_.store(ns, std::memory_order_relaxed);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    image.sequence = ++sequence_;
    std::swap(image, newest_);
  }
  images_.fetch_add(1, std::memory_order_relaxed);
}

bool ImageExchange::take(ViewImage& out, std::uint64_t after) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (newest_.sequence <= after || newest_.jpeg.empty()) return false;
  std::swap(out, newest_);
  newest_.jpeg.clear();
  return true;
}
}  // namespace handeye
