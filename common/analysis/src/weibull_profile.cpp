#include "powdem/analysis/weibull_profile.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "powdem/analysis/stats_special.hpp"
#include "weibull_core.hpp"

namespace powdem::analysis {

namespace {
// Root of f on [a, b] with f(a) < 0 < f(b) (either order of a, b), Illinois variant of
// regula falsi: superlinear, and never leaves the bracket (a bisection step wherever f
// overflowed at an end).
template <class F>
double illinois(F f, double a, double b, double fa, double fb) {
  int side = 0;
  for (int it = 0; it < 200; ++it) {
    const double c = std::isfinite(fa) && std::isfinite(fb) ? (a * fb - b * fa) / (fb - fa) : 0.5 * (a + b);
    const double fc = f(c);
    if (fc == 0.0 || std::abs(b - a) <= 1e-14 * (std::abs(a) + std::abs(b))) return c;
    if ((fc < 0.0) == (fa < 0.0)) {
      a = c;
      fa = fc;
      if (side == -1) fb *= 0.5;
      side = -1;
    } else {
      b = c;
      fb = fc;
      if (side == 1) fa *= 0.5;
      side = 1;
    }
  }
  return std::isfinite(fa) && std::isfinite(fb) ? (a * fb - b * fa) / (fb - fa) : 0.5 * (a + b);
}

// Outward from x0 (where f < 0) in steps doubling from `step` until f >= 0 (or NaN past the
// ends of the representable: then the bound is NaN); the bracket end is returned in x, fx.
template <class F>
bool bracket(F f, double x0, double step, double& x, double& fx) {
  for (int it = 0; it < 64; ++it, step *= 2.0) {
    x = x0 + step;
    fx = f(x);
    if (std::isnan(fx)) return false;
    if (fx >= 0.0) return true;
  }
  return false;
}

// Log-likelihood in centred logs: u_i = ln s_i - mean ln s, theta = ln sigma_0 - mean ln s:
//   l(m, theta) = N ln m - N m theta - sum exp(m (u_i - theta))   (+ a constant).
struct Loglik {
  std::vector<double> u;
  double umax;
  double n;

  // K(m) = ln mean exp(m u), evaluated without overflow.
  double cgf(double m) const {
    double s = 0.0;
    for (double v : u) s += std::exp(m * (v - umax));
    return m * umax + std::log(s / n);
  }
  // Profile over theta: l_p(m) = N ln m - N K(m) - N.
  double profile_m(double m) const { return n * std::log(m) - n * cgf(m) - n; }
  // Profile over m at fixed theta: Newton on phi'(m) = 0, phi concave; m_guess is updated.
  double profile_theta(double theta, double& m_guess) const {
    auto derivs = [&](double m, double& d1, double& d2) {
      double s1 = 0.0, s2 = 0.0;
      for (double v : u) {
        const double e = std::exp(m * (v - theta));
        s1 += (v - theta) * e;
        s2 += (v - theta) * (v - theta) * e;
      }
      d1 = n / m - n * theta - s1;
      d2 = -n / (m * m) - s2;
    };
    double lo = 0.0, hi = std::numeric_limits<double>::infinity(), m = m_guess;
    for (int it = 0; it < 200; ++it) {
      double d1 = 0.0, d2 = 0.0;
      derivs(m, d1, d2);
      if (d1 > 0.0) lo = m; else hi = m;
      double next = m - d1 / d2;
      if (!(next > lo && next < hi)) next = std::isfinite(hi) ? 0.5 * (lo + hi) : 2.0 * m;
      if (std::abs(next - m) <= 1e-13 * m) {
        m = next;
        break;
      }
      m = next;
    }
    m_guess = m;
    double s = 0.0;
    for (double v : u) s += std::exp(m * (v - theta));
    return n * std::log(m) - n * m * theta - s;
  }
};
}  // namespace

WeibullProfileIntervals weibull_profile_intervals(std::vector<double> s, double confidence) {
  detail::check_strengths(s, "weibull_profile_intervals");
  if (!(confidence > 0.0 && confidence < 1.0)) {
    throw std::invalid_argument("weibull_profile_intervals: confidence must be in (0, 1)");
  }
  const double z = normal_quantile(0.5 * (1.0 + confidence));
  const double crit = z * z;  // chi-square quantile, 1 degree of freedom

  std::vector<double> ln_s(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) ln_s[i] = std::log(s[i]);
  const detail::MleLog f = detail::weibull_mle_log(ln_s, 1.0);
  Loglik L;
  L.n = static_cast<double>(s.size());
  double xbar = 0.0;
  for (double v : ln_s) xbar += v;
  xbar /= L.n;
  L.u.resize(ln_s.size());
  for (std::size_t i = 0; i < ln_s.size(); ++i) L.u[i] = ln_s[i] - xbar;
  L.umax = *std::max_element(L.u.begin(), L.u.end());
  const double m_hat = f.m, theta_hat = f.ln_sigma0 - xbar;
  const double l_hat = L.n * std::log(m_hat) - L.n * m_hat * theta_hat - L.n;

  WeibullProfileIntervals r{std::exp(f.ln_sigma0), m_hat, {}, {}};

  // m: D(m) = 2 (l^ - l_p(m)) - crit, searched in ln m on each side of m^.
  auto dm = [&](double lnm) { return 2.0 * (l_hat - L.profile_m(std::exp(lnm))) - crit; };
  const double lnm_hat = std::log(m_hat);
  const double dm0 = dm(lnm_hat);  // = -crit up to rounding
  for (int side : {-1, 1}) {
    double x = 0.0, fx = 0.0;
    const double root = bracket(dm, lnm_hat, side * 1.5 / std::sqrt(L.n), x, fx)
                            ? std::exp(illinois(dm, lnm_hat, x, dm0, fx))
                            : std::nan("");
    (side < 0 ? r.m_ci[0] : r.m_ci[1]) = root;
  }

  // sigma_0: D(theta) = 2 (l^ - max_m l(m, theta)) - crit, steps of ~ the asymptotic
  // standard error of ln sigma_0^, 1.05 / (m^ sqrt N).
  double m_warm = m_hat;
  auto dt = [&](double theta) { return 2.0 * (l_hat - L.profile_theta(theta, m_warm)) - crit; };
  const double dt0 = dt(theta_hat);
  for (int side : {-1, 1}) {
    m_warm = m_hat;
    double x = 0.0, fx = 0.0;
    const bool found = bracket(dt, theta_hat, side * 1.05 / (m_hat * std::sqrt(L.n)), x, fx);
    m_warm = m_hat;
    const double root = found ? illinois(dt, theta_hat, x, dt0, fx) : std::nan("");
    (side < 0 ? r.sigma0_ci[0] : r.sigma0_ci[1]) = std::exp(root + xbar);
  }
  return r;
}

}  // namespace powdem::analysis
