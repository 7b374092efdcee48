#include "powdem/io/xyzr.hpp"

#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "number_text.hpp"
#include "powdem/io/text_file.hpp"

namespace powdem::io {

void write_xyzr(const std::string& path, const std::vector<Eigen::Vector3d>& x, const std::vector<double>& r,
                const std::string& comment) {
  if (x.size() != r.size()) {
    throw std::runtime_error(path + ": " + std::to_string(x.size()) + " positions but " + std::to_string(r.size()) +
                             " radii");
  }
  std::string out;
  out.reserve(x.size() * 80 + comment.size() + 64);
  std::istringstream lines(comment);
  for (std::string line; std::getline(lines, line);) out += "# " + line + "\n";
  out += "# x y z r (m)\n";
  for (std::size_t i = 0; i < x.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      detail::append_double(out, x[i][k]);
      out += ' ';
    }
    detail::append_double(out, r[i]);
    out += '\n';
  }
  write_text_file(path, out);
}

XyzrData read_xyzr(const std::string& path) {
  // Bounded: a regular file, its size and line length limited (read_input_file).
  std::istringstream f(read_input_file(path));
  XyzrData d;
  std::string line;
  std::vector<std::string_view> tok;
  std::size_t lineno = 0;
  while (std::getline(f, line)) {
    ++lineno;
    detail::split_blank(line, tok);
    if (tok.empty() || tok.front().front() == '#') continue;
    if (tok.size() != 4) {
      detail::parse_error(path, lineno, "expected 4 numbers 'x y z r', found " + std::to_string(tok.size()) + " fields");
    }
    Eigen::Vector3d p;
    for (int k = 0; k < 3; ++k) p[k] = detail::parse_double(tok[static_cast<std::size_t>(k)], path, lineno);
    const double r = detail::parse_double(tok[3], path, lineno);
    if (!p.allFinite()) detail::parse_error(path, lineno, "non-finite coordinate");
    if (!(r > 0.0) || !std::isfinite(r)) detail::parse_error(path, lineno, "radius must be positive and finite");
    d.x.push_back(p);
    d.r.push_back(r);
  }
  if (f.bad()) throw std::runtime_error(path + ": read error");
  return d;
}

}  // namespace powdem::io
