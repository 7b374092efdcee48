#include "powdem/analysis/weibull_analysis.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "powdem/analysis/weibull.hpp"
#include "powdem/analysis/weibull_profile.hpp"
#include "weibull_core.hpp"

namespace powdem::analysis {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void check_options(const WeibullOptions& o) {
  if (!(o.confidence > 0.0 && o.confidence < 1.0)) throw std::invalid_argument("analyse_weibull: confidence must be in (0, 1)");
  if (!(o.alpha > 0.0 && o.alpha < 1.0)) throw std::invalid_argument("analyse_weibull: alpha must be in (0, 1)");
  if (o.min_replicas < 2) throw std::invalid_argument("analyse_weibull: min_replicas must be >= 2");
  if (o.samples < 1000) throw std::invalid_argument("analyse_weibull: samples must be >= 1000");
}

double modified_ad(double a2, std::size_t n) { return a2 * (1.0 + 0.2 / std::sqrt(static_cast<double>(n))); }

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}
}  // namespace

double anderson_darling_critical_stephens(double alpha) {
  // Stephens, "Goodness of fit for the extreme value distribution", Biometrika 64 (1977) 583,
  // case of both parameters estimated, for A^2 (1 + 0.2/sqrt n).
  static constexpr std::array<std::array<double, 2>, 5> table{
      {{0.25, 0.474}, {0.10, 0.637}, {0.05, 0.757}, {0.025, 0.877}, {0.01, 1.038}}};
  for (const auto& [a, c] : table) {
    if (std::abs(alpha - a) < 1e-12) return c;
  }
  return kNaN;
}

WeibullReference weibull_reference(int n, const WeibullOptions& options) {
  if (n < 2) throw std::invalid_argument("weibull_reference: need n >= 2");
  if (options.samples < 1000) throw std::invalid_argument("weibull_reference: samples must be >= 1000");
  WeibullReference r;
  r.n = n;
  r.samples = options.samples;
  r.seed = options.seed;
  const auto b = static_cast<std::size_t>(options.samples);
  r.m_ratio.resize(b);
  r.scale_t.resize(b);
  r.ad_star.resize(b);
  std::mt19937_64 g(options.seed);
  std::vector<double> ln_s(static_cast<std::size_t>(n));
  for (std::size_t k = 0; k < b; ++k) {
    // Standard Weibull (sigma_0 = m = 1) = unit exponential: s = -ln(1 - u).
    for (double& v : ln_s) v = std::log(-std::log1p(-detail::uniform_open01(g)));
    std::sort(ln_s.begin(), ln_s.end());
    const detail::MleLog f = detail::weibull_mle_log(ln_s, 1.0);
    r.m_ratio[k] = f.m;                // m^ / m with m = 1
    r.scale_t[k] = f.m * f.ln_sigma0;  // m^ ln(sigma_0^ / sigma_0) with sigma_0 = 1
    r.ad_star[k] = modified_ad(detail::anderson_darling_sorted(ln_s, f.m, f.ln_sigma0), ln_s.size());
  }
  double sum = 0.0, sum2 = 0.0;
  for (double v : r.m_ratio) sum += v;
  r.mean_m_ratio = sum / static_cast<double>(b);
  for (double v : r.m_ratio) sum2 += (v - r.mean_m_ratio) * (v - r.mean_m_ratio);
  r.m_ratio_sd = std::sqrt(sum2 / static_cast<double>(b - 1));
  std::sort(r.m_ratio.begin(), r.m_ratio.end());
  std::sort(r.scale_t.begin(), r.scale_t.end());
  std::sort(r.ad_star.begin(), r.ad_star.end());
  return r;
}

double anderson_darling_weibull(std::vector<double> s, double sigma0, double m) {
  detail::check_strengths(s, "anderson_darling_weibull");
  if (!(sigma0 > 0.0) || !(m > 0.0)) throw std::invalid_argument("anderson_darling_weibull: sigma0 and m must be positive");
  std::vector<double> ln_s(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) ln_s[i] = std::log(s[i]);
  std::sort(ln_s.begin(), ln_s.end());
  return detail::anderson_darling_sorted(ln_s, m, std::log(sigma0));
}

namespace {
// Everything that does not need the simulated reference.
WeibullAnalysis point_estimates(const std::vector<double>& s, std::vector<double>& ln_s, const WeibullOptions& o) {
  WeibullAnalysis a{};
  a.n = static_cast<int>(s.size());
  const WeibullFit ls = fit_weibull(s);
  a.least_squares = {ls.sigma0, ls.m, ls.r2};
  ln_s.resize(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) ln_s[i] = std::log(s[i]);
  std::sort(ln_s.begin(), ln_s.end());
  const detail::MleLog f = detail::weibull_mle_log(ln_s, ls.m);
  a.mle = WeibullMle{std::exp(f.ln_sigma0), f.m, kNaN, kNaN, {kNaN, kNaN}, {kNaN, kNaN}, o.confidence, "maximum likelihood"};
  const double a2 = detail::anderson_darling_sorted(ln_s, f.m, f.ln_sigma0);
  a.goodness_of_fit = WeibullGoodnessOfFit{"anderson-darling", a2, modified_ad(a2, s.size()), kNaN, o.alpha, kNaN,
                                           anderson_darling_critical_stephens(o.alpha), false};
  a.enough = a.n >= o.min_replicas;
  return a;
}
}  // namespace

