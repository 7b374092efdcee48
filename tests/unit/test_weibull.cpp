#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "powdem/analysis/rumpf.hpp"
#include "powdem/analysis/weibull.hpp"

using namespace powdem::analysis;

namespace {
double uniform01(std::mt19937_64& g) { return static_cast<double>(g() >> 11) * 0x1.0p-53; }
// Inverse transform of Eq. 10: sigma = sigma0 (-ln(1-u))^(1/m).
std::vector<double> draw_weibull(std::size_t n, double sigma0, double m, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::vector<double> s(n);
  for (auto& v : s) v = sigma0 * std::pow(-std::log1p(-uniform01(g)), 1.0 / m);
  return s;
}
}  // namespace

TEST(Weibull, RanksAreEq9) {
  const auto p = weibull_ranks(4);
  ASSERT_EQ(p.size(), 4u);
  EXPECT_DOUBLE_EQ(p[0], 0.7 / 4.4);
  EXPECT_DOUBLE_EQ(p[3], 3.7 / 4.4);
}

TEST(Weibull, ThreePointRegressionByHand) {
  // Strengths 4, 1, 2 (unsorted on purpose): x = 0, ln 2, 2 ln 2 equally spaced, so the
  // least-squares slope is (y3 - y1) / (2 ln 2) and the line passes through the means.
  // P = 0.7/3.4, 1.7/3.4, 2.7/3.4; y = ln(-ln(1-P)) = -1.46740178, -0.36651292, 0.45770985.
  const WeibullFit f = fit_weibull({4.0, 1.0, 2.0});
  EXPECT_EQ(f.n, 3);
  const double y1 = std::log(-std::log(1 - 0.7 / 3.4)), y2 = std::log(-std::log(1 - 1.7 / 3.4)),
               y3 = std::log(-std::log(1 - 2.7 / 3.4));
  const double m = (y3 - y1) / (2 * std::log(2.0));
  const double c = (y1 + y2 + y3) / 3 - m * std::log(2.0);
  EXPECT_NEAR(f.m, m, 1e-12);
  EXPECT_NEAR(f.m, 1.388674505, 1e-9);
  EXPECT_NEAR(f.sigma0, std::exp(-c / m), 1e-12);
  EXPECT_NEAR(f.sigma0, 2.782882703, 1e-9);
  // r2 = 1 - residual^2 / total; residuals of the middle point: y2 - (c + m ln 2).
  const double yb = (y1 + y2 + y3) / 3;
  const double e2 = y2 - yb;  // the middle point's residual (x2 is the mean of x)
  const double ss_res = 1.5 * e2 * e2;  // residuals are -e2/2, e2, -e2/2
  const double ss_tot = (y1 - yb) * (y1 - yb) + e2 * e2 + (y3 - yb) * (y3 - yb);
  EXPECT_NEAR(f.r2, 1 - ss_res / ss_tot, 1e-12);
  EXPECT_NEAR(f.r2, 0.99316247, 1e-7);
}

TEST(Weibull, RecoversKnownDistribution) {
  for (double m_true : {3.0, 12.0}) {
    const auto s = draw_weibull(2000, 25e6, m_true, 42);
    const WeibullFit ls = fit_weibull(s);
    const WeibullFit ml = fit_weibull_mle(s);
    EXPECT_NEAR(ls.m, m_true, 0.10 * m_true);
    EXPECT_NEAR(ml.m, m_true, 0.05 * m_true);
    // sigma0 is known far better than m: relative standard error ~ 1.05/(m sqrt N)
    EXPECT_NEAR(ls.sigma0, 25e6, 25e6 * 3 * 1.1 / (m_true * std::sqrt(2000.0)));
    EXPECT_NEAR(ml.sigma0, 25e6, 25e6 * 3 * 1.1 / (m_true * std::sqrt(2000.0)));
    EXPECT_GT(ls.r2, 0.98);
    EXPECT_GT(ml.r2, 0.97);
    EXPECT_EQ(ml.n, 2000);
  }
}

