// Where a camera's images come from: a V4L2 device through OpenCV's capture
// (MJPG or YUYV at a width, height and rate), or an image sequence on disk
// (`dir/left_%04d.png`) for tests and replay, paced at its own rate or as
// fast as the consumer takes the frames.
//
// Thread contract: open()/close() on the lifecycle thread while no read()
// runs; read() on the source's capture thread.
#pragma once

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>

#include "handeye/result.hpp"

namespace handeye::camera {

enum class PixelEncoding { mjpg, yuyv };

/// CLOCK_MONOTONIC in ns: the executive's clock, which frames are stamped with.
std::int64_t monotonic_ns() noexcept;

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Opens the device or finds the sequence; `start_ns` (CLOCK_MONOTONIC)
  /// is the time a paced sequence's first frame is due. A failure names the
  /// device or pattern and what is wrong.
  virtual Result open(std::int64_t start_ns) = 0;
  /// Blocks for the next frame (BGR); its capture time in `stamp_ns`. False
  /// when the source has ended or failed: why() says which.
  virtual bool read(cv::Mat& out, std::int64_t& stamp_ns) = 0;
  virtual std::string why() const = 0;
  virtual void close() = 0;
  /// The frame size it delivers (after open).
  virtual cv::Size size() const = 0;
  /// Whether the consumer paces it (a free-running sequence): the capture
  /// thread then reads the next frame only when the last one was taken.
  virtual bool paced_by_consumer() const noexcept { return false; }
};

/// A V4L2 device (`/dev/video0`, `/dev/v4l/by-id/...`).
std::unique_ptr<FrameSource> make_device_source(const std::string& device, cv::Size size, double fps,
                                                PixelEncoding encoding);

/// An image sequence: a printf pattern with one integer (`left_%04d.png`),
/// numbered from 0 or 1. `paced`: frame i is due at start + i / fps and is
/// stamped so; otherwise frames come as fast as they are taken, stamped
/// start + i / fps all the same (replay has no capture clock). `loop`
/// starts over at the end.
std::unique_ptr<FrameSource> make_sequence_source(const std::string& pattern, double fps, bool paced,
                                                  bool loop);

/// Whether `name` is a sequence pattern (it has a printf conversion) rather
/// than a device.
bool is_sequence(const std::string& name);

/// A sequence pattern has exactly one `%d` (with an optional width, `%04d`)
/// and no other conversion (`%%` is a literal per cent).
Result check_pattern(const std::string& pattern);

}  // namespace handeye::camera
