#pragma once
// VTK XML PolyData (.vtp, ASCII) of a sample for ParaView: one point per particle with point
// data arrays ("radius" always, then the named fields, e.g. "Z", "broken_bonds"), one vertex
// cell per particle (so the points render as they are), and optionally the bonds as line
// cells. In ParaView: Glyph filter, glyph type Sphere, Scale Array "radius", scale factor 2
// (the sphere source has diameter 1), colour by any array. See docs/FORMATS.md.
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace powdem::io {

using PointField = std::pair<std::string, std::vector<double>>;
using IndexPair = std::pair<std::size_t, std::size_t>;

// Throws std::runtime_error naming the file: a field whose length is not the particle count,
// a field named "radius" or with an empty name, a line naming a particle out of range, or
// the file cannot be written.
void write_vtp(const std::string& path, const std::vector<Eigen::Vector3d>& x, const std::vector<double>& r,
               const std::vector<PointField>& fields = {}, const std::vector<IndexPair>& lines = {});

// What read_vtp finds in a file written by write_vtp (ASCII arrays only; not a general reader).
struct VtpData {
  std::size_t number_of_points = 0;
  std::size_t number_of_lines = 0;
  std::vector<Eigen::Vector3d> x;
  std::vector<PointField> point_data;  // in file order, "radius" first
  std::vector<IndexPair> lines;
  // nullptr if absent
  const std::vector<double>* field(const std::string& name) const;
};

// Throws std::runtime_error naming the file for anything it cannot parse.
VtpData read_vtp(const std::string& path);

}  // namespace powdem::io
