// The learned saccade map's file: what is written is read back to the bit,
// and each way a file can be wrong is an error naming the file, the line
// and what is wrong there, leaving the map it was to fill untouched.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "saccade_file.hpp"

namespace handeye {
namespace {

SaccadeMap example() {
  SaccadeMap m;
  m.width = 1024;
  m.height = 768;
  for (int j = 0; j < SaccadeMap::kCells; ++j) {
    m.inner_pan[j] = 0.1 * std::cos(j * M_PI / 6) + 1e-17 * j;
    m.inner_tilt[j] = -0.1 * std::sin(j * M_PI / 6) / 3.0;
    m.outer_pan[j] = 0.16 * std::cos(j * M_PI / 6) / 7.0;
    m.outer_tilt[j] = -0.16 * std::sin(j * M_PI / 6);
  }
  m.pan0 = 0.0123456789012345678;
  m.tilt0 = 0.77;
  m.depth = 0.4321;
  m.views = 27;
  m.rms_px = 1.25;
  m.mount_rotation[0] = 0.05;
  m.mount_rotation[1] = -0.07;
  m.mount_rotation[2] = 1.0 / 3.0;
  return m;
}

TEST(SaccadeFile, WhatIsWrittenIsReadBackExactly) {
  const SaccadeMap m = example();
  const std::string text = format_saccade_map(m);
  SaccadeMap back;
  ASSERT_TRUE(parse_saccade_map(text, "eye.saccades", back).ok());
  EXPECT_EQ(back.width, 1024);
  EXPECT_EQ(back.height, 768);
  EXPECT_EQ(back.views, 27);
  EXPECT_EQ(back.pan0, m.pan0);
  EXPECT_EQ(back.tilt0, m.tilt0);
  EXPECT_EQ(back.depth, m.depth);
  EXPECT_EQ(back.rms_px, m.rms_px);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(back.mount_rotation[i], m.mount_rotation[i]);
  for (int j = 0; j < SaccadeMap::kCells; ++j) {
    EXPECT_EQ(back.inner_pan[j], m.inner_pan[j]) << j;
    EXPECT_EQ(back.inner_tilt[j], m.inner_tilt[j]) << j;
    EXPECT_EQ(back.outer_pan[j], m.outer_pan[j]) << j;
    EXPECT_EQ(back.outer_tilt[j], m.outer_tilt[j]) << j;
  }
  EXPECT_TRUE(back.plausible());
}

// `line` (1-based) of the written file replaced by `with` (empty: removed).
std::string edited(int line, const std::string& with) {
  const std::string text = format_saccade_map(example());
  std::string out;
  int n = 0;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    ++n;
    const std::string l = text.substr(start, end - start);
    if (n != line) {
      out += l + "\n";
    } else if (!with.empty()) {
      out += with + "\n";
    }
    start = end + 1;
  }
  return out;
}

TEST(SaccadeFile, EachFaultNamesTheFileTheLineAndWhatIsWrong) {
  // The written file: two comment lines, format (3), image (4), learned_at
  // (5), views (6), rms_px (7), mount_rotation (8), inner 1..12 (9-20),
  // outer 1..12 (21-32).
  ASSERT_NE(edited(9, "x").find("x\n"), std::string::npos);
  const struct {
    std::string text, error;
  } cases[] = {
      {edited(3, "format 2"), "f.saccades:3: format 2 is not one this daemon reads (1)"},
      {edited(4, "image 1024"), "f.saccades:4: image needs 2 numbers, has 1"},
      {edited(4, "image 1024.5 768"), "f.saccades:4: image: the size must be whole pixels, 1..65536"},
      {edited(6, "views 27 28"), "f.saccades:6: views needs 1 numbers, has 2"},
      {edited(7, "rms_px nan"), "f.saccades:7: rms_px: 'nan' is not a finite number"},
      {edited(9, "inner 13 0 0"), "f.saccades:9: inner: cell 13 is not 1..12"},
      {edited(10, "inner 1 0 0"), "f.saccades:10: inner cell 1 appears twice"},
      {edited(21, "outer 1 2.0 0"), "f.saccades:21: outer cell 1: a saccade beyond 1.5 rad"},
      {edited(21, "outer 1 0.1"), "f.saccades:21: outer needs a cell (1..12) and its pan and tilt"},
      {edited(5, "saccades 1 2 3"), "f.saccades:5: unknown key 'saccades'"},
      {edited(5, ""), "f.saccades: no learned_at (the file ends at line 31)"},
      {edited(32, ""), "f.saccades: no outer cell 12 (the file ends at line 31)"},
      {edited(8, "views 3"), "f.saccades:8: views appears twice"},
      {"", "f.saccades: no format line (the file ends at line 0)"},
  };
  for (const auto& c : cases) {
    SaccadeMap m = example();
    m.views = 99;
    const Result r = parse_saccade_map(c.text, "f.saccades", m);
    EXPECT_FALSE(r.ok()) << c.error;
    EXPECT_EQ(r.message(), c.error);
    EXPECT_EQ(m.views, 99) << "left as it was";
  }
  SaccadeMap m;
  const Result missing = read_saccade_map("/nonexistent/eye.saccades", m);
  EXPECT_EQ(missing.message(), "/nonexistent/eye.saccades: cannot be read");
}

}  // namespace
}  // namespace handeye
