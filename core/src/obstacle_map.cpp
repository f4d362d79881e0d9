#include "obstacle_map.hpp"

#include <algorithm>
#include <utility>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

#include "handeye/files.hpp"
#include "text_numbers.hpp"

namespace handeye {

namespace {

double distance(const std::array<double, 3>& p, const std::array<double, 3>& q) noexcept {
  return std::sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                   (p[2] - q[2]) * (p[2] - q[2]));
}

using text::number;
using text::parse_number;

}  // namespace

double distance_to_segment(const std::array<double, 3>& p, const std::array<double, 3>& a,
                           const std::array<double, 3>& b) noexcept {
  double ab2 = 0, t = 0;
  for (int i = 0; i < 3; ++i) {
    ab2 += (b[i] - a[i]) * (b[i] - a[i]);
    t += (p[i] - a[i]) * (b[i] - a[i]);
  }
  t = ab2 > 0 ? std::clamp(t / ab2, 0.0, 1.0) : 0.0;
  std::array<double, 3> q{};
  for (int i = 0; i < 3; ++i) q[i] = a[i] + t * (b[i] - a[i]);
  return distance(p, q);
}

int ObstacleMap::add(const std::array<double, 3>& point, std::int64_t stamp_ns, std::string_view kind) {
  return add_segment(point, point, stamp_ns, kind);
}

int ObstacleMap::add_segment(const std::array<double, 3>& a, const std::array<double, 3>& b, std::int64_t stamp_ns,
                             std::string_view kind) {
  for (const auto* p : {&a, &b}) {
    if (!std::isfinite((*p)[0]) || !std::isfinite((*p)[1]) || !std::isfinite((*p)[2])) return -1;
  }
  ++revision_;
  std::array<double, 3> mid{};
  for (int i = 0; i < 3; ++i) mid[static_cast<std::size_t>(i)] = 0.5 * (a[static_cast<std::size_t>(i)] + b[static_cast<std::size_t>(i)]);
  // The nearest estimate whose surface is within join_m (of an end or the middle).
  int best = -1;
  double best_gap = 0;
  for (std::size_t i = 0; i < estimates_.size(); ++i) {
    const ObstacleEstimate& e = estimates_[i];
    const double gap = std::min({distance_to_segment(a, e.a, e.b), distance_to_segment(b, e.a, e.b),
                                 distance_to_segment(mid, e.a, e.b)}) -
                       e.radius;
    if (gap <= options_.join_m && (best < 0 || gap < best_gap)) {
      best = static_cast<int>(i);
      best_gap = gap;
    }
  }
  if (best < 0) {
    if (estimates_.size() >= options_.max_estimates) estimates_.erase(estimates_.begin());
    ObstacleEstimate e;
    e.kind = std::string(kind);
    e.contacts = 1;
    e.a = a;
    e.b = b;
    e.radius = options_.margin_m;
    e.first_ns = e.last_ns = stamp_ns;
    estimates_.push_back(std::move(e));
    return static_cast<int>(estimates_.size()) - 1;
  }
  ObstacleEstimate& e = estimates_[static_cast<std::size_t>(best)];
  // The farthest pair of the ends and the new ones (the estimate's pair
  // first: it stays unless a new end makes a longer one).
  const std::array<double, 3> ends[4] = {e.a, e.b, a, b};
  int ia = 0, ib = 1;
  double longest = distance(e.a, e.b);
  for (int i = 0; i < 4; ++i) {
    for (int j = i + 1; j < 4; ++j) {
      const double d = distance(ends[i], ends[j]);
      if (d > longest) {
        longest = d;
        ia = i;
        ib = j;
      }
    }
  }
  // (A new end that replaces a takes a's place: a-b keeps its direction.)
  if (ia == 1 && ib >= 2) std::swap(ia, ib);
  e.a = ends[ia];
  e.b = ends[ib];
  e.contacts += 1;
  e.radius = std::min(options_.max_radius_m, options_.margin_m + options_.growth_m * (e.contacts - 1));
  e.last_ns = stamp_ns;
  return best;
}

