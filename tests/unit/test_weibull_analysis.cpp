// analyse_weibull: the hand-checked example, the simulated reference against the literature,
// and the coverage / bias / test-level properties over many samples of known Weibull laws.
// The measured numbers are printed (docs/STATISTICS.md quotes them).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "powdem/analysis/weibull_analysis.hpp"
#include "powdem/analysis/weibull_profile.hpp"

using namespace powdem::analysis;

namespace {
double uniform_open01(std::mt19937_64& g) { return (static_cast<double>(g() >> 11) + 0.5) * 0x1.0p-53; }
// Inverse transform of Eq. 10: sigma = sigma0 (-ln(1-u))^(1/m).
std::vector<double> draw_weibull(std::size_t n, double sigma0, double m, std::mt19937_64& g) {
  std::vector<double> s(n);
  for (auto& v : s) v = sigma0 * std::pow(-std::log1p(-uniform_open01(g)), 1.0 / m);
  return s;
}
// Hirose, IEEE Trans. Dielectr. Electr. Insul. 6 (1999) 66: fit of E[m^/m] for complete samples.
double hirose_mean_ratio(double n) {
  return 1.00115 + 1.278 / n + 2.001 / (n * n) + 20.35 / (n * n * n) - 46.98 / (n * n * n * n);
}
// Ross, IEEE Trans. Dielectr. Electr. Insul. 3 (1996) 28: E[m^/m] ~ 1 + 1.37 / (N - 1.92).
double ross_mean_ratio(double n) { return 1.0 + 1.37 / (n - 1.92); }

const std::vector<double> kSix{1.3, 2.1, 0.7, 1.9, 1.1, 1.6};
}  // namespace

TEST(WeibullAnalysis, HandExampleMatchesIndependentComputation) {
  // python3 with mpmath at 40 digits (findroot on the likelihood equation, then the formulas):
  //   m = 3.5081057621413102255, sigma0 = 1.6172239011725472874,
  //   A^2 = 0.18580664561898954082, A*^2 = A^2 (1 + 0.2/sqrt 6) = 0.20097769470514500135,
  //   profile-LR 95 %: m in [1.6316434771449410668, 6.2814371982370690573],
  //                    sigma0 in [1.1964636159817710101, 2.148779727377983056].
  const WeibullAnalysis a = analyse_weibull(kSix);
  EXPECT_EQ(a.n, 6);
  EXPECT_TRUE(a.enough);
  EXPECT_NEAR(a.mle.m, 3.5081057621413102255, 1e-10);
  EXPECT_NEAR(a.mle.sigma0, 1.6172239011725472874, 1e-10);
  EXPECT_NEAR(a.goodness_of_fit.a2, 0.18580664561898954082, 1e-10);
  EXPECT_NEAR(a.goodness_of_fit.statistic, 0.20097769470514500135, 1e-10);
  EXPECT_NEAR(anderson_darling_weibull(kSix, 1.6172239011725472874, 3.5081057621413102255), 0.18580664561898954082,
              1e-10);
  EXPECT_EQ(a.goodness_of_fit.test, "anderson-darling");
  EXPECT_FALSE(a.goodness_of_fit.reject);
  EXPECT_DOUBLE_EQ(a.goodness_of_fit.critical_value_stephens, 0.757);

  const WeibullProfileIntervals p = weibull_profile_intervals(kSix, 0.95);
  EXPECT_NEAR(p.m_ci[0], 1.6316434771449410668, 1e-10);
  EXPECT_NEAR(p.m_ci[1], 6.2814371982370690573, 1e-10);
  EXPECT_NEAR(p.sigma0_ci[0], 1.1964636159817710101, 1e-10);
  EXPECT_NEAR(p.sigma0_ci[1], 2.148779727377983056, 1e-10);
  WeibullOptions lr;
  lr.interval = WeibullInterval::likelihood_ratio;
  const WeibullAnalysis b = analyse_weibull(kSix, lr);
  EXPECT_DOUBLE_EQ(b.mle.m_ci[0], p.m_ci[0]);
  EXPECT_DOUBLE_EQ(b.mle.sigma0_ci[1], p.sigma0_ci[1]);
}

