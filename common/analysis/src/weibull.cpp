#include "powdem/analysis/weibull.hpp"

#include "weibull_core.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace powdem::analysis {

namespace {
void check(const std::vector<double>& s, const char* who) { detail::check_strengths(s, who); }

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
  // Newton from the regression slope (weibull_core.cpp: the solver every fit here shares).
  const detail::MleLog fit = detail::weibull_mle_log(x, ls.m);
  const double m = fit.m, ln_sigma0 = fit.ln_sigma0;
  return WeibullFit{static_cast<int>(x.size()), std::exp(ln_sigma0), m, r_squared(x, y, -m * ln_sigma0, m)};
}

}  // namespace powdem::analysis
