// Size scaling of sigma_0 across jobs (fit_size_scaling) and the distribution functions it uses.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "powdem/analysis/stats_special.hpp"
#include "powdem/analysis/weibull_analysis.hpp"
#include "powdem/analysis/weibull_scaling.hpp"

using namespace powdem::analysis;

namespace {
double uniform_open01(std::mt19937_64& g) { return (static_cast<double>(g() >> 11) + 0.5) * 0x1.0p-53; }
std::vector<double> draw_weibull(std::size_t n, double sigma0, double m, std::mt19937_64& g) {
  std::vector<double> s(n);
  for (auto& v : s) v = sigma0 * std::pow(-std::log1p(-uniform_open01(g)), 1.0 / m);
  return s;
}
constexpr double kZ975 = 1.9599639845400542355;
SizeScalingPoint point(double d, double sigma, double se, double rumpf = std::nan("")) {
  return SizeScalingPoint{d, sigma, {sigma * std::exp(-kZ975 * se), sigma * std::exp(kZ975 * se)}, 0.95, rumpf};
}
}  // namespace

TEST(StatsSpecial, QuantilesAndTails) {
  // Reference values: python3 + mpmath (40 digits): erfinv; the t density integrated; gammainc.
  EXPECT_NEAR(normal_quantile(0.975), 1.9599639845400542355, 1e-14);
  EXPECT_NEAR(normal_quantile(0.5), 0.0, 1e-15);
  EXPECT_NEAR(normal_quantile(1e-10), -6.3613409024040557, 1e-12);
  const std::pair<int, double> t975[] = {{1, 12.706204736174705}, {2, 4.3026527297494639}, {3, 3.1824463052837096},
                                         {4, 2.7764451051977944}, {5, 2.5705818356363155}, {10, 2.2281388519862747},
                                         {30, 2.0422724563012383}};
  for (const auto& [nu, t] : t975) {
    EXPECT_NEAR(student_t_quantile(0.975, nu), t, 1e-12 * t) << nu;
    EXPECT_NEAR(student_t_quantile(0.025, nu), -t, 1e-12 * t) << nu;
    EXPECT_NEAR(student_t_cdf(t, nu), 0.975, 1e-14) << nu;
  }
  const std::pair<int, double> q37[] = {{1, 0.054412467991601426}, {2, 0.15723716631362762}, {3, 0.29573403237527589},
                                        {4, 0.44812592399383871},  {7, 0.81361010954264129}, {10, 0.95986742580591131}};
  for (const auto& [k, q] : q37) EXPECT_NEAR(chi2_survival(3.7, k), q, 1e-14) << k;
  EXPECT_EQ(chi2_survival(0.0, 3), 1.0);
  EXPECT_THROW(normal_quantile(1.0), std::invalid_argument);
  EXPECT_THROW(student_t_quantile(0.5, 0), std::invalid_argument);
}