TEST(WeibullAnalysis, IntervalsAreThePivotQuantiles) {
  // m in [m^/q(0.975), m^/q(0.025)], sigma0 in [sigma0^ exp(-t(0.975)/m^), sigma0^ exp(-t(0.025)/m^)],
  // with type-7 quantiles of the simulated pivots; b_N = 1 / mean(m^/m).
  const WeibullReference ref = weibull_reference(6);
  const WeibullAnalysis a = analyse_weibull(kSix, ref);
  auto q = [](const std::vector<double>& v, double p) {
    const double h = p * static_cast<double>(v.size() - 1);
    const auto i = static_cast<std::size_t>(h);
    return v[i] + (h - static_cast<double>(i)) * (v[i + 1] - v[i]);
  };
  EXPECT_NEAR(a.mle.m_ci[0], a.mle.m / q(ref.m_ratio, 0.975), 1e-12);
  EXPECT_NEAR(a.mle.m_ci[1], a.mle.m / q(ref.m_ratio, 0.025), 1e-12);
  EXPECT_NEAR(a.mle.sigma0_ci[0], a.mle.sigma0 * std::exp(-q(ref.scale_t, 0.975) / a.mle.m), 1e-12);
  EXPECT_NEAR(a.mle.sigma0_ci[1], a.mle.sigma0 * std::exp(-q(ref.scale_t, 0.025) / a.mle.m), 1e-12);
  EXPECT_NEAR(a.mle.unbiasing_factor, 1.0 / ref.mean_m_ratio, 1e-15);
  EXPECT_NEAR(a.mle.m_unbiased, a.mle.m / ref.mean_m_ratio, 1e-12);
  EXPECT_LT(a.mle.m_ci[0], a.mle.m);
  EXPECT_GT(a.mle.m_ci[1], a.mle.m);
  EXPECT_DOUBLE_EQ(a.mle.confidence, 0.95);
  EXPECT_NE(a.mle.method.find("seed 20100802"), std::string::npos) << a.mle.method;
  // The default path simulates the same reference.
  const WeibullAnalysis d = analyse_weibull(kSix);
  EXPECT_EQ(d.mle.m_ci, a.mle.m_ci);
  EXPECT_EQ(d.goodness_of_fit.p_value, a.goodness_of_fit.p_value);
  // The least-squares line of Eqs. 9-10 is reported beside.
  EXPECT_GT(a.least_squares.m, 0.0);
  EXPECT_GT(a.least_squares.r2, 0.9);
}

TEST(WeibullAnalysis, DeterministicGivenSeedAndUnitFree) {
  WeibullOptions o;
  o.seed = 7;
  const WeibullAnalysis a = analyse_weibull(kSix, o), b = analyse_weibull(kSix, o);
  EXPECT_EQ(a.mle.m_ci, b.mle.m_ci);
  EXPECT_EQ(a.mle.sigma0_ci, b.mle.sigma0_ci);
  EXPECT_EQ(a.goodness_of_fit.p_value, b.goodness_of_fit.p_value);
  const WeibullAnalysis c = analyse_weibull(kSix);  // another seed: a few 1e-3 apart
  EXPECT_NE(a.mle.m_ci[0], c.mle.m_ci[0]);
  EXPECT_NEAR(a.mle.m_ci[0], c.mle.m_ci[0], 0.02 * c.mle.m_ci[0]);
  std::vector<double> pa;
  for (double v : kSix) pa.push_back(v * 1e6);
  const WeibullAnalysis u = analyse_weibull(pa, o);
  EXPECT_NEAR(u.mle.m_ci[1], a.mle.m_ci[1], 1e-9);
  EXPECT_NEAR(u.mle.sigma0_ci[0], 1e6 * a.mle.sigma0_ci[0], 1e-3);
  EXPECT_NEAR(u.goodness_of_fit.statistic, a.goodness_of_fit.statistic, 1e-9);
}

TEST(WeibullAnalysis, TooFewReplicasSaySo) {
  const WeibullAnalysis a = analyse_weibull({1.0, 1.4, 0.8, 1.2});
  EXPECT_EQ(a.n, 4);
  EXPECT_FALSE(a.enough);
  ASSERT_EQ(a.warnings.size(), 1u);
  EXPECT_NE(a.warnings[0].find("fewer than 5"), std::string::npos) << a.warnings[0];
  EXPECT_TRUE(std::isnan(a.mle.m_ci[0]) && std::isnan(a.mle.sigma0_ci[1]) && std::isnan(a.mle.m_unbiased));
  EXPECT_TRUE(std::isnan(a.goodness_of_fit.p_value));
  EXPECT_FALSE(a.goodness_of_fit.reject);
  EXPECT_GT(a.mle.m, 0.0);  // the point estimates are still there
  EXPECT_GT(a.least_squares.sigma0, 0.0);
  EXPECT_NO_THROW(analyse_weibull({1.0, 2.0}));
  const WeibullAnalysis five = analyse_weibull({1.0, 1.4, 0.8, 1.2, 1.1});
  EXPECT_TRUE(five.enough);
  EXPECT_TRUE(five.warnings.empty());
  EXPECT_TRUE(std::isfinite(five.mle.m_ci[0]));
}

