#pragma once
// Geometric helpers shared by the scenes: near-contact pairs and local solid fraction.
#include <array>
#include <cstdint>
#include <vector>
#include "powdem/dem/types.hpp"

namespace powdem::scene {

struct GapPair {
  std::uint32_t a, b;   // a < b
  double gap;           // centre distance minus the sum of radii (negative: overlap)
};

// All pairs whose gap is below `tol`, with a cell grid; `L` > 0 makes the cube [0, L)^3
// periodic (minimum image), L = 0 means open space. Sorted by (a, b).
std::vector<GapPair> near_pairs(const std::vector<dem::Vec3>& x, const std::vector<double>& r, double tol,
                                double L = 0.0);

// Solid fraction inside the sphere (centre c, radius Rp), with the exact volume of each
// particle's lens inside it.
double solid_fraction_in_sphere(const std::vector<dem::Vec3>& x, const std::vector<double>& r,
                                const dem::Vec3& c, double Rp);

}  // namespace powdem::scene
