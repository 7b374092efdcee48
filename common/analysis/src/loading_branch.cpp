#include "powdem/analysis/loading_branch.hpp"

#include <algorithm>
#include <stdexcept>

namespace powdem::analysis {

LoadingBranchStats loading_branch_stats(const LoadingBranchInput& in) {
  const std::size_t n = in.strain.size();
  if (in.stress.size() != n || in.force_imbalance.size() != n || in.energy_ratio.size() != n)
    throw std::invalid_argument("loading_branch_stats: columns of different lengths");
  LoadingBranchStats s;
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (in.strain[i] > in.strain_to + 1e-12 || in.strain[i] < in.strain_from) continue;
    s.max_energy_ratio = std::max(s.max_energy_ratio, in.energy_ratio[i]);
    if (in.stress[i] >= in.stress_floor) {
      s.max_force_imbalance = std::max(s.max_force_imbalance, in.force_imbalance[i]);
      sum += in.force_imbalance[i];
      ++s.imbalance_points;
    }
  }
  s.mean_force_imbalance = s.imbalance_points ? sum / double(s.imbalance_points) : 0.0;
  return s;
}

}  // namespace powdem::analysis