TEST(WeibullAnalysis, RejectsBadInput) {
  EXPECT_THROW(analyse_weibull({1.0}), std::invalid_argument);
  EXPECT_THROW(analyse_weibull({1.0, -1.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(analyse_weibull({2.0, 2.0, 2.0}), std::invalid_argument);
  WeibullOptions o;
  o.confidence = 1.0;
  EXPECT_THROW(analyse_weibull(kSix, o), std::invalid_argument);
  o = {};
  o.samples = 10;
  EXPECT_THROW(analyse_weibull(kSix, o), std::invalid_argument);
  EXPECT_THROW(analyse_weibull(kSix, weibull_reference(7)), std::invalid_argument);  // wrong n
  EXPECT_THROW(weibull_reference(1), std::invalid_argument);
}

TEST(WeibullAnalysis, UnbiasingFactorAgreesWithLiterature) {
  // b_N = 1 / E[m^/m] simulated (10000 samples) against Hirose's fit of E[m^/m] (which
  // reproduces the ASTM C1239 table, e.g. b_10 = 0.859, b_30 = 0.955) and Ross's
  // 1 + 1.37/(N - 1.92). Tolerance: 4 Monte Carlo standard errors + 0.3 % for the fit.
  std::printf("  N    b_N (sim)  +-se     b_N Hirose  b_N Ross   crit A*^2 5%% (sim)  Stephens\n");
  for (int n : {5, 10, 20, 30, 50, 100}) {
    const WeibullReference r = weibull_reference(n);
    const double b = 1.0 / r.mean_m_ratio;
    const double se = b * (r.m_ratio_sd / std::sqrt(static_cast<double>(r.samples))) / r.mean_m_ratio;
    const double bh = 1.0 / hirose_mean_ratio(n), br = 1.0 / ross_mean_ratio(n);
    std::vector<double> ad = r.ad_star;
    const double crit = ad[static_cast<std::size_t>(0.95 * static_cast<double>(ad.size() - 1))];
    std::printf("  %-4d %.4f     %.4f   %.4f      %.4f     %.3f               0.757\n", n, b, se, bh, br, crit);
    EXPECT_NEAR(b, bh, 4 * se + 0.003 * bh) << "N = " << n;
    EXPECT_NEAR(b, br, 4 * se + 0.01 * br) << "N = " << n;
    // The modified statistic's percentage points hardly depend on N (Stephens 1977).
    EXPECT_NEAR(crit, 0.757, n >= 10 ? 0.03 : 0.06) << "N = " << n;
  }
}

TEST(WeibullAnalysis, PivotsDoNotDependOnTheParameters) {
  // The premise of the method: the same uniforms drawn at (sigma0, m) = (1, 3) and (25e6, 20)
  // give the same m^/m and m^ ln(sigma0^/sigma0) to rounding.
  std::mt19937_64 g1(3), g2(3);
  const WeibullReference ref = weibull_reference(12);
  for (int k = 0; k < 20; ++k) {
    const WeibullAnalysis a = analyse_weibull(draw_weibull(12, 1.0, 3.0, g1), ref);
    const WeibullAnalysis b = analyse_weibull(draw_weibull(12, 25e6, 20.0, g2), ref);
    EXPECT_NEAR(a.mle.m / 3.0, b.mle.m / 20.0, 1e-11);
    EXPECT_NEAR(a.mle.m * std::log(a.mle.sigma0), b.mle.m * std::log(b.mle.sigma0 / 25e6), 1e-9);
    EXPECT_NEAR(a.goodness_of_fit.statistic, b.goodness_of_fit.statistic, 1e-9);
    EXPECT_NEAR(a.mle.m_ci[0] / 3.0, b.mle.m_ci[0] / 20.0, 1e-11);
  }
}

namespace {
struct Coverage {
  int draws = 0, m_in = 0, s_in = 0, reject = 0;
  double sum_ratio = 0.0, sum_unbiased = 0.0, sum_unbiased2 = 0.0;
  // Standard error of the mean of b_N m^/m: the draws' own scatter plus the Monte Carlo
  // error of b_N (one simulated reference serves all the draws).
  double se_unbiased(const WeibullReference& r) const {
    const double mean = sum_unbiased / draws, var = sum_unbiased2 / draws - mean * mean;
    const double b_rel = r.m_ratio_sd / r.mean_m_ratio / std::sqrt(static_cast<double>(r.samples));
    return std::sqrt(var / draws + mean * mean * b_rel * b_rel);
  }
};
}  // namespace

TEST(WeibullAnalysis, IntervalsCoverTheTruthUnbiasedMAndTestLevel) {
  // 2000 samples per (N, m), each from its own seed; 95 % intervals must cover the true
  // sigma_0 and m in 95 +- 3 % of them (binomial standard error 0.49 %), the unbiased m must
  // average to the true m within 4 standard errors (0.6 % per setting at N = 10, where the
  // MLE itself is 16-19 % high; 0.1 % at N = 100), and the
  // Anderson-Darling test at 5 % must reject about 5 % of these true-Weibull samples.
  const int draws = 2000;
  std::printf("  N    m   cover sigma0  cover m  mean m^/m  mean b_N m^/m (se)  AD reject\n");
  std::uint64_t seed = 1000;
  for (int n : {10, 30, 100}) {
    const WeibullReference ref = weibull_reference(n);
    Coverage all;
    for (double m : {3.0, 8.0, 20.0}) {
      Coverage c;
      std::mt19937_64 g(++seed);
      for (int k = 0; k < draws; ++k) {
        const WeibullAnalysis a = analyse_weibull(draw_weibull(static_cast<std::size_t>(n), 25e6, m, g), ref);
        ++c.draws;
        c.m_in += a.mle.m_ci[0] <= m && m <= a.mle.m_ci[1];
        c.s_in += a.mle.sigma0_ci[0] <= 25e6 && 25e6 <= a.mle.sigma0_ci[1];
        c.reject += a.goodness_of_fit.reject;
        c.sum_ratio += a.mle.m / m;
        c.sum_unbiased += a.mle.m_unbiased / m;
        c.sum_unbiased2 += (a.mle.m_unbiased / m) * (a.mle.m_unbiased / m);
      }
      const double cs = double(c.s_in) / c.draws, cm = double(c.m_in) / c.draws;
      std::printf("  %-4d %-3.0f %.3f         %.3f    %.4f     %.4f (%.4f)       %.3f\n", n, m, cs, cm,
                  c.sum_ratio / c.draws, c.sum_unbiased / c.draws, c.se_unbiased(ref), double(c.reject) / c.draws);
      EXPECT_NEAR(cs, 0.95, 0.03) << "sigma0 coverage, N = " << n << ", m = " << m;
      EXPECT_NEAR(cm, 0.95, 0.03) << "m coverage, N = " << n << ", m = " << m;
      EXPECT_NEAR(c.sum_unbiased / c.draws, 1.0, 4 * c.se_unbiased(ref)) << "unbiased m, N = " << n << ", m = " << m;
      EXPECT_NEAR(double(c.reject) / c.draws, 0.05, 0.02) << "AD level, N = " << n << ", m = " << m;
      all.draws += c.draws;
      all.m_in += c.m_in;
      all.s_in += c.s_in;
      all.reject += c.reject;
      all.sum_unbiased += c.sum_unbiased;
      all.sum_unbiased2 += c.sum_unbiased2;
    }
    std::printf("  %-4d all %.3f         %.3f               %.4f (%.4f)       %.3f\n", n, double(all.s_in) / all.draws,
                double(all.m_in) / all.draws, all.sum_unbiased / all.draws, all.se_unbiased(ref),
                double(all.reject) / all.draws);
    EXPECT_NEAR(double(all.s_in) / all.draws, 0.95, 0.02) << "sigma0 coverage, N = " << n;
    EXPECT_NEAR(double(all.m_in) / all.draws, 0.95, 0.02) << "m coverage, N = " << n;
    EXPECT_NEAR(all.sum_unbiased / all.draws, 1.0, 4 * all.se_unbiased(ref)) << "unbiased m, N = " << n;
    EXPECT_NEAR(double(all.reject) / all.draws, 0.05, 0.012) << "AD level, N = " << n;
  }
}

TEST(WeibullAnalysis, ProfileLikelihoodCoverageIsAsymptotic) {
  // The alternative interval: measured, not the default. 1000 samples per N with m = 8.
  const int draws = 1000;
  std::printf("  N    LR cover sigma0  LR cover m\n");
  std::uint64_t seed = 5000;
  for (int n : {10, 30, 100}) {
    std::mt19937_64 g(++seed);
    int s_in = 0, m_in = 0;
    for (int k = 0; k < draws; ++k) {
      const WeibullProfileIntervals p = weibull_profile_intervals(draw_weibull(static_cast<std::size_t>(n), 1.0, 8.0, g));
      m_in += p.m_ci[0] <= 8.0 && 8.0 <= p.m_ci[1];
      s_in += p.sigma0_ci[0] <= 1.0 && 1.0 <= p.sigma0_ci[1];
    }
    std::printf("  %-4d %.3f            %.3f\n", n, double(s_in) / draws, double(m_in) / draws);
    EXPECT_NEAR(double(s_in) / draws, 0.95, n >= 30 ? 0.03 : 0.05) << "N = " << n;
    EXPECT_NEAR(double(m_in) / draws, 0.95, n >= 30 ? 0.03 : 0.05) << "N = " << n;
  }
}

TEST(WeibullAnalysis, AndersonDarlingRejectsBimodalStrengths) {
  // Two flaw populations: half the replicas from Weibull(1, 20), half from Weibull(r, 20), a
  // step in the probability plot. Measured power at 5 % over 500 samples (printed); required:
  // r = 1.6 (clearly bimodal): >= 75 % at N = 10 (85 % over 16000 samples), >= 99 % from
  // N = 30; r = 1.3: >= 85 % at N = 30, >= 99 % at N = 100. True-Weibull samples are
  // rejected ~5 % (test above).
  std::printf("  N    AD power r = 1.3  r = 1.6   (half Weibull(1, 20), half Weibull(r, 20))\n");
  std::uint64_t seed = 9000;
  for (int n : {10, 30, 100}) {
    const WeibullReference ref = weibull_reference(n);
    double power[2] = {0.0, 0.0};
    for (int k = 0; k < 2; ++k) {
      const double r = k == 0 ? 1.3 : 1.6;
      std::mt19937_64 g(++seed);
      const int draws = 500;
      int reject = 0;
      for (int d = 0; d < draws; ++d) {
        std::vector<double> s = draw_weibull(static_cast<std::size_t>(n / 2), 1.0, 20.0, g);
        const std::vector<double> t = draw_weibull(static_cast<std::size_t>(n - n / 2), r, 20.0, g);
        s.insert(s.end(), t.begin(), t.end());
        const WeibullAnalysis a = analyse_weibull(s, ref);
        reject += a.goodness_of_fit.reject;
        if (a.goodness_of_fit.reject) {
          EXPECT_FALSE(a.warnings.empty());
        }
      }
      power[k] = double(reject) / draws;
    }
    std::printf("  %-4d %.3f             %.3f\n", n, power[0], power[1]);
    EXPECT_GE(power[1], n >= 30 ? 0.99 : 0.75) << "N = " << n;
    if (n >= 30) {
      EXPECT_GE(power[0], n >= 100 ? 0.99 : 0.85) << "N = " << n;
    }
  }
}

TEST(WeibullAnalysis, DISABLED_PrecisionTable) {
  // The table of docs/STATISTICS.md (about a minute): 3 seeds x 100000 samples per N.
  //   powdem_unit_tests --gtest_also_run_disabled_tests --gtest_filter='*PrecisionTable'
  std::printf("  N    b_N (sd over seeds)  Hirose  Ross    m^/m 2.5%%  97.5%%   t 2.5%%   97.5%%    A*^2 90%%  95%%    99%%\n");
  for (int n : {5, 10, 20, 30, 50, 100}) {
    double b[3], v[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int k = 0; k < 3; ++k) {
      WeibullOptions o;
      o.samples = 100000;
      o.seed = static_cast<std::uint64_t>(k + 1);
      const WeibullReference r = weibull_reference(n, o);
      auto q = [](const std::vector<double>& x, double p) { return x[static_cast<std::size_t>(p * double(x.size() - 1))]; };
      b[k] = 1.0 / r.mean_m_ratio;
      const double w[7] = {q(r.m_ratio, 0.025), q(r.m_ratio, 0.975), q(r.scale_t, 0.025), q(r.scale_t, 0.975),
                           q(r.ad_star, 0.90), q(r.ad_star, 0.95), q(r.ad_star, 0.99)};
      for (int i = 0; i < 7; ++i) v[i] += w[i] / 3.0;
    }
    const double mb = (b[0] + b[1] + b[2]) / 3.0;
    const double sb = std::sqrt(((b[0] - mb) * (b[0] - mb) + (b[1] - mb) * (b[1] - mb) + (b[2] - mb) * (b[2] - mb)) / 2.0);
    std::printf("  %-4d %.4f (%.4f)      %.4f  %.4f  %.4f     %.4f   %+.4f  %+.4f   %.3f     %.3f  %.3f\n", n, mb, sb,
                1.0 / hirose_mean_ratio(n), 1.0 / ross_mean_ratio(n), v[0], v[1], v[2], v[3], v[4], v[5], v[6]);
  }
}
