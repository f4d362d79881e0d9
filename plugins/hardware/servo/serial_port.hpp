// A serial port in raw mode (8N1, no flow control), for the device thread.
// Every call names the port in its errors; a port that went away (a USB
// adapter unplugged: EIO, POLLHUP) says so, distinct from a timeout.
//
// Thread contract: one thread at a time (the device thread, or the
// lifecycle thread while the device thread is stopped). Not for the RT
// thread: every call is a system call.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>
#include <string_view>

#include "handeye/result.hpp"

namespace handeye::servo {

enum class IoStatus { ok, timeout, gone, error };

class SerialPort {
 public:
  SerialPort() = default;
  ~SerialPort() { close(); }
  SerialPort(const SerialPort&) = delete;
  SerialPort& operator=(const SerialPort&) = delete;

  /// Opens `device` (symlinks are followed) at `baud`: 9600, 19200, 38400,
  /// 57600, 115200 or 230400.
  Result open(const std::string& device, int baud);
  void close() noexcept;
  bool is_open() const noexcept { return fd_ >= 0; }
  const std::string& device() const noexcept { return device_; }

  /// Discards whatever the device sent that nobody read.
  void drain_input() noexcept;
  /// Writes all of `bytes` within `timeout_ms`.
  IoStatus write_all(std::string_view bytes, int timeout_ms) noexcept;
  /// Reads exactly `n` bytes into `out` within `timeout_ms`.
  IoStatus read_exact(std::size_t n, std::string& out, int timeout_ms);
  /// Reads up to and including `end` (at most `max` bytes) within `timeout_ms`.
  IoStatus read_until(char end, std::size_t max, std::string& out, int timeout_ms);
  /// The last failure in words: "/dev/ttyUSB0: Input/output error".
  const std::string& last_error() const noexcept { return error_; }

  static bool baud_supported(int baud) noexcept;

 private:
  IoStatus fail(const char* what, int err) noexcept;
  /// Waits until the port is readable: ok, timeout, or gone on a hangup.
  IoStatus wait_readable(std::chrono::steady_clock::time_point deadline) noexcept;
  int fd_ = -1;
  std::string device_;
  std::string error_;
};

}  // namespace handeye::servo
