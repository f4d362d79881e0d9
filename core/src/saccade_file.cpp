#include "saccade_file.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <vector>

#include "handeye/files.hpp"
#include "text_numbers.hpp"

namespace handeye {

namespace {

using text::number;
using text::parse_number;

}  // namespace

std::string format_saccade_map(const SaccadeMap& m) {
  std::ostringstream o;
  o << "# handeye saccade map: per retina cell, the head motion (pan tilt, rad)\n"
    << "# that brings a point at the cell's centre to the image centre\n";
  o << "format 1\n";
  o << "image " << m.width << ' ' << m.height << '\n';
  o << "learned_at " << number(m.pan0) << ' ' << number(m.tilt0) << ' ' << number(m.depth) << '\n';
  o << "views " << m.views << '\n';
  o << "rms_px " << number(m.rms_px) << '\n';
  o << "mount_rotation " << number(m.mount_rotation[0]) << ' ' << number(m.mount_rotation[1]) << ' '
    << number(m.mount_rotation[2]) << '\n';
  for (int ring = 0; ring < 2; ++ring) {
    const double* pan = ring == 0 ? m.inner_pan : m.outer_pan;
    const double* tilt = ring == 0 ? m.inner_tilt : m.outer_tilt;
    for (int j = 0; j < SaccadeMap::kCells; ++j) {
      o << (ring == 0 ? "inner " : "outer ") << j + 1 << ' ' << number(pan[j]) << ' ' << number(tilt[j])
        << '\n';
    }
  }
  return o.str();
}

Result parse_saccade_map(const std::string& text, const std::string& path, SaccadeMap& out) {
  SaccadeMap m;
  bool format = false, image = false, at = false, views = false, rms = false, rotation = false;
  bool inner[SaccadeMap::kCells] = {}, outer[SaccadeMap::kCells] = {};
  std::istringstream in(text);
  std::string line;
  int n = 0;
  while (std::getline(in, line)) {
    ++n;
    const auto fail = [&](const std::string& what) {
      return Result::failure(path + ":" + std::to_string(n) + ": " + what);
    };
    if (const auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string s; words >> s;) w.push_back(s);
    if (w.empty()) continue;
    const std::string& key = w[0];
    std::vector<double> v;
    for (std::size_t i = 1; i < w.size(); ++i) {
      double x = 0;
      if (!parse_number(w[i], x)) return fail(key + ": '" + w[i] + "' is not a finite number");
      v.push_back(x);
    }
    auto want = [&](std::size_t count, bool& seen) -> Result {
      if (seen) return fail(key + " appears twice");
      if (v.size() != count) return fail(key + " needs " + std::to_string(count) + " numbers, has " + std::to_string(v.size()));
      seen = true;
      return Result::success();
    };
    if (key == "format") {
      if (Result r = want(1, format); !r) return r;
      if (v[0] != 1) return fail("format " + w[1] + " is not one this daemon reads (1)");
    } else if (key == "image") {
      if (Result r = want(2, image); !r) return r;
      if (v[0] < 1 || v[1] < 1 || v[0] > 65536 || v[1] > 65536 || v[0] != std::floor(v[0]) || v[1] != std::floor(v[1]))
        return fail("image: the size must be whole pixels, 1..65536");
      m.width = static_cast<std::int32_t>(v[0]);
      m.height = static_cast<std::int32_t>(v[1]);
    } else if (key == "learned_at") {
      if (Result r = want(3, at); !r) return r;
      m.pan0 = v[0];
      m.tilt0 = v[1];
      m.depth = v[2];
    } else if (key == "views") {
      if (Result r = want(1, views); !r) return r;
      if (v[0] < 0 || v[0] > 1e6 || v[0] != std::floor(v[0])) return fail("views must be a count");
      m.views = static_cast<std::int32_t>(v[0]);
    } else if (key == "rms_px") {
      if (Result r = want(1, rms); !r) return r;
      m.rms_px = v[0];
    } else if (key == "mount_rotation") {
      if (Result r = want(3, rotation); !r) return r;
      for (int i = 0; i < 3; ++i) m.mount_rotation[i] = v[static_cast<std::size_t>(i)];
    } else if (key == "inner" || key == "outer") {
      if (v.size() != 3) return fail(key + " needs a cell (1..12) and its pan and tilt");
      if (v[0] < 1 || v[0] > 12 || v[0] != std::floor(v[0])) return fail(key + ": cell " + w[1] + " is not 1..12");
      const auto j = static_cast<std::size_t>(v[0]) - 1;
      bool& seen = key == "inner" ? inner[j] : outer[j];
      if (seen) return fail(key + " cell " + w[1] + " appears twice");
      seen = true;
      if (std::fabs(v[1]) > 1.5 || std::fabs(v[2]) > 1.5) return fail(key + " cell " + w[1] + ": a saccade beyond 1.5 rad");
      (key == "inner" ? m.inner_pan : m.outer_pan)[j] = v[1];
      (key == "inner" ? m.inner_tilt : m.outer_tilt)[j] = v[2];
    } else {
      return fail("unknown key '" + key + "'");
    }
  }
  const auto missing = [&](const std::string& what) { return Result::failure(path + ": no " + what + " (the file ends at line " + std::to_string(n) + ")"); };
  if (!format) return missing("format line");
  if (!image) return missing("image size");
  if (!at) return missing("learned_at");
  if (!views) return missing("views");
  if (!rms) return missing("rms_px");
  if (!rotation) return missing("mount_rotation");
  for (int j = 0; j < SaccadeMap::kCells; ++j) {
    if (!inner[j]) return missing("inner cell " + std::to_string(j + 1));
    if (!outer[j]) return missing("outer cell " + std::to_string(j + 1));
  }
  out = m;
  return Result::success();
}

Result read_saccade_map(const std::string& path, SaccadeMap& out) {
  std::string text;
  if (Result r = read_file(path, text); !r) return r;
  return parse_saccade_map(text, path, out);
}

}  // namespace handeye