WeibullAnalysis analyse_weibull(std::vector<double> strengths, const WeibullOptions& options) {
  detail::check_strengths(strengths, "analyse_weibull");
  check_options(options);
  if (static_cast<int>(strengths.size()) < options.min_replicas) {
    // No simulation needed: analyse_weibull(s, ref, o) only reports the point estimates.
    WeibullReference none;
    none.n = static_cast<int>(strengths.size());
    return analyse_weibull(std::move(strengths), none, options);
  }
  const WeibullReference ref = weibull_reference(static_cast<int>(strengths.size()), options);
  return analyse_weibull(std::move(strengths), ref, options);
}

WeibullAnalysis analyse_weibull(std::vector<double> s, const WeibullReference& ref, const WeibullOptions& o) {
  detail::check_strengths(s, "analyse_weibull");
  check_options(o);
  if (ref.n != static_cast<int>(s.size())) {
    throw std::invalid_argument("analyse_weibull: reference for n = " + std::to_string(ref.n) + " used on " +
                                std::to_string(s.size()) + " strengths");
  }
  std::vector<double> ln_s;
  WeibullAnalysis a = point_estimates(s, ln_s, o);
  if (!a.enough) {
    a.warnings.push_back("only " + std::to_string(a.n) + " strengths (fewer than " + std::to_string(o.min_replicas) +
                         "): point estimates only, no confidence intervals, unbiased m or goodness of fit");
    return a;
  }
  if (ref.m_ratio.empty()) throw std::invalid_argument("analyse_weibull: empty reference");
  WeibullMle& mle = a.mle;
  const double lo = 0.5 * (1.0 - o.confidence), hi = 1.0 - lo;

  // Unbiasing factor (ASTM C1239 defines b_N by E[b_N m^] = m): simulated with the intervals.
  mle.unbiasing_factor = 1.0 / ref.mean_m_ratio;
  mle.m_unbiased = mle.unbiasing_factor * mle.m;

  if (o.interval == WeibullInterval::pivotal_bootstrap) {
    // P(q_lo <= m^/m <= q_hi) = c  =>  m in [m^/q_hi, m^/q_lo];
    // P(t_lo <= m^ ln(sigma^/sigma) <= t_hi) = c  =>  sigma in [sigma^ e^(-t_hi/m^), sigma^ e^(-t_lo/m^)].
    mle.m_ci = {mle.m / detail::sorted_quantile(ref.m_ratio, hi), mle.m / detail::sorted_quantile(ref.m_ratio, lo)};
    mle.sigma0_ci = {mle.sigma0 * std::exp(-detail::sorted_quantile(ref.scale_t, hi) / mle.m),
                     mle.sigma0 * std::exp(-detail::sorted_quantile(ref.scale_t, lo) / mle.m)};
    mle.method = "maximum likelihood; intervals from the pivotal quantities m^/m and m^ ln(sigma0^/sigma0) "
                 "(Thoman, Bain & Antle 1969; ASTM C1239), simulated by a parametric bootstrap of " +
                 std::to_string(ref.samples) + " samples, seed " + std::to_string(ref.seed);
  } else {
    const WeibullProfileIntervals p = weibull_profile_intervals(s, o.confidence);
    mle.m_ci = p.m_ci;
    mle.sigma0_ci = p.sigma0_ci;
    mle.method = "maximum likelihood; profile likelihood-ratio intervals (chi-square 1 dof, asymptotic)";
  }

  WeibullGoodnessOfFit& gof = a.goodness_of_fit;
  // p = (1 + #{A*^2_sim >= A*^2}) / (B + 1): never 0, exact in level for a Monte Carlo test.
  const auto ge = static_cast<double>(ref.ad_star.end() -
                                      std::lower_bound(ref.ad_star.begin(), ref.ad_star.end(), gof.statistic));
  gof.p_value = (1.0 + ge) / (static_cast<double>(ref.ad_star.size()) + 1.0);
  gof.critical_value = detail::sorted_quantile(ref.ad_star, 1.0 - o.alpha);
  gof.reject = gof.p_value < o.alpha;
  if (gof.reject) {
    a.warnings.push_back("Anderson-Darling rejects the two-parameter Weibull law (A*^2 = " + fmt(gof.statistic) +
                         ", p = " + fmt(gof.p_value) + " < " + fmt(o.alpha) +
                         "): the intervals and the unbiased m assume it");
  }
  return a;
}

}  // namespace powdem::analysis
