#include "frame_source.hpp"

#include <sys/stat.h>
#include <time.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <vector>

namespace handeye::camera {

std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

namespace {

void sleep_until_ns(std::int64_t t) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

class DeviceSource final : public FrameSource {
 public:
  DeviceSource(std::string device, cv::Size size, double fps, PixelEncoding encoding)
      : device_(std::move(device)), size_(size), fps_(fps), encoding_(encoding) {}

  Result open(std::int64_t) override {
    struct stat st {};
    if (::stat(device_.c_str(), &st) != 0) {
      return Result::failure(device_ + ": " + std::strerror(errno) + " (is the camera plugged in?)");
    }
    if (!S_ISCHR(st.st_mode)) return Result::failure(device_ + ": not a video device");
    try {
      if (!cap_.open(device_, cv::CAP_V4L2)) {
        return Result::failure(device_ + ": the V4L2 backend cannot open it (busy, or not a capture device)");
      }
      const int fourcc = encoding_ == PixelEncoding::mjpg ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G')
                                                          : cv::VideoWriter::fourcc('Y', 'U', 'Y', 'V');
      cap_.set(cv::CAP_PROP_FOURCC, fourcc);
      cap_.set(cv::CAP_PROP_FRAME_WIDTH, size_.width);
      cap_.set(cv::CAP_PROP_FRAME_HEIGHT, size_.height);
      cap_.set(cv::CAP_PROP_FPS, fps_);
      cap_.set(cv::CAP_PROP_BUFFERSIZE, 1);  // the newest frame, not a queue of old ones
      const cv::Size got(static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_WIDTH)),
                         static_cast<int>(cap_.get(cv::CAP_PROP_FRAME_HEIGHT)));
      if (got != size_) {
        cap_.release();
        return Result::failure(device_ + ": asked for " + std::to_string(size_.width) + "x" +
                               std::to_string(size_.height) + ", the device gives " +
                               std::to_string(got.width) + "x" + std::to_string(got.height));
      }
    } catch (const cv::Exception& e) {
      return Result::failure(device_ + ": " + e.err);
    }
    return Result::success();
  }

  bool read(cv::Mat& out, std::int64_t& stamp_ns) override {
    try {
      if (!cap_.read(out) || out.empty()) {
        why_ = device_ + ": stopped delivering frames (unplugged?)";
        return false;
      }
    } catch (const cv::Exception& e) {
      why_ = device_ + ": " + e.err;
      return false;
    }
    stamp_ns = monotonic_ns();
    if (out.size() != size_) {
      why_ = device_ + ": delivered a frame of another size";
      return false;
    }
    return true;
  }
  std::string why() const override { return why_; }
  void close() override { cap_.release(); }
  cv::Size size() const override { return size_; }

 private:
  std::string device_;
  cv::Size size_;
  double fps_;
  PixelEncoding encoding_;
  cv::VideoCapture cap_;
  std::string why_;
};

std::string format_index(const std::string& pattern, int i) {
  std::vector<char> buf(pattern.size() + 32);
  const int n = std::snprintf(buf.data(), buf.size(), pattern.c_str(), i);
  return n < 0 ? std::string() : std::string(buf.data(), std::min<std::size_t>(static_cast<std::size_t>(n), buf.size() - 1));
}

bool exists(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

class SequenceSource final : public FrameSource {
 public:
  SequenceSource(std::string pattern, double fps, bool paced, bool loop)
      : pattern_(std::move(pattern)), period_ns_(static_cast<std::int64_t>(1e9 / fps)), paced_(paced),
        loop_(loop) {}

  Result open(std::int64_t start_ns) override {
    if (Result r = check_pattern(pattern_); !r) return r;
    first_ = exists(format_index(pattern_, 0)) ? 0 : 1;
    count_ = 0;
    while (exists(format_index(pattern_, first_ + static_cast<int>(count_)))) ++count_;
    if (count_ == 0) {
      return Result::failure(pattern_ + ": no images (looked for " + format_index(pattern_, 0) + " and " +
                             format_index(pattern_, 1) + ")");
    }
    const cv::Mat first = cv::imread(format_index(pattern_, first_), cv::IMREAD_COLOR);
    if (first.empty()) return Result::failure(format_index(pattern_, first_) + ": not an image OpenCV reads");
    size_ = first.size();
    start_ns_ = start_ns;
    next_ = 0;
    return Result::success();
  }

  bool read(cv::Mat& out, std::int64_t& stamp_ns) override {
    if (next_ >= count_ && !loop_) {
      why_ = pattern_ + ": the sequence ended after " + std::to_string(count_) + " frames";
      return false;
    }
    const int index = first_ + static_cast<int>(next_ % count_);
    const std::string path = format_index(pattern_, index);
    out = cv::imread(path, cv::IMREAD_COLOR);
    if (out.empty() || out.size() != size_) {
      why_ = path + (out.empty() ? ": cannot be read" : ": of another size than the first image");
      return false;
    }
    stamp_ns = start_ns_ + next_ * period_ns_;
    ++next_;
    if (paced_) sleep_until_ns(stamp_ns);
    return true;
  }
  std::string why() const override { return why_; }
  void close() override {}
  cv::Size size() const override { return size_; }
  bool paced_by_consumer() const noexcept override { return !paced_; }

 private:
  std::string pattern_;
  std::int64_t period_ns_;
  bool paced_, loop_;
  int first_ = 0;
  std::int64_t count_ = 0, next_ = 0, start_ns_ = 0;
  cv::Size size_;
  std::string why_;
};

}  // namespace

bool is_sequence(const std::string& name) {
  return name.find('%') != std::string::npos;
}

Result check_pattern(const std::string& pattern) {
  int conversions = 0;
  for (std::size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (i + 1 < pattern.size() && pattern[i + 1] == '%') {
      ++i;
      continue;
    }
    std::size_t j = i + 1;
    if (j < pattern.size() && pattern[j] == '0') ++j;
    while (j < pattern.size() && pattern[j] >= '0' && pattern[j] <= '9' && j - i < 4) ++j;
    if (j >= pattern.size() || pattern[j] != 'd') {
      return Result::failure("'" + pattern + "': the only conversion allowed is one %d (or %04d)");
    }
    ++conversions;
    i = j;
  }
  if (conversions != 1) {
    return Result::failure("'" + pattern + "': needs exactly one %d for the frame number, has " +
                           std::to_string(conversions));
  }
  return Result::success();
}

std::unique_ptr<FrameSource> make_device_source(const std::string& device, cv::Size size, double fps,
                                                PixelEncoding encoding) {
  return std::make_unique<DeviceSource>(device, size, fps, encoding);
}

std::unique_ptr<FrameSource> make_sequence_source(const std::string& pattern, double fps, bool paced,
                                                  bool loop) {
  return std::make_unique<SequenceSource>(pattern, fps, paced, loop);
}

}  // namespace handeye::camera
