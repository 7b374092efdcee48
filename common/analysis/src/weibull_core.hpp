#pragma once
// Internal numerics shared by the Weibull fits (not installed with the public headers).
#include <cstdint>
#include <random>
#include <span>
#include <vector>

namespace powdem::analysis::detail {

// Throws std::invalid_argument naming `who` for fewer than 2 strengths, a non-positive or
// non-finite strength, or strengths that are all equal (no Weibull slope).
void check_strengths(const std::vector<double>& s, const char* who);

// Maximum-likelihood estimates of a two-parameter Weibull law from the logarithms of the
// strengths: m solves g(m) = sum s^m ln s / sum s^m - 1/m - mean(ln s) = 0 (g increases with m),
// by Newton steps kept inside a bisection bracket, with ln s centred on its mean and the weights
// scaled by exp(-m max u) so that s^m never overflows whatever the units;
// ln sigma_0 = ln (mean s^m) / m. m_start > 0 is the first Newton iterate.
struct MleLog {
  double m;
  double ln_sigma0;
};
MleLog weibull_mle_log(std::span<const double> ln_s, double m_start);

// Anderson-Darling A^2 of sorted ln s against the Weibull law (m, ln sigma_0):
//   A^2 = -n - (1/n) sum_i (2i - 1) [ln z_i + ln(1 - z_(n+1-i))],  z_i = F(s_(i)).
// ln(1 - z) = -(s/sigma_0)^m exactly and ln z = ln(-expm1(-(s/sigma_0)^m)): no cancellation
// in either tail.
double anderson_darling_sorted(std::span<const double> ln_s_sorted, double m, double ln_sigma0);

// A uniform deviate in (0, 1) from the top 53 bits of a 64-bit Mersenne twister, whose output
// sequence (unlike std::uniform_real_distribution) is fixed by the C++ standard: the same seed
// gives the same simulation on every compiler.
inline double uniform_open01(std::mt19937_64& g) { return (static_cast<double>(g() >> 11) + 0.5) * 0x1.0p-53; }

// Type-7 (linear interpolation) sample quantile of sorted values, 0 <= p <= 1.
double sorted_quantile(const std::vector<double>& sorted, double p);

}  // namespace powdem::analysis::detail
