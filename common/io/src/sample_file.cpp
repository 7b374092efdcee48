#include "powdem/io/sample_file.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>
#include <unordered_set>

#include "number_text.hpp"
#include "powdem/io/text_file.hpp"

namespace powdem::io {

namespace {
constexpr std::array<std::string_view, 8> reserved{"format", "version", "units", "particles",
                                                   "bonds", "columns", "bond_columns", "end"};
constexpr std::string_view particle_columns = "id x y z r";
constexpr std::string_view bond_columns = "i j a_b d0";

bool valid_key(const std::string& k) {
  return !k.empty() && std::all_of(k.begin(), k.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '.' ||
           c == '-';
  });
}

void check_sample(const std::string& path, const SampleFile& s) {
  const std::size_t n = s.id.size();
  if (s.x.size() != n || s.r.size() != n) {
    throw std::runtime_error(path + ": sample has " + std::to_string(n) + " ids, " + std::to_string(s.x.size()) +
                             " positions and " + std::to_string(s.r.size()) + " radii");
  }
  std::unordered_set<std::uint64_t> ids(s.id.begin(), s.id.end());
  if (ids.size() != n) throw std::runtime_error(path + ": duplicate particle ids");
  for (const auto& b : s.bonds) {
    if (!ids.count(b.i) || !ids.count(b.j)) {
      throw std::runtime_error(path + ": bond " + std::to_string(b.i) + "-" + std::to_string(b.j) +
                               " names an unknown particle id");
    }
  }
}
}  // namespace

std::optional<std::string> SampleFile::meta_value(const std::string& key) const {
  for (const auto& [k, v] : meta) {
    if (k == key) return v;
  }
  return std::nullopt;
}

void save_sample(const std::string& path, const SampleFile& s) {
  check_sample(path, s);
  std::string out;
  out.reserve(s.id.size() * 96 + s.bonds.size() * 64 + 512);
  out += "# powdem sample file, see docs/FORMATS.md\n";
  out += "format=powdem-sample\nversion=" + std::to_string(sample_format_version) + "\n";
  out += "units=SI (m)\n";
  out += "particles=" + std::to_string(s.id.size()) + "\n";
  out += "bonds=" + std::to_string(s.bonds.size()) + "\n";
  out += "columns=" + std::string(particle_columns) + "\n";
  out += "bond_columns=" + std::string(bond_columns) + "\n";
  for (const auto& [k, v] : s.meta) {
    if (!valid_key(k) || std::find(reserved.begin(), reserved.end(), k) != reserved.end()) {
      throw std::runtime_error(path + ": metadata key '" + k + "' is reserved or not [A-Za-z0-9_.-]+");
    }
    if (v.find_first_of("\r\n") != std::string::npos) {
      throw std::runtime_error(path + ": metadata value of '" + k + "' spans several lines");
    }
    out += k + "=" + v + "\n";
  }
  out += "particles:\n";
  for (std::size_t i = 0; i < s.id.size(); ++i) {
    out += std::to_string(s.id[i]);
    for (int k = 0; k < 3; ++k) {
      out += ' ';
      detail::append_double(out, s.x[i][k]);
    }
    out += ' ';
    detail::append_double(out, s.r[i]);
    out += '\n';
  }
  out += "bonds:\n";
  for (const auto& b : s.bonds) {
    out += std::to_string(b.i) + ' ' + std::to_string(b.j) + ' ';
    detail::append_double(out, b.a_b);
    out += ' ';
    detail::append_double(out, b.d0);
    out += '\n';
  }
  out += "end\n";
  write_text_file(path, out);
}

