#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "powdem/analysis/loading_branch.hpp"
#include "powdem/analysis/strength.hpp"

using namespace powdem::analysis;

namespace {
// Uniform in [0,1) from the top 53 bits: independent of the library's distributions,
// which differ between standard libraries.
double uniform01(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
double normal(std::mt19937_64& g) {  // Box-Muller
  const double u1 = 1.0 - uniform01(g), u2 = uniform01(g);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
}
std::vector<double> strains(int n, double de) {
  std::vector<double> e(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) e[static_cast<std::size_t>(i)] = de * i;
  return e;
}
}  // namespace

TEST(Strength, SmoothPeakDropsAtThePeak) {
  // sigma = e exp(1 - e/e0): smooth, maximum 1 at e = e0 = 0.05.
  const auto e = strains(201, 0.0005);
  std::vector<double> s;
  for (double x : e) s.push_back(x / 0.05 * std::exp(1.0 - x / 0.05));
  const StrengthResult r = analyse_strength(e, s);
  EXPECT_NEAR(r.max_stress, 1.0, 1e-12);
  EXPECT_NEAR(r.strain_at_max, 0.05, 1e-12);
  ASSERT_TRUE(r.drop_found);
  EXPECT_EQ(r.peak_index, r.index_at_max);
  EXPECT_DOUBLE_EQ(r.strength, r.max_stress);
  EXPECT_NEAR(r.strength_strain, 0.05, 1e-12);
  // The drop is the first point 3 % below the peak: (1+t) exp(-t) < 0.97 for t = e/e0 - 1.
  double t = 0.0;
  while ((1 + t) * std::exp(-t) >= 0.97) t += 1e-6;
  EXPECT_NEAR(r.drop_strain, 0.05 * (1 + t), 0.0005 + 1e-9);
  EXPECT_GT(r.drop_strain, 0.05 * (1 + t) - 1e-12);
}

TEST(Strength, NoisyRisingCurveHasNoFalseDrop) {
  // Linear rise with 1 % (of the final stress) white noise, 20 independent curves.
  for (std::uint64_t seed = 1; seed <= 20; ++seed) {
    std::mt19937_64 g(seed);
    const auto e = strains(300, 0.0003);
    std::vector<double> s;
    for (double x : e) s.push_back(1e6 * (x / 0.09) + 1e4 * normal(g));
    const StrengthResult r = analyse_strength(e, s);
    EXPECT_FALSE(r.drop_found) << "seed " << seed << " drop at strain " << r.drop_strain;
    EXPECT_DOUBLE_EQ(r.strength, r.max_stress);
    EXPECT_EQ(r.strength_strain, r.strain_at_max);
    // The noise estimate over 20 differences is the 1e4 standard deviation within its
    // sampling scatter (about 30 % for a MAD of 20 values); precise test below.
    EXPECT_GT(r.noise_level, 0.4e4);
    EXPECT_LT(r.noise_level, 2.0e4);
  }
}

TEST(Strength, NoiseLevelRecoversStandardDeviation) {
  std::mt19937_64 g(7);
  std::vector<double> s;
  for (int i = 0; i < 4000; ++i) s.push_back(0.01 * i + 2.0 * normal(g));  // trend must not count
  EXPECT_NEAR(noise_level(s, s.size(), s.size()), 2.0, 0.1);
  EXPECT_EQ(noise_level(s, 2, 20), 0.0);
}

TEST(Strength, SmallDropThenPlateauDetectedWithinOnePoint) {
  // Rise to 1 at strain 0.045, then a 5 % drop onto a plateau, with 0.3 % noise.
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    std::mt19937_64 g(seed);
    const auto e = strains(201, 0.0005);
    std::vector<double> s;
    for (double x : e) {
      const double clean = x <= 0.045 + 1e-12 ? x / 0.045 : 0.95;
      s.push_back(clean * (1.0 + 0.003 * normal(g)));
    }
    const StrengthResult r = analyse_strength(e, s);
    ASSERT_TRUE(r.drop_found) << "seed " << seed;
    EXPECT_NEAR(r.drop_strain, 0.0455, 0.0005 + 1e-12) << "seed " << seed;
    EXPECT_NEAR(r.strength, 1.0, 0.02);
    EXPECT_NEAR(r.strength_strain, 0.045, 0.0015);
  }
}

TEST(Strength, FirstDropNotTheMaximum) {
  // Plastic-like: a 6 % drop at 0.03, then hardening to a higher maximum; the strength is
  // the first drop, not the maximum.
  const auto e = strains(201, 0.0005);
  std::vector<double> s;
  for (double x : e) s.push_back(x <= 0.03 + 1e-12 ? x / 0.03 : 0.94 + 10.0 * (x - 0.03));
  const StrengthResult r = analyse_strength(e, s);
  ASSERT_TRUE(r.drop_found);
  EXPECT_NEAR(r.strength, 1.0, 1e-12);
  EXPECT_NEAR(r.strength_strain, 0.03, 1e-12);
  EXPECT_GT(r.max_stress, 1.5);
}

