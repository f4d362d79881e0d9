#include "log.hpp"

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <mutex>

namespace handeye::log {
namespace {
std::atomic<int> g_threshold{static_cast<int>(Level::info)};
std::mutex g_mutex;

bool journal_attached() {
  static const bool attached = std::getenv("JOURNAL_STREAM") != nullptr;
  return attached;
}

const char* word(Level l) {
  switch (l) {
    case Level::error: return "error";
    case Level::warning: return "warning";
    case Level::notice: return "notice";
    case Level::info: return "info";
    case Level::debug: return "debug";
  }
  return "";
}
}  // namespace

void set_threshold(Level l) noexcept { g_threshold.store(static_cast<int>(l)); }

void write(Level l, const std::string& message) {
  if (static_cast<int>(l) > g_threshold.load(std::memory_order_relaxed)) return;
  std::lock_guard<std::mutex> lock(g_mutex);
  // One line per message: continuation lines keep the prefix so that the
  // journal keeps their priority.
  std::size_t start = 0;
  while (start <= message.size()) {
    std::size_t end = message.find('\n', start);
    if (end == std::string::npos) end = message.size();
    const std::string line = message.substr(start, end - start);
    if (journal_attached()) {
      std::fprintf(stderr, "<%d>%s\n", static_cast<int>(l), line.c_str());
    } else {
      std::fprintf(stderr, "handeyed: %s: %s\n", word(l), line.c_str());
    }
    start = end + 1;
  }
  std::fflush(stderr);
}

}  // namespace handeye::log
