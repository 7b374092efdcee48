#include "powdem/io/vtk.hpp"

#include <algorithm>
#include <cstdint>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string_view>

#include "number_text.hpp"
#include "powdem/io/text_file.hpp"

namespace powdem::io {

namespace {
std::string xml_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&apos;"; break;
      default: o += c;
    }
  }
  return o;
}
std::string xml_unescape(std::string_view s) {
  std::string o;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '&') { o += s[i]; continue; }
    const auto e = s.find(';', i);
    const auto ent = s.substr(i, e == std::string_view::npos ? 1 : e - i + 1);
    if (ent == "&amp;") o += '&';
    else if (ent == "&lt;") o += '<';
    else if (ent == "&gt;") o += '>';
    else if (ent == "&quot;") o += '"';
    else if (ent == "&apos;") o += '\'';
    else { o += '&'; continue; }
    i = e;
  }
  return o;
}

void write_array(std::string& out, const std::vector<double>& v, const std::string& name) {
  out += "        <DataArray type=\"Float64\" Name=\"" + xml_escape(name) + "\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < v.size(); ++i) {
    out += (i % 6 == 0) ? "          " : " ";
    detail::append_double(out, v[i]);
    if (i % 6 == 5 || i + 1 == v.size()) out += '\n';
  }
  out += "        </DataArray>\n";
}

void write_ints(std::string& out, const char* name, std::size_t count, auto&& value_at) {
  out += std::string("        <DataArray type=\"Int64\" Name=\"") + name + "\" format=\"ascii\">\n";
  for (std::size_t i = 0; i < count; ++i) {
    out += (i % 12 == 0) ? "          " : " ";
    out += std::to_string(value_at(i));
    if (i % 12 == 11 || i + 1 == count) out += '\n';
  }
  out += "        </DataArray>\n";
}
}  // namespace

void write_vtp(const std::string& path, const std::vector<Eigen::Vector3d>& x, const std::vector<double>& r,
               const std::vector<PointField>& fields, const std::vector<IndexPair>& lines) {
  const std::size_t n = x.size();
  if (r.size() != n) throw std::runtime_error(path + ": " + std::to_string(n) + " points but " + std::to_string(r.size()) + " radii");
  for (const auto& [name, v] : fields) {
    if (name.empty() || name == "radius") throw std::runtime_error(path + ": point field name '" + name + "' is empty or reserved");
    if (v.size() != n) {
      throw std::runtime_error(path + ": point field '" + name + "' has " + std::to_string(v.size()) + " values for " +
                               std::to_string(n) + " points");
    }
  }
  for (const auto& [a, b] : lines) {
    if (a >= n || b >= n) throw std::runtime_error(path + ": line " + std::to_string(a) + "-" + std::to_string(b) + " names a point out of range");
  }
  std::string out;
  out.reserve(n * (80 + 24 * fields.size()) + lines.size() * 24 + 1024);
  out += "<?xml version=\"1.0\"?>\n";
  out += "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n";
  out += "  <PolyData>\n";
  out += "    <Piece NumberOfPoints=\"" + std::to_string(n) + "\" NumberOfVerts=\"" + std::to_string(n) +
         "\" NumberOfLines=\"" + std::to_string(lines.size()) + "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  out += "      <PointData Scalars=\"radius\">\n";
  write_array(out, r, "radius");
  for (const auto& [name, v] : fields) write_array(out, v, name);
  out += "      </PointData>\n";
  out += "      <Points>\n";
  out += "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">\n";
  for (const auto& p : x) {
    out += "          ";
    for (int k = 0; k < 3; ++k) {
      if (k) out += ' ';
      detail::append_double(out, p[k]);
    }
    out += '\n';
  }
  out += "        </DataArray>\n      </Points>\n";
  out += "      <Verts>\n";
  write_ints(out, "connectivity", n, [](std::size_t i) { return i; });
  write_ints(out, "offsets", n, [](std::size_t i) { return i + 1; });
  out += "      </Verts>\n      <Lines>\n";
  write_ints(out, "connectivity", 2 * lines.size(),
             [&](std::size_t i) { return i % 2 ? lines[i / 2].second : lines[i / 2].first; });
  write_ints(out, "offsets", lines.size(), [](std::size_t i) { return 2 * (i + 1); });
  out += "      </Lines>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
  write_text_file(path, out);
}