SampleFile load_sample(const std::string& path) {
  // Bounded: a regular file, its size and line length limited (read_input_file).
  std::istringstream f(read_input_file(path));
  SampleFile s;
  std::string line;
  std::size_t lineno = 0;
  std::vector<std::string_view> tok;
  enum class Part { header, particles, bonds, done } part = Part::header;
  std::optional<std::uint64_t> n_particles, n_bonds;
  bool format_seen = false, version_seen = false;
  auto fail = [&](const std::string& what) { detail::parse_error(path, lineno, what); };

  while (std::getline(f, line)) {
    ++lineno;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    if (part == Part::done) fail("content after 'end'");
    if (part == Part::header) {
      if (line == "particles:") {
        if (!format_seen) fail("missing 'format=powdem-sample' before the particle table");
        if (!version_seen) fail("missing 'version=' before the particle table");
        if (!n_particles || !n_bonds) fail("missing 'particles=' or 'bonds=' count before the particle table");
        part = Part::particles;
        // The header's count is only a hint: a line holds a particle, so no more than lines.
        s.id.reserve(std::min<std::uint64_t>(*n_particles, 1u << 20));
        continue;
      }
      const auto eq = line.find('=');
      if (eq == std::string::npos) fail("expected key=value in the header, found '" + line + "'");
      const std::string key = line.substr(0, eq), value = line.substr(eq + 1);
      if (key == "format") {
        if (value != "powdem-sample") fail("format is '" + value + "', expected 'powdem-sample'");
        format_seen = true;
      } else if (key == "version") {
        if (detail::parse_uint(value, path, lineno) != static_cast<std::uint64_t>(sample_format_version)) {
          fail("unsupported version " + value + " (this build reads version " +
               std::to_string(sample_format_version) + ")");
        }
        version_seen = true;
      } else if (key == "units") {
        if (value != "SI (m)") fail("units are '" + value + "', expected 'SI (m)'");
      } else if (key == "particles") {
        n_particles = detail::parse_uint(value, path, lineno);
      } else if (key == "bonds") {
        n_bonds = detail::parse_uint(value, path, lineno);
      } else if (key == "columns") {
        if (value != particle_columns) fail("particle columns are '" + value + "', expected '" + std::string(particle_columns) + "'");
      } else if (key == "bond_columns") {
        if (value != bond_columns) fail("bond columns are '" + value + "', expected '" + std::string(bond_columns) + "'");
      } else {
        if (!valid_key(key)) fail("bad metadata key '" + key + "'");
        s.meta.emplace_back(key, value);
      }
      continue;
    }
    if (part == Part::particles) {
      if (line == "bonds:") {
        if (s.id.size() != *n_particles) {
          fail("particle table has " + std::to_string(s.id.size()) + " rows, header says " + std::to_string(*n_particles));
        }
        part = Part::bonds;
        continue;
      }
      detail::split_blank(line, tok);
      if (tok.size() != 5) fail("particle row needs 5 fields 'id x y z r', found " + std::to_string(tok.size()));
      s.id.push_back(detail::parse_uint(tok[0], path, lineno));
      s.x.emplace_back(detail::parse_double(tok[1], path, lineno), detail::parse_double(tok[2], path, lineno),
                       detail::parse_double(tok[3], path, lineno));
      s.r.push_back(detail::parse_double(tok[4], path, lineno));
      if (!(s.r.back() > 0.0)) fail("radius must be positive");
      continue;
    }
    // bonds
    if (line == "end") {
      if (s.bonds.size() != *n_bonds) {
        fail("bond table has " + std::to_string(s.bonds.size()) + " rows, header says " + std::to_string(*n_bonds));
      }
      part = Part::done;
      continue;
    }
    detail::split_blank(line, tok);
    if (tok.size() != 4) fail("bond row needs 4 fields 'i j a_b d0', found " + std::to_string(tok.size()));
    s.bonds.push_back(SampleBond{detail::parse_uint(tok[0], path, lineno), detail::parse_uint(tok[1], path, lineno),
                                 detail::parse_double(tok[2], path, lineno), detail::parse_double(tok[3], path, lineno)});
  }
  if (f.bad()) throw std::runtime_error(path + ": read error");
  if (part != Part::done) {
    throw std::runtime_error(path + ":" + std::to_string(lineno) + ": truncated file (no 'end' line)");
  }
  check_sample(path, s);
  return s;
}

}  // namespace powdem::io