TEST(Weibull, MleSatisfiesLikelihoodEquation) {
  // Independent check of the root: 1/m + mean ln s - sum s^m ln s / sum s^m = 0.
  const std::vector<double> s{1.3, 2.1, 0.7, 1.9, 1.1, 1.6};
  const WeibullFit f = fit_weibull_mle(s);
  double a = 0, b = 0, c = 0;
  for (double v : s) {
    a += std::pow(v, f.m) * std::log(v);
    b += std::pow(v, f.m);
    c += std::log(v);
  }
  EXPECT_NEAR(1 / f.m + c / 6 - a / b, 0.0, 1e-10);
  EXPECT_NEAR(std::pow(f.sigma0, f.m), b / 6, 1e-9 * b);
}

TEST(Weibull, InvariantToUnits) {
  const auto s = draw_weibull(50, 3.0, 5.0, 9);
  std::vector<double> pa;
  for (double v : s) pa.push_back(v * 1e6);
  EXPECT_NEAR(fit_weibull(pa).m, fit_weibull(s).m, 1e-9);
  EXPECT_NEAR(fit_weibull_mle(pa).m, fit_weibull_mle(s).m, 1e-9);
  EXPECT_NEAR(fit_weibull_mle(pa).sigma0, 1e6 * fit_weibull_mle(s).sigma0, 1e-3);
}

TEST(Weibull, RejectsBadInput) {
  EXPECT_THROW(fit_weibull({1.0}), std::invalid_argument);
  EXPECT_THROW(fit_weibull({1.0, 0.0}), std::invalid_argument);
  EXPECT_THROW(fit_weibull({1.0, -2.0}), std::invalid_argument);
  EXPECT_THROW(fit_weibull_mle({2.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(fit_weibull_mle({}), std::invalid_argument);
}

TEST(Weibull, CdfIsEq10) {
  EXPECT_NEAR(weibull_cdf(2.0, 2.0, 7.0), 1 - std::exp(-1.0), 1e-15);
  EXPECT_EQ(weibull_cdf(0.0, 2.0, 7.0), 0.0);
}

TEST(Rumpf, Eq11) {
  // D = 0.65, Z = 6, N_c = 1e-8 N, 2R = 10 nm: 0.65*6*1e-8/(pi*1e-16)
  EXPECT_NEAR(rumpf_strength(0.65, 6.0, 1e-8, 10e-9), 3.9e-8 / (M_PI * 1e-16), 1e-3);
  // Identical spheres: |N_DMT| = 4 pi gamma R* = 2 pi gamma R.
  EXPECT_NEAR(dmt_pull_off_force(1.0, 5e-9, 5e-9), 2 * M_PI * 5e-9, 1e-22);
  EXPECT_NEAR(rumpf_agglomerate_strength(0.61, 6.0, 1.0, 1e-6), 0.61 * 6 * 2 * M_PI * 0.5e-6 / (M_PI * 1e-12),
              1e-6);
  EXPECT_THROW(rumpf_strength(0.6, 6, 1, 0.0), std::invalid_argument);
  // Bridges: a* = a_b / (2 R*) with R* = d/4, so N_c = sigma_b pi (a* d/2)^2 and
  // sigma = D Z sigma_b a*^2 / 4, whatever d (= 161.8 MPa here). That N_c is the engine's
  // bridge strength: `Rumpf.AggregateContactForceIsTheEngineBridgeStrength` (regression tier)
  // measures it by pulling a bonded pair apart.
  EXPECT_NEAR(rumpf_aggregate_strength(0.66, 5.45, 2e9, 0.3, 100e-9), 0.66 * 5.45 * 2e9 * 0.09 / 4.0, 1.0);
  EXPECT_NEAR(rumpf_aggregate_strength(0.66, 5.45, 2e9, 0.3, 10e-9), 0.66 * 5.45 * 2e9 * 0.09 / 4.0, 1.0);
}
