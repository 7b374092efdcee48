#include "powdem/analysis/weibull_scaling.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "powdem/analysis/stats_special.hpp"
#include "powdem/analysis/weibull_analysis.hpp"

namespace powdem::analysis {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string fmt(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.3g", v);
  return b;
}

struct Line {
  double a, b;            // y = a + b x
  double xbar;            // weighted mean of x
  double sw, sxx;         // sum w, sum w (x - xbar)^2
  double ybar;
};

Line weighted_line(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& w) {
  Line l{};
  double sx = 0.0, sy = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    l.sw += w[i];
    sx += w[i] * x[i];
    sy += w[i] * y[i];
  }
  l.xbar = sx / l.sw;
  l.ybar = sy / l.sw;
  double sxy = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    l.sxx += w[i] * (x[i] - l.xbar) * (x[i] - l.xbar);
    sxy += w[i] * (x[i] - l.xbar) * (y[i] - l.ybar);
  }
  l.b = sxy / l.sxx;
  l.a = l.ybar - l.b * l.xbar;
  return l;
}
}  // namespace

double power_law(const PowerLaw& law, double diameter) { return law.prefactor * std::pow(diameter, -law.exponent); }

SizeScalingPoint size_scaling_point(double diameter, const WeibullAnalysis& a, double rumpf) {
  return SizeScalingPoint{diameter, a.mle.sigma0, a.mle.sigma0_ci, a.mle.confidence, rumpf};
}

SizeScalingFit fit_size_scaling(const std::vector<SizeScalingPoint>& jobs, const SizeScalingOptions& o) {
  if (!(o.confidence > 0.0 && o.confidence < 1.0)) throw std::invalid_argument("fit_size_scaling: confidence must be in (0, 1)");
  const std::size_t k = jobs.size();
  std::vector<double> x(k), y(k), w(k);
  for (std::size_t j = 0; j < k; ++j) {
    const SizeScalingPoint& p = jobs[j];
    const std::string at = "fit_size_scaling: job " + std::to_string(j) + ": ";
    if (!(p.diameter > 0.0) || !std::isfinite(p.diameter)) throw std::invalid_argument(at + "diameter must be positive");
    if (!(p.sigma0 > 0.0) || !std::isfinite(p.sigma0)) throw std::invalid_argument(at + "sigma0 must be positive");
    if (!(p.sigma0_ci[0] > 0.0 && p.sigma0_ci[0] < p.sigma0 && p.sigma0 < p.sigma0_ci[1] && std::isfinite(p.sigma0_ci[1]))) {
      throw std::invalid_argument(at + "sigma0_ci must be positive and contain sigma0 (too few replicas?)");
    }
    if (!(p.confidence > 0.0 && p.confidence < 1.0)) throw std::invalid_argument(at + "confidence must be in (0, 1)");
    const double se = std::log(p.sigma0_ci[1] / p.sigma0_ci[0]) / (2.0 * normal_quantile(0.5 * (1.0 + p.confidence)));
    x[j] = std::log(p.diameter);
    y[j] = std::log(p.sigma0);
    w[j] = 1.0 / (se * se);
  }
  std::vector<double> distinct = x;
  std::sort(distinct.begin(), distinct.end());
  const auto sizes = static_cast<std::size_t>(std::unique(distinct.begin(), distinct.end()) - distinct.begin());
  if (sizes < 2) throw std::invalid_argument("fit_size_scaling: need jobs at 2 or more diameters");
  if (o.scale_by_scatter && k < 3) throw std::invalid_argument("fit_size_scaling: scale_by_scatter needs 3 or more jobs");

  SizeScalingFit f{};
  f.jobs = static_cast<int>(k);
  f.confidence = o.confidence;
  const Line l = weighted_line(x, y, w);
  f.law = PowerLaw{std::exp(l.a), -l.b};
  f.chi2 = 0.0;
  for (std::size_t j = 0; j < k; ++j) f.chi2 += w[j] * (y[j] - l.a - l.b * x[j]) * (y[j] - l.a - l.b * x[j]);
  f.dof = static_cast<int>(k) - 2;
  f.chi2_p_value = f.dof > 0 ? chi2_survival(f.chi2, f.dof) : kNaN;

  // Var(b) = 1/Sxx, Var(a) = 1/Sw + xbar^2/Sxx, Var(ybar) = 1/Sw (uncorrelated with b).
  double scale = 1.0, q = normal_quantile(0.5 * (1.0 + o.confidence));
  if (o.scale_by_scatter) {
    scale = std::sqrt(f.chi2 / f.dof);
    q = student_t_quantile(0.5 * (1.0 + o.confidence), f.dof);
    f.method = "weighted least squares of ln sigma0 on ln(2R), weights 1/se^2 from each job's interval, "
               "scaled by sqrt(chi2/dof); Student t, " + std::to_string(f.dof) + " dof";
  } else {
    f.method = "weighted least squares of ln sigma0 on ln(2R), weights 1/se^2 from each job's interval "
               "taken as known; normal quantile";
  }
  const double se_b = scale * std::sqrt(1.0 / l.sxx);
  const double se_a = scale * std::sqrt(1.0 / l.sw + l.xbar * l.xbar / l.sxx);
  const double se_ref = scale * std::sqrt(1.0 / l.sw);
  f.exponent_ci = {-l.b - q * se_b, -l.b + q * se_b};
  f.prefactor_ci = {std::exp(l.a - q * se_a), std::exp(l.a + q * se_a)};
  f.reference_diameter = std::exp(l.xbar);
  f.sigma_at_reference = std::exp(l.ybar);
  f.sigma_at_reference_ci = {std::exp(l.ybar - q * se_ref), std::exp(l.ybar + q * se_ref)};

  if (f.dof == 0) {
    f.warnings.push_back("two jobs: the line passes through both points; nothing checks the power law");
  } else if (!o.scale_by_scatter && f.chi2_p_value < 0.05) {
    f.warnings.push_back("scatter about the power law exceeds the jobs' uncertainty (chi2 = " + fmt(f.chi2) + ", dof = " +
                         std::to_string(f.dof) + ", p = " + fmt(f.chi2_p_value) +
                         "): the interval on n is too narrow, or the law is not a single power (scale_by_scatter widens it)");
  }

  // Rumpf's prediction, unweighted (it has no sampling error): only where given.
  std::vector<double> rx, ry, rw;
  f.rumpf_ratio.assign(k, kNaN);
  for (std::size_t j = 0; j < k; ++j) {
    const double r = jobs[j].rumpf;
    if (r > 0.0 && std::isfinite(r)) {
      rx.push_back(x[j]);
      ry.push_back(std::log(r));
      rw.push_back(1.0);
      f.rumpf_ratio[j] = jobs[j].sigma0 / r;
    }
  }
  std::vector<double> rd = rx;
  std::sort(rd.begin(), rd.end());
  f.has_rumpf = rd.size() >= 2 && rd.front() != rd.back();
  if (f.has_rumpf) {
    const Line r = weighted_line(rx, ry, rw);
    f.rumpf = PowerLaw{std::exp(r.a), -r.b};
  } else {
    f.rumpf = PowerLaw{kNaN, kNaN};
  }
  return f;
}

}  // namespace powdem::analysis