const std::vector<double>* VtpData::field(const std::string& name) const {
  for (const auto& [k, v] : point_data) {
    if (k == name) return &v;
  }
  return nullptr;
}

namespace {
std::string attribute(std::string_view tag, std::string_view key) {
  std::string pat(1, ' ');
  pat.append(key).append("=\"");
  const auto b = tag.find(pat);
  if (b == std::string_view::npos) return {};
  const auto e = tag.find('"', b + pat.size());
  return xml_unescape(tag.substr(b + pat.size(), e - b - pat.size()));
}
std::size_t line_of(std::string_view text, std::size_t pos) {
  std::size_t n = 1;
  for (std::size_t i = 0; i < pos && i < text.size(); ++i) n += text[i] == '\n';
  return n;
}
}  // namespace

VtpData read_vtp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open for reading");
  std::ostringstream ss;
  ss << f.rdbuf();
  const std::string text = ss.str();
  VtpData d;
  const auto piece = text.find("<Piece ");
  if (text.find("<VTKFile type=\"PolyData\"") == std::string::npos || piece == std::string::npos) {
    throw std::runtime_error(path + ": not a VTK PolyData file");
  }
  const std::string_view piece_tag(text.data() + piece, text.find('>', piece) - piece);
  d.number_of_points = detail::parse_uint(attribute(piece_tag, "NumberOfPoints"), path, line_of(text, piece));
  d.number_of_lines = detail::parse_uint(attribute(piece_tag, "NumberOfLines"), path, line_of(text, piece));

  std::vector<std::string_view> tok;
  for (std::size_t pos = text.find("<DataArray", piece); pos != std::string::npos; pos = text.find("<DataArray", pos + 1)) {
    const auto tag_end = text.find('>', pos);
    const auto close = text.find("</DataArray>", tag_end);
    if (tag_end == std::string::npos || close == std::string::npos) {
      detail::parse_error(path, line_of(text, pos), "unterminated DataArray");
    }
    const std::string_view tag(text.data() + pos, tag_end - pos);
    if (attribute(tag, "format") != "ascii") detail::parse_error(path, line_of(text, pos), "only ascii arrays are read");
    const std::string name = attribute(tag, "Name");
    // the enclosing section is the last section tag opened before this array
    auto last = [&](const char* s) {
      const auto p = text.rfind(s, pos);
      return p == std::string::npos ? -1L : static_cast<long>(p);
    };
    const long pd = last("<PointData"), pts = last("<Points>"), verts = last("<Verts>"), ln = last("<Lines>");
    const long section = std::max({pd, pts, verts, ln});
    // newlines are not blanks for split_blank: turn them into spaces
    std::vector<double> values;
    const std::size_t line0 = line_of(text, tag_end);
    std::string body(text.data() + tag_end + 1, close - tag_end - 1);
    for (char& c : body) if (c == '\n') c = ' ';
    detail::split_blank(body, tok);
    values.reserve(tok.size());
    for (auto t : tok) values.push_back(detail::parse_double(t, path, line0));
    if (section == pd) {
      if (values.size() != d.number_of_points) detail::parse_error(path, line0, "array '" + name + "' has the wrong length");
      d.point_data.emplace_back(name, std::move(values));
    } else if (section == pts) {
      if (values.size() != 3 * d.number_of_points) detail::parse_error(path, line0, "Points has the wrong length");
      for (std::size_t i = 0; i < d.number_of_points; ++i) d.x.emplace_back(values[3 * i], values[3 * i + 1], values[3 * i + 2]);
    } else if (section == ln && name == "connectivity") {
      if (values.size() != 2 * d.number_of_lines) detail::parse_error(path, line0, "line connectivity has the wrong length");
      for (std::size_t i = 0; i < d.number_of_lines; ++i) {
        d.lines.emplace_back(static_cast<std::size_t>(values[2 * i]), static_cast<std::size_t>(values[2 * i + 1]));
      }
    }
  }
  if (d.x.size() != d.number_of_points) throw std::runtime_error(path + ": no Points array");
  return d;
}

}  // namespace powdem::io
