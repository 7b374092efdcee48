#include "weibull_core.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace powdem::analysis::detail {

void check_strengths(const std::vector<double>& s, const char* who) {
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

MleLog weibull_mle_log(std::span<const double> ln_s, double m_start) {
  const std::size_t n = ln_s.size();
  double xbar = 0.0;
  for (double v : ln_s) xbar += v;
  xbar /= static_cast<double>(n);
  double umax = -std::numeric_limits<double>::infinity();
  for (double v : ln_s) umax = std::max(umax, v - xbar);
  // g(m) = S1/S0 - 1/m with u = ln s - mean: g' = var_w(u) + 1/m^2 > 0.
  auto eval = [&](double m, double& g, double& dg, double& s0) {
    double s1 = 0.0, s2 = 0.0;
    s0 = 0.0;
    for (double v : ln_s) {
      const double u = v - xbar;
      const double w = std::exp(m * (u - umax));  // scaled by exp(-m umax): cancels in the ratios
      s0 += w;
      s1 += w * u;
      s2 += w * u * u;
    }
    const double mu1 = s1 / s0;
    g = mu1 - 1.0 / m;
    dg = s2 / s0 - mu1 * mu1 + 1.0 / (m * m);
  };
  double lo = 0.0, hi = std::numeric_limits<double>::infinity();  // g(0+) < 0; g > 0 for large m
  double m = (m_start > 0.0 && std::isfinite(m_start)) ? m_start : 1.0;
  double g = 0.0, dg = 0.0, s0 = 0.0;
  for (int it = 0; it < 300; ++it) {
    eval(m, g, dg, s0);
    if (g > 0.0) hi = m; else lo = m;
    double next = m - g / dg;
    if (!(next > lo && next < hi)) next = std::isfinite(hi) ? 0.5 * (lo + hi) : 2.0 * m;
    if (std::abs(next - m) <= 1e-13 * m) {
      m = next;
      break;
    }
    m = next;
  }
  eval(m, g, dg, s0);
  // ln sigma_0 = xbar + umax + ln(mean exp(m (u - umax))) / m
  return MleLog{m, xbar + umax + std::log(s0 / static_cast<double>(n)) / m};
}

double anderson_darling_sorted(std::span<const double> ln_s_sorted, double m, double ln_sigma0) {
  const std::size_t n = ln_s_sorted.size();
  double sum = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    const double w_lo = std::exp(m * (ln_s_sorted[i] - ln_sigma0));          // -ln(1 - z_(i))
    const double w_hi = std::exp(m * (ln_s_sorted[n - 1 - i] - ln_sigma0));  // -ln(1 - z_(n+1-i))
    const double ln_z = std::log(-std::expm1(-w_lo));
    sum += static_cast<double>(2 * i + 1) * (ln_z - w_hi);
  }
  return -static_cast<double>(n) - sum / static_cast<double>(n);
}

double sorted_quantile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return std::numeric_limits<double>::quiet_NaN();
  const double h = std::clamp(p, 0.0, 1.0) * static_cast<double>(sorted.size() - 1);
  const std::size_t i = static_cast<std::size_t>(std::floor(h));
  if (i + 1 >= sorted.size()) return sorted.back();
  return sorted[i] + (h - static_cast<double>(i)) * (sorted[i + 1] - sorted[i]);
}

}  // namespace powdem::analysis::detail
