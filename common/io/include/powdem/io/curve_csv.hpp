#pragma once
// Curve tables (stress-strain and the like) as CSV: one header row of column names, then one
// row per point, comma separated, numbers with 17 significant digits (docs/FORMATS.md).
#include <cstddef>
#include <string>
#include <vector>

namespace powdem::io {

// Column-major: names[k] labels columns[k]; every column has the same length.
struct CurveTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;

  std::size_t rows() const { return columns.empty() ? 0 : columns.front().size(); }
  // Index of a column, or throws std::out_of_range naming the column.
  std::size_t index_of(const std::string& name) const;
  bool has(const std::string& name) const;
  const std::vector<double>& column(const std::string& name) const { return columns[index_of(name)]; }
  void add_column(std::string name, std::vector<double> values);
};

// The CSV text; throws std::runtime_error if columns differ in length or a name contains a
// comma, quote or newline.
std::string format_curve_csv(const CurveTable& table);
// Parses CSV text; `source` names it in errors ("file:line: ...").
CurveTable parse_curve_csv(const std::string& text, const std::string& source);

void write_curve_csv(const std::string& path, const CurveTable& table);
CurveTable read_curve_csv(const std::string& path);

}  // namespace powdem::io
