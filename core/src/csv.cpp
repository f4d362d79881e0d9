#include "csv.hpp"

#include <charconv>
#include <fstream>
#include <sstream>

namespace handeye {

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < columns.size(); ++i) {
    if (columns[i] == name) return static_cast<int>(i);
  }
  return -1;
}

Expected<CsvTable> read_csv(const std::string& path) {
  std::ifstream in(path);
  if (!in) return Error{path + ": cannot be read"};
  CsvTable t;
  std::string line;
  if (!std::getline(in, line)) return Error{path + ":1: empty file, expected a header line"};
  {
    std::stringstream ss(line);
    std::string cell;
    while (std::getline(ss, cell, ',')) t.columns.push_back(cell);
  }
  std::size_t number = 1;
  while (std::getline(in, line)) {
    ++number;
    if (line.empty()) continue;
    std::vector<double> row;
    row.reserve(t.columns.size());
    std::size_t start = 0;
    while (start <= line.size()) {
      std::size_t end = line.find(',', start);
      if (end == std::string::npos) end = line.size();
      double v = 0;
      const char* b = line.data() + start;
      const char* e = line.data() + end;
      auto [p, ec] = std::from_chars(b, e, v);
      if (ec != std::errc() || p != e) {
        return Error{path + ":" + std::to_string(number) + ": column " +
                     std::to_string(row.size() + 1) + ": '" + std::string(b, e) +
                     "' is not a number"};
      }
      row.push_back(v);
      start = end + 1;
    }
    if (row.size() != t.columns.size()) {
      return Error{path + ":" + std::to_string(number) + ": " + std::to_string(row.size()) +
                   " values, the header has " + std::to_string(t.columns.size())};
    }
    t.rows.push_back(std::move(row));
  }
  return t;
}

}  // namespace handeye
