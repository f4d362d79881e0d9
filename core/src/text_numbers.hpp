// Numbers in the state directory's text files (saccade maps, the obstacle
// map): written to 17 significant digits, so that a number read back is the
// number written; read whole and finite, or not at all.
//
// Thread contract: pure functions; any non-RT thread.
#pragma once

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace handeye::text {

inline std::string number(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

/// True when all of `s` is one finite number.
inline bool parse_number(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return end == s.c_str() + s.size() && std::isfinite(out);
}

}  // namespace handeye::text
