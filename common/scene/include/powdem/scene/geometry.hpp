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

// The number of cells of near_pairs' grid for these arguments: cells at least as wide as the
// cutoff, at most max(27, 4 N) of them however far the positions spread.
std::size_t near_pairs_grid_cells(const std::vector<dem::Vec3>& x, const std::vector<double>& r, double tol,
                                  double L = 0.0);

// Geometric overlap limit: Gauss-Seidel sweeps over the pairs in pair order (deterministic);
// each pair overlapping by more than h_max is pushed apart symmetrically along its centre
// line to an overlap of h_max - margin. Sweeps stop once the deepest overlap met in a sweep
// is below `stop` (or after max_sweeps). L > 0: periodic cube [0, L)^3 (minimum image,
// positions wrapped into the cube at the end).
struct OverlapLimit {
  double h_max = 0.0;
  double margin = 0.0;
  double stop = 0.0;
  int max_sweeps = 2000;
};
struct OverlapLimitResult {
  int pushes = 0;             // pair pushes in all sweeps
  double worst_before = 0.0;  // deepest overlap beyond h_max in the first sweep (0 if none)
};
OverlapLimitResult limit_overlaps(std::vector<dem::Vec3>& x, const std::vector<double>& r, const OverlapLimit& o,
                                  double L = 0.0);

// Solid fraction inside the sphere (centre c, radius Rp), with the exact volume of each
// particle's lens inside it.
double solid_fraction_in_sphere(const std::vector<dem::Vec3>& x, const std::vector<double>& r,
                                const dem::Vec3& c, double Rp);

}  // namespace powdem::scene
