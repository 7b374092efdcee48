#pragma once
// Quasi-static evidence over the loading branch of a curve (docs/CRUSHING.md, "Quasi-static
// proof, per run"): the points from strain_from up to strain_to (the strength's strain).
//   max_energy_ratio      the largest E_kin / E_el there
//   force imbalance       the net force on the sample relative to its load, mean and
//                         maximum over the points whose stress is at least stress_floor
//                         (where the sample carries almost nothing the ratio says nothing)
// The mean, not the maximum, decides: single rearrangement bursts dominate any maximum
// whatever the loading rate, the mean follows the inertial number.
#include <cstddef>
#include <span>

namespace powdem::analysis {

struct LoadingBranchInput {
  std::span<const double> strain, stress, force_imbalance, energy_ratio;  // same length
  double strain_from = 0.01;
  double strain_to = 0.0;       // inclusive, with an absolute slack of 1e-12 for rounding
  double stress_floor = 0.0;
};

struct LoadingBranchStats {
  double max_energy_ratio = 0.0;
  double mean_force_imbalance = 0.0;   // 0 if no point qualifies
  double max_force_imbalance = 0.0;
  std::size_t imbalance_points = 0;    // points the imbalance statistics are taken over
};

// Throws std::invalid_argument for columns of different lengths.
LoadingBranchStats loading_branch_stats(const LoadingBranchInput& in);

}  // namespace powdem::analysis
