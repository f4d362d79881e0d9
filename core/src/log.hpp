// Logging to stderr for the daemon's non-RT threads. Under systemd (stderr
// connected to the journal) each line carries a syslog priority prefix that
// journald understands; on a terminal, a plain level word.
//
// Thread contract: any non-RT thread; never the RT thread (it allocates and
// writes to a file descriptor).
#pragma once

#include <sstream>
#include <string>
#include <utility>

namespace handeye::log {

enum class Level { error = 3, warning = 4, notice = 5, info = 6, debug = 7 };

void set_threshold(Level l) noexcept;
void write(Level l, const std::string& message);

template <typename... Args>
std::string cat(Args&&... args) {
  std::ostringstream s;
  (s << ... << std::forward<Args>(args));
  return s.str();
}

template <typename... Args>
void error(Args&&... a) { write(Level::error, cat(std::forward<Args>(a)...)); }
template <typename... Args>
void warning(Args&&... a) { write(Level::warning, cat(std::forward<Args>(a)...)); }
template <typename... Args>
void info(Args&&... a) { write(Level::info, cat(std::forward<Args>(a)...)); }
template <typename... Args>
void debug(Args&&... a) { write(Level::debug, cat(std::forward<Args>(a)...)); }

}  // namespace handeye::log
