#include "powdem/io/curve_csv.hpp"

#include <algorithm>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "number_text.hpp"
#include "powdem/io/text_file.hpp"

namespace powdem::io {

std::size_t CurveTable::index_of(const std::string& name) const {
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end()) throw std::out_of_range("curve table has no column '" + name + "'");
  return static_cast<std::size_t>(it - names.begin());
}

bool CurveTable::has(const std::string& name) const {
  return std::find(names.begin(), names.end(), name) != names.end();
}

void CurveTable::add_column(std::string name, std::vector<double> values) {
  names.push_back(std::move(name));
  columns.push_back(std::move(values));
}

std::string format_curve_csv(const CurveTable& t) {
  if (t.names.size() != t.columns.size()) throw std::runtime_error("curve table: names and columns differ in number");
  if (t.names.empty()) throw std::runtime_error("curve table: no columns");
  for (std::size_t k = 0; k < t.names.size(); ++k) {
    if (t.names[k].empty() || t.names[k].find_first_of(",\"\r\n") != std::string::npos) {
      throw std::runtime_error("curve table: column name '" + t.names[k] + "' is empty or has a comma, quote or newline");
    }
    if (t.columns[k].size() != t.rows()) {
      throw std::runtime_error("curve table: column '" + t.names[k] + "' has " + std::to_string(t.columns[k].size()) +
                               " rows, expected " + std::to_string(t.rows()));
    }
  }
  std::string out;
  out.reserve(t.rows() * t.names.size() * 24 + 64);
  for (std::size_t k = 0; k < t.names.size(); ++k) out += (k ? "," : "") + t.names[k];
  out += '\n';
  for (std::size_t i = 0; i < t.rows(); ++i) {
    for (std::size_t k = 0; k < t.columns.size(); ++k) {
      if (k) out += ',';
      detail::append_double(out, t.columns[k][i]);
    }
    out += '\n';
  }
  return out;
}

namespace {
std::vector<std::string_view> split_commas(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t b = 0;
  for (;;) {
    const std::size_t e = s.find(',', b);
    std::string_view f = s.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b);
    while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\t' || f.back() == '\r')) f.remove_suffix(1);
    out.push_back(f);
    if (e == std::string_view::npos) break;
    b = e + 1;
  }
  return out;
}
}  // namespace

CurveTable parse_curve_csv(const std::string& text, const std::string& source) {
  CurveTable t;
  std::istringstream in(text);
  std::string line;
  std::size_t lineno = 0;
  bool header = false;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto fields = split_commas(line);
    if (!header) {
      for (auto f : fields) {
        if (f.empty()) detail::parse_error(source, lineno, "empty column name in the header");
        t.names.emplace_back(f);
      }
      t.columns.assign(t.names.size(), {});
      header = true;
      continue;
    }
    if (fields.size() != t.names.size()) {
      detail::parse_error(source, lineno, "row has " + std::to_string(fields.size()) + " fields, header has " +
                                              std::to_string(t.names.size()));
    }
    for (std::size_t k = 0; k < fields.size(); ++k) t.columns[k].push_back(detail::parse_double(fields[k], source, lineno));
  }
  if (!header) throw std::runtime_error(source + ": no header row");
  return t;
}

void write_curve_csv(const std::string& path, const CurveTable& table) {
  std::string text;
  try {
    text = format_curve_csv(table);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  write_text_file(path, text);
}

CurveTable read_curve_csv(const std::string& path) {
  return parse_curve_csv(read_text_file(path), path);
}

}  // namespace powdem::io
