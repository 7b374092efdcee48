#include "powdem/analysis/stats_special.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace powdem::analysis {

namespace {
void check_p(double p, const char* who) {
  if (!(p > 0.0 && p < 1.0)) throw std::invalid_argument(std::string(who) + ": probability must be in (0, 1)");
}

// Root of an increasing function f on [lo, hi] by bisection until the bracket stops shrinking.
template <class F>
double bisect_increasing(F f, double target, double lo, double hi) {
  for (int it = 0; it < 400; ++it) {
    const double mid = 0.5 * (lo + hi);
    if (mid <= lo || mid >= hi) break;
    if (f(mid) < target) lo = mid; else hi = mid;
  }
  return 0.5 * (lo + hi);
}
}  // namespace

double normal_quantile(double p) {
  check_p(p, "normal_quantile");
  // Phi(x) = erfc(-x / sqrt 2) / 2; |z| < 38.5 covers every p representable in (0, 1).
  return bisect_increasing([](double x) { return 0.5 * std::erfc(-x / std::numbers::sqrt2); }, p, -40.0, 40.0);
}

double student_t_cdf(double t, int nu) {
  if (nu < 1) throw std::invalid_argument("student_t_cdf: nu must be >= 1");
  if (std::isinf(t)) return t > 0 ? 1.0 : 0.0;
  // A(|t| | nu) = P(-|t| <= T <= |t|), theta = atan(|t| / sqrt nu).
  const double theta = std::atan(std::abs(t) / std::sqrt(static_cast<double>(nu)));
  const double s = std::sin(theta), c = std::cos(theta);
  double a = 0.0;
  if (nu % 2 == 1) {
    // 26.7.3: A = (2/pi) [theta + sin(theta) (cos + 2/3 cos^3 + ... + (2.4...(nu-3))/(1.3...(nu-2)) cos^(nu-2))]
    double sum = 0.0;
    if (nu > 1) {
      double term = c;
      sum = term;
      for (int k = 3; k <= nu - 2; k += 2) {
        term *= c * c * static_cast<double>(k - 1) / static_cast<double>(k);
        sum += term;
      }
    }
    a = 2.0 / std::numbers::pi * (theta + s * sum);
  } else {
    // 26.7.4: A = sin(theta) [1 + 1/2 cos^2 + (1.3)/(2.4) cos^4 + ... + (1.3...(nu-3))/(2.4...(nu-2)) cos^(nu-2)]
    double term = 1.0, sum = 1.0;
    for (int k = 2; k <= nu - 2; k += 2) {
      term *= c * c * static_cast<double>(k - 1) / static_cast<double>(k);
      sum += term;
    }
    a = s * sum;
  }
  return t >= 0 ? 0.5 + 0.5 * a : 0.5 - 0.5 * a;
}

double student_t_quantile(double p, int nu) {
  check_p(p, "student_t_quantile");
  if (nu < 1) throw std::invalid_argument("student_t_quantile: nu must be >= 1");
  if (p == 0.5) return 0.0;
  // Symmetric: solve for the upper tail and bracket by doubling (t_0.9999999, nu = 1, is ~3e6).
  const double q = p > 0.5 ? p : 1.0 - p;
  double hi = 1.0;
  while (student_t_cdf(hi, nu) < q && hi < 1e300) hi *= 2.0;
  const double t = bisect_increasing([nu](double x) { return student_t_cdf(x, nu); }, q, 0.0, hi);
  return p > 0.5 ? t : -t;
}

double chi2_survival(double x, int k) {
  if (k < 1) throw std::invalid_argument("chi2_survival: k must be >= 1");
  if (!(x > 0.0)) return 1.0;
  if (std::isinf(x)) return 0.0;
  const double h = 0.5 * x;
  if (k % 2 == 0) {
    // Q = exp(-h) sum_{i < k/2} h^i / i!
    double term = std::exp(-h), sum = term;
    for (int i = 1; i < k / 2; ++i) {
      term *= h / i;
      sum += term;
    }
    return sum;
  }
  // Q = erfc(sqrt h) + exp(-h) sum_{i=1}^{(k-1)/2} h^(i-1/2) / Gamma(i + 1/2)
  double sum = std::erfc(std::sqrt(h));
  double term = std::exp(-h) * std::sqrt(h) / (0.5 * std::sqrt(std::numbers::pi));  // i = 1: Gamma(3/2)
  for (int i = 1; i <= (k - 1) / 2; ++i) {
    sum += term;
    term *= h / (i + 0.5);
  }
  return sum;
}

}  // namespace powdem::analysis