TEST(SizeScaling, HandExample) {
  // Three jobs, se of ln sigma0 = 0.05, 0.03, 0.08 (intervals sigma0 exp(+-1.96 se)).
  // python3 + mpmath, weighted least squares in closed form:
  //   n = 0.9877370402539103816, C = 0.69263280069876758494,
  //   n in [0.91209541146468325419, 1.063378669043137509], C in [0.18455686405158416101, 2.5994167113163017775],
  //   reference diameter 2.5802352957181400744e-8 m, sigma there 21666473.311347812404 Pa,
  //   chi2 = 17.793103485088344369 (1 dof), p = 2.4627428916171893705e-5;
  //   scaled by sqrt(chi2) with t(0.975, 1) = 12.706204736174704646: n in [-1.0807579914183281376, 3.0562320719261489008];
  //   Rumpf (unweighted): n = 0.99996686128234636178, C = 0.39989540989979887251.
  const std::vector<SizeScalingPoint> jobs{point(10e-9, 50e6, 0.05, 40e6), point(30e-9, 20e6, 0.03, 13.3e6),
                                           point(100e-9, 4.5e6, 0.08, 4e6)};
  const SizeScalingFit f = fit_size_scaling(jobs);
  EXPECT_EQ(f.jobs, 3);
  EXPECT_EQ(f.dof, 1);
  EXPECT_NEAR(f.law.exponent, 0.9877370402539103816, 1e-10);
  EXPECT_NEAR(f.law.prefactor, 0.69263280069876758494, 1e-10);
  EXPECT_NEAR(f.exponent_ci[0], 0.91209541146468325419, 1e-10);
  EXPECT_NEAR(f.exponent_ci[1], 1.063378669043137509, 1e-10);
  EXPECT_NEAR(f.prefactor_ci[0], 0.18455686405158416101, 1e-10);
  EXPECT_NEAR(f.prefactor_ci[1], 2.5994167113163017775, 1e-9);
  EXPECT_NEAR(f.reference_diameter, 2.5802352957181400744e-8, 1e-18);
  EXPECT_NEAR(f.sigma_at_reference, 21666473.311347812404, 1e-5);
  EXPECT_NEAR(f.chi2, 17.793103485088344369, 1e-9);
  EXPECT_NEAR(f.chi2_p_value, 2.4627428916171893705e-5, 1e-15);
  ASSERT_EQ(f.warnings.size(), 1u);  // chi2 far too large for the jobs' own uncertainty
  EXPECT_NE(f.warnings[0].find("scatter"), std::string::npos) << f.warnings[0];
  EXPECT_NEAR(power_law(f.law, 30e-9), f.law.prefactor * std::pow(30e-9, -f.law.exponent), 1e-3);
  ASSERT_TRUE(f.has_rumpf);
  EXPECT_NEAR(f.rumpf.exponent, 0.99996686128234636178, 1e-10);
  EXPECT_NEAR(f.rumpf.prefactor, 0.39989540989979887251, 1e-10);
  EXPECT_NEAR(f.rumpf_ratio[1], 20e6 / 13.3e6, 1e-14);

  SizeScalingOptions o;
  o.scale_by_scatter = true;
  const SizeScalingFit s = fit_size_scaling(jobs, o);
  EXPECT_NEAR(s.law.exponent, f.law.exponent, 1e-14);
  EXPECT_NEAR(s.exponent_ci[0], -1.0807579914183281376, 1e-9);
  EXPECT_NEAR(s.exponent_ci[1], 3.0562320719261489008, 1e-9);
  EXPECT_TRUE(s.warnings.empty());
}

TEST(SizeScaling, ExactPowerLawAndRumpfLine) {
  // sigma0 = 0.1 d^-1.5 exactly: recovered to rounding, chi2 = 0; the Rumpf values follow d^-1
  // (agglomerates: D Z 2 pi gamma R / (pi (2R)^2) ~ 1/R) and are given on 3 of the 4 jobs.
  std::vector<SizeScalingPoint> jobs;
  const double ds[] = {10e-9, 20e-9, 50e-9, 100e-9};
  for (int j = 0; j < 4; ++j) {
    const double d = ds[j];
    jobs.push_back(point(d, 0.1 * std::pow(d, -1.5), 0.02 + 0.01 * j, j == 2 ? std::nan("") : 0.03 / d));
  }
  const SizeScalingFit f = fit_size_scaling(jobs);
  EXPECT_NEAR(f.law.exponent, 1.5, 1e-12);
  EXPECT_NEAR(f.law.prefactor, 0.1, 1e-11);
  EXPECT_NEAR(f.chi2, 0.0, 1e-18);
  EXPECT_NEAR(f.chi2_p_value, 1.0, 1e-12);
  EXPECT_LT(f.exponent_ci[0], 1.5);
  EXPECT_GT(f.exponent_ci[1], 1.5);
  EXPECT_TRUE(f.warnings.empty());
  ASSERT_TRUE(f.has_rumpf);
  EXPECT_NEAR(f.rumpf.exponent, 1.0, 1e-12);
  EXPECT_NEAR(f.rumpf.prefactor, 0.03, 1e-14);
  EXPECT_TRUE(std::isnan(f.rumpf_ratio[2]));
  EXPECT_NEAR(f.rumpf_ratio[0], jobs[0].sigma0 / (0.03 / 10e-9), 1e-12);

  // Two jobs: an exact line, with a warning; no Rumpf value: none fitted.
  const SizeScalingFit two = fit_size_scaling({point(10e-9, 3e7, 0.05), point(40e-9, 1e7, 0.05)});
  EXPECT_EQ(two.dof, 0);
  EXPECT_TRUE(std::isnan(two.chi2_p_value));
  EXPECT_NEAR(two.law.exponent, std::log(3.0) / std::log(4.0), 1e-12);
  EXPECT_EQ(two.warnings.size(), 1u);
  EXPECT_FALSE(two.has_rumpf);
}

