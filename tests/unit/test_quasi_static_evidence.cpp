// The quasi-static evidence shared by the loading scenes (crush_summary.hpp): the maximum
// energy ratio over the branch, and the means over its loaded points (stress at or above
// the floor), on a hand-made curve whose answers are worked out below.
#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>
#include "powdem/scene/crush_summary.hpp"

namespace {

using powdem::analysis::LoadingBranchInput;
using powdem::scene::quasi_static_evidence;

TEST(QuasiStaticEvidence, MeansOverTheLoadedPointsOfTheBranch) {
  // Points 0..5; branch [0.02, 0.05]: points 1..4. Loaded (stress >= 10): points 2, 3 and 4
  // (point 1 carries 5 and is on the branch but not loaded; point 5 is past its end).
  const std::vector<double> strain = {0.01, 0.02, 0.03, 0.04, 0.05, 0.06};
  const std::vector<double> stress = {50, 5, 10, 20, 40, 80};
  const std::vector<double> imbalance = {9, 8, 0.1, 0.2, 0.3, 9};
  const std::vector<double> energy = {9, 0.5, 0.01, 0.02, 0.06, 9};
  LoadingBranchInput in;
  in.strain = strain;
  in.stress = stress;
  in.force_imbalance = imbalance;
  in.energy_ratio = energy;
  in.strain_from = 0.02;
  in.strain_to = 0.05;
  in.stress_floor = 10;
  const auto q = quasi_static_evidence(in);
  EXPECT_EQ(q.loaded_points, 3u);
  EXPECT_DOUBLE_EQ(q.mean_energy_ratio, (0.01 + 0.02 + 0.06) / 3);
  EXPECT_DOUBLE_EQ(q.mean_force_imbalance, (0.1 + 0.2 + 0.3) / 3);
  EXPECT_DOUBLE_EQ(q.max_force_imbalance, 0.3);
  EXPECT_DOUBLE_EQ(q.max_energy_ratio, 0.5);  // over the whole branch, point 1 included

  in.stress_floor = 1000;  // nothing loaded: the means are 0
  const auto none = quasi_static_evidence(in);
  EXPECT_EQ(none.loaded_points, 0u);
  EXPECT_EQ(none.mean_energy_ratio, 0.0);

  const std::vector<double> short_column = {1, 2};
  in.energy_ratio = short_column;
  EXPECT_THROW(quasi_static_evidence(in), std::invalid_argument);
}

}  // namespace