void ObstacleMap::clear() {
  estimates_.clear();
  ++revision_;
}

void ObstacleMap::assign(std::vector<ObstacleEstimate> estimates) {
  estimates_ = std::move(estimates);
  ++revision_;
}

std::string format_obstacles(const ObstacleMap& map) {
  std::ostringstream o;
  o << "# handeye obstacle map: what the arm met and the eye did not see\n"
    << "# estimate KIND CONTACTS AX AY AZ BX BY BZ RADIUS FIRST_NS LAST_NS (m, root frame)\n"
    << "format 1\n";
  for (const ObstacleEstimate& e : map.estimates()) {
    o << "estimate " << e.kind << ' ' << e.contacts;
    for (double v : e.a) o << ' ' << number(v);
    for (double v : e.b) o << ' ' << number(v);
    o << ' ' << number(e.radius) << ' ' << e.first_ns << ' ' << e.last_ns << '\n';
  }
  return o.str();
}

Result parse_obstacles(const std::string& text, const std::string& path, ObstacleMap& out) {
  std::istringstream in(text);
  std::string line;
  int n = 0;
  bool format = false;
  std::vector<ObstacleEstimate> read;
  auto fail = [&](const std::string& what) {
    return Result::failure(path + ":" + std::to_string(n) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::istringstream words(line);
    std::vector<std::string> w;
    for (std::string x; words >> x;) w.push_back(x);
    if (w.empty()) continue;
    if (w[0] == "format") {
      if (w.size() != 2 || w[1] != "1") return fail("format: only 1 is known");
      format = true;
      continue;
    }
    if (!format) return fail("the first line must be 'format 1'");
    if (w[0] != "estimate") return fail("unknown key '" + w[0] + "'");
    if (w.size() != 12) return fail("estimate: needs KIND CONTACTS AX AY AZ BX BY BZ RADIUS FIRST_NS LAST_NS");
    ObstacleEstimate e;
    e.kind = w[1];
    if (e.kind != "touch" && e.kind != "stall") return fail("estimate: kind '" + e.kind + "' is not touch or stall");
    double v[8];  // contacts, a, b, radius
    for (std::size_t i = 0; i < 8; ++i) {
      if (!parse_number(w[2 + i], v[i])) return fail("estimate: '" + w[2 + i] + "' is not a finite number");
    }
    if (v[0] < 1 || v[0] != std::floor(v[0]) || v[0] > 1e9) return fail("estimate: contacts must be a whole number >= 1");
    e.contacts = static_cast<std::uint32_t>(v[0]);
    for (int i = 0; i < 3; ++i) {
      e.a[static_cast<std::size_t>(i)] = v[1 + i];
      e.b[static_cast<std::size_t>(i)] = v[4 + i];
    }
    e.radius = v[7];
    if (!(e.radius > 0 && e.radius <= 10)) return fail("estimate: radius must be in (0, 10] m");
    for (int i = 0; i < 6; ++i) {
      if (std::abs(v[1 + i]) > 100) return fail("estimate: a point beyond 100 m");
    }
    char* end = nullptr;
    const std::string& f = w[10];
    const std::string& l = w[11];
    e.first_ns = std::strtoll(f.c_str(), &end, 10);
    if (f.empty() || *end != '\0') return fail("estimate: FIRST_NS '" + f + "' is not an integer");
    e.last_ns = std::strtoll(l.c_str(), &end, 10);
    if (l.empty() || *end != '\0') return fail("estimate: LAST_NS '" + l + "' is not an integer");
    if (read.size() >= out.options().max_estimates)
      return fail("more than " + std::to_string(out.options().max_estimates) + " estimates");
    read.push_back(std::move(e));
  }
  if (!format) return Result::failure(path + ": empty: no 'format 1' line");
  out.assign(std::move(read));
  return Result::success();
}

Result read_obstacles(const std::string& path, ObstacleMap& out) {
  std::string text;
  if (Result r = read_file(path, text); !r) return r;
  return parse_obstacles(text, path, out);
}

}  // namespace handeye
