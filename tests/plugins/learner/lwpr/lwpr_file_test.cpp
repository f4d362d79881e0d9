// The LWPR model file: exact round trip; truncated, corrupted, foreign and
// newer files refused by name; a failed save leaves the old file whole.
#include "lwpr_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <random>

#include "cross_data.hpp"
#include "support/test_paths.hpp"

namespace handeye::lwpr {
namespace {

Model trained(int samples = 3000) {
  Parameters p = cross::a1(2);
  p.diag_only = false;
  Model m(p);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < samples; ++i) {
    const double x[2] = {u(rng), u(rng)};
    const double y[2] = {std::sin(3 * x[0]) * x[1], std::exp(-4 * x[0] * x[0])};
    m.update(x, y, nullptr);
  }
  return m;
}

TEST(LwprFile, RoundTripIsExactAndTrainingContinuesIdentically) {
  Model a = trained();
  std::string error;
  auto b = deserialize(serialize(a), "mem", error);
  ASSERT_NE(b, nullptr) << error;
  EXPECT_EQ(b->samples(), a.samples());
  ASSERT_EQ(b->receptive_fields(0), a.receptive_fields(0));
  ASSERT_EQ(b->receptive_fields(1), a.receptive_fields(1));
  EXPECT_EQ(serialize(*b), serialize(a)) << "bit for bit";
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int i = 0; i < 500; ++i) {
    const double x[2] = {u(rng), u(rng)};
    const double y[2] = {x[0] * x[1], x[0] - x[1]};
    double ya[2], yb[2], ca[2], cb[2];
    a.update(x, y, ya);
    b->update(x, y, yb);
    ASSERT_EQ(std::memcmp(ya, yb, sizeof ya), 0);
    a.predict(x, ya, ca);
    b->predict(x, yb, cb);
    ASSERT_EQ(std::memcmp(ya, yb, sizeof ya), 0);
    ASSERT_EQ(std::memcmp(ca, cb, sizeof ca), 0);
  }
}

TEST(LwprFile, SaveAndLoadThroughTheFileSystem) {
  const std::string dir = test::temp_dir("lwpr-file");
  Model a = trained(500);
  ASSERT_EQ(save(a, dir + "/m.lwpr"), "");
  std::string error;
  auto b = load(dir + "/m.lwpr", error);
  ASSERT_NE(b, nullptr) << error;
  EXPECT_EQ(serialize(*b), serialize(a));
  struct stat st {};
  EXPECT_NE(::stat((dir + "/m.lwpr.tmp." + std::to_string(getpid())).c_str(), &st), 0)
      << "no temporary file is left behind";
  EXPECT_EQ(load(dir + "/none.lwpr", error), nullptr);
  EXPECT_EQ(error, dir + "/none.lwpr: cannot be read");
}

TEST(LwprFile, EveryTruncationIsRefused) {
  const std::string bytes = serialize(trained(500));
  std::string error;
  for (std::size_t len = 0; len < bytes.size(); len += 1 + len / 7) {
    EXPECT_EQ(deserialize(bytes.substr(0, len), "m.lwpr", error), nullptr) << "length " << len;
    EXPECT_EQ(error.rfind("m.lwpr: ", 0), 0u) << error;
  }
  deserialize(bytes.substr(0, bytes.size() - 10), "m.lwpr", error);
  EXPECT_NE(error.find("truncated"), std::string::npos) << error;
}

TEST(LwprFile, CorruptionAnywhereIsRefused) {
  const std::string bytes = serialize(trained(500));
  std::string error;
  std::mt19937 rng(3);
  for (int k = 0; k < 200; ++k) {
    std::string bad = bytes;
    const std::size_t at = 20 + rng() % (bytes.size() - 24);
    bad[at] = static_cast<char>(bad[at] ^ (1 << (rng() % 8)));
    EXPECT_EQ(deserialize(bad, "m.lwpr", error), nullptr) << "flipped a bit at " << at;
    EXPECT_EQ(error, "m.lwpr: checksum mismatch: the file is corrupted");
  }
}

TEST(LwprFile, ForeignAndNewerFilesAreRefused) {
  std::string bytes = serialize(trained(200));
  std::string error;
  EXPECT_EQ(deserialize("<LWPR nIn=\"2\">", "x.xml", error), nullptr);
  EXPECT_EQ(error, "x.xml: not a handeye LWPR model (no HEYELWPR header)");
  bytes[8] = 3;  // version 3
  EXPECT_EQ(deserialize(bytes, "m.lwpr", error), nullptr);
  EXPECT_EQ(error, "m.lwpr: format version 3, this build reads version 2");
}

TEST(LwprFile, FailedSaveLeavesTheOldFileWhole) {
  const std::string dir = test::temp_dir("lwpr-keep");
  Model a = trained(300);
  ASSERT_EQ(save(a, dir + "/m.lwpr"), "");
  const std::string before = test::read_file(dir + "/m.lwpr");
  // The temporary file cannot be created: a directory stands in its way.
  ASSERT_EQ(::mkdir((dir + "/m.lwpr.tmp." + std::to_string(getpid())).c_str(), 0755), 0);
  Model b = trained(600);
  const std::string why = save(b, dir + "/m.lwpr");
  EXPECT_NE(why.find(dir + "/m.lwpr: cannot create"), std::string::npos) << why;
  EXPECT_EQ(test::read_file(dir + "/m.lwpr"), before);
}

}  // namespace
}  // namespace handeye::lwpr
