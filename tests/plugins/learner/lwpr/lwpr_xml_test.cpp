// Import of the reference library's XML model files.
#include "lwpr_xml.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "csv.hpp"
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
  EXPECT_EQ(parse_reference_xml("<LWPR nIn='2' nOut='1'>\n<scalar name='w_gen'> 0.2 </vector>\n</LWPR>",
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
