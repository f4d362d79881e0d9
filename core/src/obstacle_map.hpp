// The obstacle map: what the arm ran into that the eye did not see. Each
// contact (Stop-to-Fixate's obstacle event: a touch's point, the hand where
// the reverse network puts it, or a stalled link's segment) joins the
// estimate it falls within, or starts a new one. An estimate is convex, a capsule: the
// segment a-b swept by `radius` (a sphere while a == b). Its segment spans
// its contacts (a new one replaces an end when that makes it longer: the
// farthest pair of the two ends and the new point); its radius is margin_m, plus
// growth_m for each further contact, up to max_radius_m: the more often the
// arm meets it, the wider the berth.
//
// Kept in the state directory (`obstacles`, text, numbers to 17 digits),
// written atomically (files.hpp), so that a crash leaves the old map or the
// new one:
//
//   format 1
//   estimate KIND CONTACTS AX AY AZ BX BY BZ RADIUS FIRST_NS LAST_NS
//
// KIND is touch or stall (the first contact's); metres, root frame.
//
// Thread contract: a plain value; its owner serialises access (DdsBridge:
// a mutex). Never the RT thread.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "handeye/result.hpp"

namespace handeye {

struct ObstacleOptions {
  double margin_m = 0.03;      ///< a first contact's radius
  double growth_m = 0.01;      ///< added for each further contact
  double max_radius_m = 0.10;  ///< no more
  double join_m = 0.03;        ///< a contact this close to an estimate's surface joins it
  std::size_t max_estimates = 32;  ///< the oldest goes beyond (the IDL's bound)
};

struct ObstacleEstimate {
  std::string kind;  ///< touch or stall: its first contact's
  std::uint32_t contacts = 0;
  std::array<double, 3> a{}, b{};
  double radius = 0;
  std::int64_t first_ns = 0, last_ns = 0;  ///< executive clock
};

class ObstacleMap {
 public:
  explicit ObstacleMap(ObstacleOptions options = {}) : options_(options) {}

  /// Adds a contact at `point` (root frame, m). Returns the index of the
  /// estimate it joined or started. A non-finite point is refused (-1).
  int add(const std::array<double, 3>& point, std::int64_t stamp_ns, std::string_view kind);
  /// Adds a contact along the segment a-b (a stalled link's): it joins the
  /// estimate one of its ends or its middle falls within (whose segment
  /// becomes the farthest pair of the four ends), or starts one. -1 for a
  /// non-finite end.
  int add_segment(const std::array<double, 3>& a, const std::array<double, 3>& b, std::int64_t stamp_ns,
                  std::string_view kind);
  void clear();
  const std::vector<ObstacleEstimate>& estimates() const noexcept { return estimates_; }
  /// Changes with every add and clear (and load).
  std::uint64_t revision() const noexcept { return revision_; }
  const ObstacleOptions& options() const noexcept { return options_; }
  /// Replaces the estimates (a map read from its file).
  void assign(std::vector<ObstacleEstimate> estimates);

 private:
  ObstacleOptions options_;
  std::vector<ObstacleEstimate> estimates_;
  std::uint64_t revision_ = 0;
};

/// The distance from `p` to the segment a-b.
double distance_to_segment(const std::array<double, 3>& p, const std::array<double, 3>& a,
                           const std::array<double, 3>& b) noexcept;

std::string format_obstacles(const ObstacleMap& map);

/// Parses `text` (from `path`, for messages) into `out`'s estimates. An
/// error names the file and line and what is wrong there; `out` is then
/// unchanged.
Result parse_obstacles(const std::string& text, const std::string& path, ObstacleMap& out);

/// Reads and parses the file.
Result read_obstacles(const std::string& path, ObstacleMap& out);

}  // namespace handeye
