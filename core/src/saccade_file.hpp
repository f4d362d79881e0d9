// The learned saccade map's file in the state directory (`<eye>.saccades`):
// text, one `key values...` per line, numbers to 17 digits so that a map
// read back is the map written. Written atomically (files.hpp), so a crash
// leaves the old map or the new one.
//
//   format 1
//   image WIDTH HEIGHT
//   learned_at PAN0 TILT0 DEPTH      rad rad m
//   views N
//   rms_px R
//   mount_rotation RX RY RZ          rad, left optical frame
//   inner J PAN TILT                 J = 1..12, each once
//   outer J PAN TILT
//
// Thread contract: any non-RT thread.
#pragma once

#include <string>

#include "handeye/result.hpp"
#include "handeye/saccades.hpp"

namespace handeye {

std::string format_saccade_map(const SaccadeMap& map);

/// Parses `text` (from `path`, for messages). An error names the file and
/// line and what is wrong there, or the key that is missing; `out` is then
/// unchanged.
Result parse_saccade_map(const std::string& text, const std::string& path, SaccadeMap& out);

/// Reads and parses the file.
Result read_saccade_map(const std::string& path, SaccadeMap& out);

}  // namespace handeye
