#include "powdem/analysis/weibull.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace powdem::analysis {

namespace {
void check(const std::vector<double>& s, const char* who) {
  if (s.size() < 2) throw std::invalid_argument(std::string(who) + ": need at least 2 strengths");
  for (double v : s) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw std::invalid_argument(std::string(who) + ": strength " + std::to_string(v) + " is not positive and finite");
    }
  }
  if (std::all_of(s.begin(), s.end(), [&](double v) { return v == s.front(); })) {
    throw std::invalid_argument(std::string(who) + ": all strengths are equal, no Weibull slope");
  }
}

// r2 of the probability plot (x_i = ln s_i sorted, y_i from Eq. 9) against the line y = a + b x.
double r_squared(const std::vector<double>& x, const std::vector<double>& y, double a, double b) {
  double ybar = 0.0;
  for (double v : y) ybar += v;
  ybar /= static_cast<double>(y.size());
  double ss_res = 0.0, ss_tot = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double e = y[i] - (a + b * x[i]);
    ss_res += e * e;
    ss_tot += (y[i] - ybar) * (y[i] - ybar);
  }
  return ss_tot > 0.0 ? 1.0 - ss_res / ss_tot : 1.0;
}

void plot_points(std::vector<double>& s, std::vector<double>& x, std::vector<double>& y) {
  std::sort(s.begin(), s.end());
  const std::vector<double> pf = weibull_ranks(static_cast<int>(s.size()));
  x.resize(s.size());
  y.resize(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    x[i] = std::log(s[i]);
    y[i] = std::log(-std::log1p(-pf[i]));
  }
}
}  // namespace

std::vector<double> weibull_ranks(int n) {
  std::vector<double> p(static_cast<std::size_t>(std::max(n, 0)));
  for (int i = 1; i <= n; ++i) p[static_cast<std::size_t>(i - 1)] = (i - 0.3) / (n + 0.4);
  return p;
}

double weibull_cdf(double sigma, double sigma0, double m) {
  if (sigma <= 0.0) return 0.0;
  return -std::expm1(-std::pow(sigma / sigma0, m));
}

WeibullFit fit_weibull(std::vector<double> s) {
  check(s, "fit_weibull");
  std::vector<double> x, y;
  plot_points(s, x, y);
  const double n = static_cast<double>(x.size());
  double xbar = 0.0, ybar = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    xbar += x[i];
    ybar += y[i];
  }
  xbar /= n;
  ybar /= n;
  double sxx = 0.0, sxy = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxx += (x[i] - xbar) * (x[i] - xbar);
    sxy += (x[i] - xbar) * (y[i] - ybar);
  }
  const double m = sxy / sxx;
  const double intercept = ybar - m * xbar;
  return WeibullFit{static_cast<int>(x.size()), std::exp(-intercept / m), m, r_squared(x, y, intercept, m)};
}

WeibullFit fit_weibull_mle(std::vector<double> s) {
  check(s, "fit_weibull_mle");
  const WeibullFit ls = fit_weibull(s);
  std::vector<double> x, y;
  plot_points(s, x, y);
  const double n = static_cast<double>(x.size());
  // Centre ln s on its mean: s^m then stays near 1 whatever the units (no overflow for MPa or Pa).
  double xbar = 0.0;
  for (double v : x) xbar += v;
  xbar /= n;
  std::vector<double> u(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) u[i] = x[i] - xbar;
  // g(m) = S1/S0 - 1/m - mean(u) with mean(u) = 0; g is increasing in m (g' = var_w(u) + 1/m^2).
  auto eval = [&](double m, double& g, double& dg) {
    const double umax = *std::max_element(u.begin(), u.end());
    double s0 = 0.0, s1 = 0.0, s2 = 0.0;
    for (double v : u) {
      const double w = std::exp(m * (v - umax));  // scaled by exp(-m umax): cancels in ratios
      s0 += w;
      s1 += w * v;
      s2 += w * v * v;
    }
    const double mu1 = s1 / s0;
    g = mu1 - 1.0 / m;
    dg = s2 / s0 - mu1 * mu1 + 1.0 / (m * m);
  };
  double lo = 1e-6, hi = 1e6;  // g(lo) < 0 < g(hi) for non-degenerate data
  double m = (ls.m > lo && ls.m < hi) ? ls.m : 1.0;
  for (int it = 0; it < 200; ++it) {
    double g = 0.0, dg = 0.0;
    eval(m, g, dg);
    if (g > 0.0) hi = m; else lo = m;
    double next = m - g / dg;
    if (!(next > lo && next < hi)) next = 0.5 * (lo + hi);
    if (std::abs(next - m) <= 1e-13 * m) {
      m = next;
      break;
    }
    m = next;
  }
  const double umax = *std::max_element(u.begin(), u.end());
  double s0 = 0.0;
  for (double v : u) s0 += std::exp(m * (v - umax));
  // ln sigma_0 = xbar + umax + ln(mean exp(m (u - umax))) / m
  const double ln_sigma0 = xbar + umax + std::log(s0 / n) / m;
  return WeibullFit{static_cast<int>(x.size()), std::exp(ln_sigma0), m, r_squared(x, y, -m * ln_sigma0, m)};
}

}  // namespace powdem::analysis
