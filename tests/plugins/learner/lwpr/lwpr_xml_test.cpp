// Import of the reference library's XML model files.
#include "lwpr_xml.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "cross_data.hpp"
#include "csv.hpp"
#include "handeye/files.hpp"
#include "lwpr_model.hpp"
#include "support/test_paths.hpp"

namespace handeye::lwpr {
namespace {

const std::string kData = test::source_dir() + "/tests/data/lwpr/";

TEST(LwprXml, ImportedReferenceModelPredictsLikeTheReference) {
  std::string error;
  auto m = load_reference_xml(kData + "cross_A1_model.xml", error);
  ASSERT_NE(m, nullptr) << error;
  EXPECT_EQ(m->parameters().n_in, 2);
  EXPECT_TRUE(m->parameters().diag_only);
  EXPECT_DOUBLE_EQ(m->parameters().w_gen, 0.2);
  EXPECT_EQ(m->receptive_fields(0), 46u);
  EXPECT_EQ(m->samples(), 10000u);
  auto grid = read_csv(kData + "cross_A1_grid_pred.csv");
  ASSERT_TRUE(grid.ok()) << grid.error();
  double worst = 0;
  for (const auto& g : grid.value().rows) {
    const double x[2] = {g[1], g[2]};
    double y = 0;
    m->predict(x, &y, nullptr);
    worst = std::max(worst, std::fabs(y - g[4]));
  }
  // Every stored value is rounded to 6 decimals; predictions follow to a few
  // units of the sixth.
  EXPECT_LT(worst, 5e-6) << "max abs difference on the 41 x 41 grid";
  RecordProperty("max_abs_difference", std::to_string(worst));
}

TEST(LwprXml, BrokenFilesAreRefusedWithTheLine) {
  std::string error;
  EXPECT_EQ(
      parse_reference_xml("<LWPR nIn='2' nOut='1'>\n<scalar name='w_gen'> 0.2 </vector>\n</LWPR>",
                          "m.xml", error),
      nullptr);
  EXPECT_EQ(error, "m.xml:2: </vector> closes <scalar>");
  EXPECT_EQ(parse_reference_xml("<model/>", "m.xml", error), nullptr);
  EXPECT_EQ(error, "m.xml:1: not an LWPR model (root <model>)");
  EXPECT_EQ(parse_reference_xml("<LWPR nIn='2' nOut='1'>\n</LWPR>", "m.xml", error), nullptr);
  EXPECT_EQ(error, "m.xml:1: <LWPR> has no 'diag_only'");
  EXPECT_EQ(load_reference_xml(kData + "none.xml", error), nullptr);
  EXPECT_EQ(error, kData + "none.xml: cannot be read");
}

}  // namespace
}  // namespace handeye::lwpr

namespace handeye::lwpr {
namespace {

// The A1 replay, written in the reference's XML format, is the reference's
// own file but for the model-level input statistics (which learning never
// uses and this LWPR does not keep: written as 0).
TEST(LwprXml, ExportOfTheA1ReplayIsTheReferenceFile) {
  const auto train = cross::rows("cross_train.csv");
  const auto order = cross::rows("cross_order.csv");
  ASSERT_EQ(order.size(), 10000u);
  Model m(cross::a1());
  cross::replay(m, train, order);
  const std::string ours = to_reference_xml(m, "cross2d");
  std::string theirs;
  ASSERT_TRUE(read_file(kData + "cross_A1_model.xml", theirs).ok());
  auto lines = [](const std::string& s) {
    std::vector<std::string> out;
    std::size_t begin = 0;
    while (begin < s.size()) {
      const std::size_t end = s.find('\n', begin);
      out.push_back(s.substr(begin, end - begin));
      begin = end == std::string::npos ? s.size() : end + 1;
    }
    return out;
  };
  const auto a = lines(ours), b = lines(theirs);
  ASSERT_EQ(a.size(), b.size());
  int differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const bool model_stats = i >= 3 && i <= 10;  // top-level mean_x and var_x values
    if (a[i] != b[i] && !model_stats) {
      ++differ;
      ADD_FAILURE() << "line " << i + 1 << ":\n  ours:   " << a[i] << "\n  theirs: " << b[i];
    }
  }
  EXPECT_EQ(differ, 0);
  // And it reads back: the same receptive fields, predictions to the six
  // decimals the format keeps.
  std::string error;
  auto back = parse_reference_xml(ours, "ours.xml", error);
  ASSERT_NE(back, nullptr) << error;
  EXPECT_EQ(back->receptive_fields(0), 46u);
  double worst = 0;
  for (int i = 0; i <= 40; ++i) {
    const double x[2] = {-1 + 0.05 * i, 0.3};
    double y0 = 0, y1 = 0;
    m.predict(x, &y0, nullptr);
    back->predict(x, &y1, nullptr);
    worst = std::max(worst, std::fabs(y0 - y1));
  }
  EXPECT_LT(worst, 5e-6);
  EXPECT_EQ(to_reference_xml(*back, "cross2d"), ours)
      << "the format is a fixed point of read and write";
}

}  // namespace
}  // namespace handeye::lwpr