TEST(SizeScaling, RejectsBadInput) {
  EXPECT_THROW(fit_size_scaling({point(10e-9, 3e7, 0.05)}), std::invalid_argument);
  EXPECT_THROW(fit_size_scaling({point(10e-9, 3e7, 0.05), point(10e-9, 2e7, 0.05)}), std::invalid_argument);
  SizeScalingPoint nan_ci = point(20e-9, 3e7, 0.05);
  nan_ci.sigma0_ci = {std::nan(""), std::nan("")};  // a job with too few replicas
  EXPECT_THROW(fit_size_scaling({point(10e-9, 3e7, 0.05), nan_ci}), std::invalid_argument);
  SizeScalingOptions o;
  o.scale_by_scatter = true;
  EXPECT_THROW(fit_size_scaling({point(10e-9, 3e7, 0.05), point(20e-9, 2e7, 0.05)}, o), std::invalid_argument);
  EXPECT_THROW(fit_size_scaling({point(-1.0, 3e7, 0.05), point(20e-9, 2e7, 0.05)}), std::invalid_argument);
}

TEST(SizeScaling, RecoversKnownExponentWithCoverage) {
  // 1000 simulated studies: 5 sizes (10-200 nm), 30 replicas each from Weibull(sigma0 = d^-1 Pa m,
  // m = 8), each job analysed by analyse_weibull; the 95 % interval on n must cover the true
  // n = 1 in 95 +- 3 % of the studies (both modes), and the mean of n^ be within 0.01 of 1.
  const double ds[] = {10e-9, 20e-9, 50e-9, 100e-9, 200e-9};
  const WeibullReference ref = weibull_reference(30);
  std::mt19937_64 g(77);
  const int studies = 1000;
  int in_known = 0, in_scaled = 0, warned = 0;
  double sum_n = 0.0, sum_w = 0.0, sum_ws = 0.0;
  SizeScalingOptions scaled;
  scaled.scale_by_scatter = true;
  for (int k = 0; k < studies; ++k) {
    std::vector<SizeScalingPoint> jobs;
    for (double d : ds) jobs.push_back(size_scaling_point(d, analyse_weibull(draw_weibull(30, 1.0 / d, 8.0, g), ref)));
    const SizeScalingFit f = fit_size_scaling(jobs), s = fit_size_scaling(jobs, scaled);
    in_known += f.exponent_ci[0] <= 1.0 && 1.0 <= f.exponent_ci[1];
    in_scaled += s.exponent_ci[0] <= 1.0 && 1.0 <= s.exponent_ci[1];
    warned += !f.warnings.empty();
    sum_n += f.law.exponent;
    sum_w += f.exponent_ci[1] - f.exponent_ci[0];
    sum_ws += s.exponent_ci[1] - s.exponent_ci[0];
  }
  std::printf("  size scaling, %d studies: mean n^ = %.4f; coverage %.3f (known se, mean width %.3f), "
              "%.3f (scaled by scatter, t 3 dof, mean width %.3f); chi2 warning in %.3f\n",
              studies, sum_n / studies, double(in_known) / studies, sum_w / studies, double(in_scaled) / studies,
              sum_ws / studies, double(warned) / studies);
  EXPECT_NEAR(sum_n / studies, 1.0, 0.01);
  EXPECT_NEAR(double(in_known) / studies, 0.95, 0.03);
  EXPECT_NEAR(double(in_scaled) / studies, 0.95, 0.03);
  EXPECT_NEAR(double(warned) / studies, 0.05, 0.03);  // the chi2 test's level
}
