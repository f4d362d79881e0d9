#include "serial_port.hpp"

#include <fcntl.h>
#include <poll.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace handeye::servo {
namespace {

speed_t speed_of(int baud) noexcept {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    default: return B0;
  }
}

int remaining_ms(std::chrono::steady_clock::time_point deadline) noexcept {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - std::chrono::steady_clock::now());
  return left.count() > 0 ? static_cast<int>(left.count()) : 0;
}

}  // namespace

bool SerialPort::baud_supported(int baud) noexcept { return speed_of(baud) != B0; }

Result SerialPort::open(const std::string& device, int baud) {
  close();
  device_ = device;
  if (!baud_supported(baud)) {
    return Result::failure(device + ": baud " + std::to_string(baud) +
                           " is not one of 9600, 19200, 38400, 57600, 115200, 230400");
  }
  const int fd = ::open(device.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    std::string hint;
    if (e == ENOENT) hint = " (is the controller plugged in? ls /dev/serial/by-id/)";
    if (e == EACCES) hint = " (the user needs the dialout group)";
    return Result::failure(device + ": " + std::strerror(e) + hint);
  }
  termios t{};
  if (::tcgetattr(fd, &t) != 0) {
    const int e = errno;
    ::close(fd);
    return Result::failure(device + ": not a serial port (" + std::strerror(e) + ")");
  }
  ::cfmakeraw(&t);
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(CSTOPB | PARENB | CRTSCTS);
  t.c_cc[VMIN] = 0;
  t.c_cc[VTIME] = 0;
  ::cfsetispeed(&t, speed_of(baud));
  ::cfsetospeed(&t, speed_of(baud));
  if (::tcsetattr(fd, TCSANOW, &t) != 0) {
    const int e = errno;
    ::close(fd);
    return Result::failure(device + ": cannot set " + std::to_string(baud) + " baud 8N1 (" +
                           std::strerror(e) + ")");
  }
  fd_ = fd;
  drain_input();
  error_.clear();
  return Result::success();
}

void SerialPort::close() noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void SerialPort::drain_input() noexcept {
  if (fd_ < 0) return;
  (void)::tcflush(fd_, TCIFLUSH);
  char buf[256];
  while (::read(fd_, buf, sizeof buf) > 0) {
  }
}

IoStatus SerialPort::fail(const char* what, int err) noexcept {
  const bool gone = err == EIO || err == ENXIO || err == ENODEV || err == EBADF;
  error_ = device_ + ": ";
  if (gone) error_ += "the port went away (unplugged?): ";
  error_ += what;
  if (err != 0 && std::strcmp(what, "hangup") != 0) {
    error_ += ": ";
    error_ += std::strerror(err);
  }
  return gone ? IoStatus::gone : IoStatus::error;
}

IoStatus SerialPort::write_all(std::string_view bytes, int timeout_ms) noexcept {
  if (fd_ < 0) return fail("not open", EBADF);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno != EAGAIN && errno != EINTR) return fail("write", errno);
    pollfd p{fd_, POLLOUT, 0};
    const int r = ::poll(&p, 1, remaining_ms(deadline));
    if (r == 0) {
      error_ = device_ + ": write timed out";
      return IoStatus::timeout;
    }
    if (r < 0 && errno != EINTR) return fail("poll", errno);
    if (r > 0 && (p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) return fail("hangup", EIO);
  }
  return IoStatus::ok;
}

IoStatus SerialPort::wait_readable(std::chrono::steady_clock::time_point deadline) noexcept {
  pollfd p{fd_, POLLIN, 0};
  const int ms = remaining_ms(deadline);
  const int r = ms > 0 ? ::poll(&p, 1, ms) : 0;
  if (r == 0) return IoStatus::timeout;
  if (r < 0) return errno == EINTR ? IoStatus::ok : fail("poll", errno);
  // The read before found nothing: a hangup now is the device gone (a
  // closed pseudo-terminal reads as readable and empty), not data to come.
  if ((p.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0) return fail("hangup", EIO);
  return IoStatus::ok;
}

IoStatus SerialPort::read_exact(std::size_t n, std::string& out, int timeout_ms) {
  out.clear();
  if (fd_ < 0) return fail("not open", EBADF);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  char buf[256];
  while (out.size() < n) {
    const std::size_t want = std::min(sizeof buf, n - out.size());
    const ssize_t got = ::read(fd_, buf, want);
    if (got > 0) {
      out.append(buf, static_cast<std::size_t>(got));
      continue;
    }
    if (got < 0 && errno != EAGAIN && errno != EINTR) return fail("read", errno);
    const IoStatus w = wait_readable(deadline);
    if (w == IoStatus::timeout) {
      error_ = device_ + ": " + std::to_string(out.size()) + " of " + std::to_string(n) +
               " bytes within " + std::to_string(timeout_ms) + " ms";
    }
    if (w != IoStatus::ok) return w;
  }
  return IoStatus::ok;
}

IoStatus SerialPort::read_until(char end, std::size_t max, std::string& out, int timeout_ms) {
  out.clear();
  if (fd_ < 0) return fail("not open", EBADF);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (out.size() < max) {
    char c = 0;
    const ssize_t got = ::read(fd_, &c, 1);
    if (got == 1) {
      out += c;
      if (c == end) return IoStatus::ok;
      continue;
    }
    if (got < 0 && errno != EAGAIN && errno != EINTR) return fail("read", errno);
    const IoStatus w = wait_readable(deadline);
    if (w == IoStatus::timeout) {
      error_ = device_ + ": no complete line within " + std::to_string(timeout_ms) + " ms";
    }
    if (w != IoStatus::ok) return w;
  }
  error_ = device_ + ": a line longer than " + std::to_string(max) + " bytes";
  return IoStatus::error;
}

}  // namespace handeye::servo
