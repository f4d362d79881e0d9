// HANDEYE_DEMAND(condition, "what must hold"): a precondition checked in
// every build. When it does not hold, the daemon stops at once, naming the
// condition, the function and the place (a programming error: the caller
// broke a method's contract, and going on would corrupt state). Cheap: one
// branch; for calls off the RT path, or on it only where the branch is the
// whole cost (the failure path formats nothing, allocates nothing).
#pragma once

#include <cstdio>
#include <cstdlib>

namespace handeye::detail {

[[noreturn]] inline void demand_failed(const char* condition, const char* what, const char* function,
                                       const char* file, int line) noexcept {
  std::fprintf(stderr, "handeyed: precondition violated in %s (%s:%d): %s (%s)\n", function, file, line,
               what, condition);
  std::abort();
}

}  // namespace handeye::detail

#define HANDEYE_DEMAND(condition, what)                                                          \
  do {                                                                                           \
    if (!(condition)) [[unlikely]]                                                               \
      ::handeye::detail::demand_failed(#condition, what, __func__, __FILE__, __LINE__);          \
  } while (false)
