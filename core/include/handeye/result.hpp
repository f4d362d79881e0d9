// Status values that cross the plugin boundary instead of exceptions.
#pragma once

#include <string>
#include <utility>

namespace handeye {

/// What an RT-path call (read, update, write) reports for this cycle.
/// ok: carry on. error: the component failed; the host deactivates it and
/// everything that depends on it in the same cycle and puts it in the error
/// state. deactivate: the component asks to stop cleanly (it becomes inactive).
enum class ReturnType : int { ok = 0, error = 1, deactivate = 2 };

/// Outcome of a lifecycle callback (non-RT thread). A failure carries a
/// message that names what was wrong; it allocates only when it fails.
class [[nodiscard]] Result {
 public:
  Result() = default;
  static Result success() { return Result(); }
  static Result failure(std::string message) {
    Result r;
    r.ok_ = false;
    r.message_ = std::move(message);
    if (r.message_.empty()) r.message_ = "failed without a message";
    return r;
  }
  bool ok() const noexcept { return ok_; }
  explicit operator bool() const noexcept { return ok_; }
  const std::string& message() const noexcept { return message_; }

 private:
  bool ok_ = true;
  std::string message_;
};

}  // namespace handeye
