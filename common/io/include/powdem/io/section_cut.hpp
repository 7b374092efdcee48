#pragma once
// A plane section through a sample as data (the numbers a section picture is drawn from):
// every particle whose sphere meets the plane gives a disk of radius sqrt(r^2 - d^2), d its
// centre's distance to the plane, with a per-particle value (e.g. coordination Z). Stored in
// result.json ("crush.sections", docs/FORMATS.md) so that `powdem report` can draw the
// sections of any replica from the database (with gnuplot), without the worker's files.
#include <string>
#include <vector>
#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include "powdem/io/section_png.hpp"  // Axis

namespace powdem::io {

struct SectionDisk {
  double u = 0, v = 0;   // in-plane centre relative to the particles' centroid (m)
  double radius = 0;     // sqrt(r^2 - d^2) (m)
  double value = 0;
};

struct SectionCut {
  Axis normal = Axis::x;
  int axis_u = 1, axis_v = 2;    // right-handed in-plane axes: (y, z) for x, (z, x) for y, (x, y) for z
  double plane = 0;              // absolute plane coordinate along the normal (m)
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::vector<SectionDisk> disks;  // in particle order
};

// The plane normal to `normal` at `offset` (m) from the particles' centroid. Throws
// std::invalid_argument for mismatched sizes.
SectionCut section_cut(const std::vector<Eigen::Vector3d>& x, const std::vector<double>& r,
                       const std::vector<double>& values, Axis normal = Axis::x, double offset = 0.0);

// {"label", "strain", "normal": "x", "plane_offset": 0, "value": value_name,
//  "disks": [[u, v, radius, value], ...]}: lengths in m to 5 significant digits (a tenth of a
// per cent of a 10 nm particle's radius is far below what a picture shows).
nlohmann::json section_json(const SectionCut& cut, const std::string& label, double strain,
                            const std::string& value_name);

}  // namespace powdem::io
