#include "powdem/io/section_cut.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

namespace powdem::io {

SectionCut section_cut(const std::vector<Eigen::Vector3d>& x, const std::vector<double>& r,
                       const std::vector<double>& values, Axis normal, double offset) {
  const std::size_t n = x.size();
  if (r.size() != n || values.size() != n)
    throw std::invalid_argument("section_cut: " + std::to_string(n) + " positions, " + std::to_string(r.size()) +
                                " radii, " + std::to_string(values.size()) + " values");
  SectionCut c;
  c.normal = normal;
  const int a = static_cast<int>(normal);
  c.axis_u = (a + 1) % 3;
  c.axis_v = (a + 2) % 3;
  for (const auto& p : x) c.centroid += p;
  if (n) c.centroid /= static_cast<double>(n);
  c.plane = c.centroid[a] + offset;
  for (std::size_t i = 0; i < n; ++i) {
    const double d = x[i][a] - c.plane;
    if (std::abs(d) >= r[i]) continue;
    c.disks.push_back({x[i][c.axis_u] - c.centroid[c.axis_u], x[i][c.axis_v] - c.centroid[c.axis_v],
                       std::sqrt(r[i] * r[i] - d * d), values[i]});
  }
  return c;
}

namespace {
double digits5(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.5g", v);
  return std::strtod(b, nullptr);
}
}  // namespace

nlohmann::json section_json(const SectionCut& cut, const std::string& label, double strain,
                            const std::string& value_name) {
  static const char* const kAxis[3] = {"x", "y", "z"};
  nlohmann::json disks = nlohmann::json::array();
  for (const auto& d : cut.disks) disks.push_back({digits5(d.u), digits5(d.v), digits5(d.radius), d.value});
  return {{"label", label},
          {"strain", strain},
          {"normal", kAxis[static_cast<int>(cut.normal)]},
          {"axes", {kAxis[cut.axis_u], kAxis[cut.axis_v]}},
          {"plane_offset", cut.plane - cut.centroid[static_cast<int>(cut.normal)]},
          {"value", value_name},
          {"disks", std::move(disks)}};
}

}  // namespace powdem::io
