// Numeric CSV files (training data, recorded samples, reference outputs):
// a header line, then rows of numbers separated by commas.
//
// Thread contract: any non-RT thread.
#pragma once

#include <string>
#include <vector>

#include "expected.hpp"

namespace handeye {

struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> rows;
  /// Index of a column by name, or -1.
  int column(const std::string& name) const;
};

/// Reads `path`; an error names the file, line and cell that is not a number
/// or a row of the wrong width.
Expected<CsvTable> read_csv(const std::string& path);

}  // namespace handeye