TEST(Strength, BrittleLargeDrop) {
  const auto e = strains(101, 0.001);
  std::vector<double> s;
  for (double x : e) s.push_back(x <= 0.02 + 1e-12 ? 5e7 * x / 0.02 : 5e6);
  std::vector<double> b(e.size(), 0.0);
  b[21] = 400;  // the burst of breaks that made the drop
  b[5] = 1;
  DropDetectorOptions opt;
  opt.require_break_burst = true;
  const StrengthResult r = analyse_strength(e, s, b, opt);
  ASSERT_TRUE(r.drop_found);
  EXPECT_EQ(r.drop_index, 21u);
  EXPECT_DOUBLE_EQ(r.strength, 5e7);
  EXPECT_DOUBLE_EQ(r.breaks_in_window, 400.0);
}

TEST(Strength, DropWithoutBreakBurstIsRejectedWhenRequired) {
  // The same drop, but breaks are steady: not a clear drop when a burst is required.
  const auto e = strains(101, 0.001);
  std::vector<double> s;
  for (double x : e) s.push_back(x <= 0.02 + 1e-12 ? x / 0.02 : 0.5);
  std::vector<double> b(e.size(), 2.0);
  DropDetectorOptions opt;
  opt.require_break_burst = true;
  EXPECT_FALSE(analyse_strength(e, s, b, opt).drop_found);
  opt.require_break_burst = false;
  EXPECT_TRUE(analyse_strength(e, s, b, opt).drop_found);
}

TEST(Strength, RejectsBadInput) {
  EXPECT_THROW(analyse_strength({}, {}), std::invalid_argument);
  EXPECT_THROW(analyse_strength({0.0, 1.0}, {1.0}), std::invalid_argument);
  EXPECT_THROW(analyse_strength({0.0, 1.0}, {1.0, 2.0}, {1.0}), std::invalid_argument);
  EXPECT_THROW(analyse_strength({1.0, 0.0}, {1.0, 2.0}), std::invalid_argument);
}

TEST(Strength, NoisyPlateauAndIsolatedSpikeAreNotDrops) {
  // Rise to a plateau with 1 % noise: the running maximum of the noise is not a drop.
  for (std::uint64_t seed = 100; seed < 120; ++seed) {
    std::mt19937_64 g(seed);
    const auto e = strains(300, 0.0003);
    std::vector<double> s;
    for (double x : e) s.push_back(std::min(1.0, x / 0.03) * (1.0 + 0.01 * normal(g)));
    EXPECT_FALSE(analyse_strength(e, s).drop_found) << "seed " << seed;
  }
  // A single-point dip of 20 % (a platen rattle) on a clean rise is removed by the median.
  const auto e = strains(100, 0.001);
  std::vector<double> s;
  for (double x : e) s.push_back(x);
  s[50] *= 0.8;
  EXPECT_FALSE(analyse_strength(e, s).drop_found);
  DropDetectorOptions raw;
  raw.median_half_width = 0;
  raw.confirm_points = 0;
  EXPECT_TRUE(analyse_strength(e, s, {}, raw).drop_found);  // without the median it would count
}

TEST(Strength, RunningMedianKeepsStepsAndRamps) {
  const std::vector<double> v{0, 1, 2, 3, 10, 10, 10, 4, 4, 4};
  const auto m = running_median(v, 1);
  EXPECT_EQ(m, (std::vector<double>{0, 1, 2, 3, 10, 10, 10, 4, 4, 4}));
  const auto spike = running_median({1, 1, 9, 1, 1}, 1);
  EXPECT_EQ(spike, (std::vector<double>{1, 1, 1, 1, 1}));
}

// The loading branch of a curve: points from strain_from up to strain_to; the imbalance only
// where the stress is at least stress_floor.
TEST(LoadingBranch, TakesThePointsOfTheBranchOnly) {
  const std::vector<double> strain = {0.0, 0.005, 0.01, 0.02, 0.03, 0.04, 0.05};
  const std::vector<double> stress = {0.0, 1.0, 2.0, 10.0, 20.0, 30.0, 5.0};
  const std::vector<double> imbalance = {9.0, 9.0, 0.5, 0.1, 0.2, 0.3, 9.0};
  const std::vector<double> energy = {9.0, 9.0, 0.01, 0.02, 0.05, 0.03, 9.0};
  LoadingBranchInput in{strain, stress, imbalance, energy};
  in.strain_from = 0.01;
  in.strain_to = 0.04;       // the strength's strain: the point at 0.05 is after it
  in.stress_floor = 3.0;     // 0.1 x the strength (30): the point at 0.01 carries too little
  const auto s = loading_branch_stats(in);
  EXPECT_EQ(s.imbalance_points, 3u);
  EXPECT_DOUBLE_EQ(s.mean_force_imbalance, (0.1 + 0.2 + 0.3) / 3.0);
  EXPECT_DOUBLE_EQ(s.max_force_imbalance, 0.3);
  EXPECT_DOUBLE_EQ(s.max_energy_ratio, 0.05);  // every point of the branch, whatever its stress
  // The end is inclusive despite rounding of the strain grid.
  in.strain_to = 0.04 - 1e-13;
  EXPECT_EQ(loading_branch_stats(in).imbalance_points, 3u);
  // Nothing qualifies: zeros.
  in.stress_floor = 1e9;
  const auto none = loading_branch_stats(in);
  EXPECT_EQ(none.imbalance_points, 0u);
  EXPECT_EQ(none.mean_force_imbalance, 0.0);
  const std::vector<double> shorter = {0.0};
  EXPECT_THROW(loading_branch_stats(LoadingBranchInput{strain, shorter, imbalance, energy}), std::invalid_argument);
}
