#include "csv.hpp"

#include <gtest/gtest.h>

#include "support/test_paths.hpp"

namespace handeye {
namespace {

TEST(Csv, ReadsNumbersUnderTheirHeader) {
  const std::string dir = test::temp_dir("csv");
  const std::string path = test::write_file(dir, "a.csv", "x1,x2,y\n0.5,-1e-3,2\n\n1,2,3\n");
  auto t = read_csv(path);
  ASSERT_TRUE(t.ok()) << t.error();
  EXPECT_EQ(t.value().columns, (std::vector<std::string>{"x1", "x2", "y"}));
  ASSERT_EQ(t.value().rows.size(), 2u);
  EXPECT_DOUBLE_EQ(t.value().rows[0][1], -1e-3);
  EXPECT_EQ(t.value().column("y"), 2);
  EXPECT_EQ(t.value().column("z"), -1);
}

TEST(Csv, ErrorsNameFileLineAndCell) {
  const std::string dir = test::temp_dir("csv-bad");
  auto bad = read_csv(test::write_file(dir, "b.csv", "a,b\n1,2\n3,x4\n"));
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.error(), dir + "/b.csv:3: column 2: 'x4' is not a number");
  auto wide = read_csv(test::write_file(dir, "c.csv", "a,b\n1,2,3\n"));
  ASSERT_FALSE(wide.ok());
  EXPECT_EQ(wide.error(), dir + "/c.csv:2: 3 values, the header has 2");
  auto none = read_csv(dir + "/none.csv");
  ASSERT_FALSE(none.ok());
  EXPECT_EQ(none.error(), dir + "/none.csv: cannot be read");
}

}  // namespace
}  // namespace handeye
