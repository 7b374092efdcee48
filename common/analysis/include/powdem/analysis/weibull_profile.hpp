#pragma once
// Profile likelihood-ratio intervals for the two-parameter Weibull law (the alternative to the
// pivotal bootstrap of weibull_analysis.hpp; docs/STATISTICS.md compares their coverage).
// With l(m, sigma_0) the log-likelihood and l^ its maximum, the interval on m is
//   { m : 2 [l^ - max_sigma0 l(m, sigma_0)] <= chi2_1(c) },  chi2_1(c) = z_((1+c)/2)^2,
// and likewise on sigma_0 with m profiled out (Meeker & Escobar, Statistical Methods for
// Reliability Data, Wiley 1998, Ch. 8). For fixed m the best sigma_0 is (mean s^m)^(1/m), so
//   l_p(m) = N ln m - N ln(mean s^m) + (m - 1) sum ln s - N,
// concave in m; for fixed sigma_0, l is concave in m and its maximum is found by Newton.
// Asymptotic: the coverage falls short of c for small N (measured in docs/STATISTICS.md).
#include <array>
#include <vector>

namespace powdem::analysis {

struct WeibullProfileIntervals {
  double sigma0, m;                 // the maximum-likelihood estimates
  std::array<double, 2> sigma0_ci;  // {lower, upper}
  std::array<double, 2> m_ci;
};

// Throws std::invalid_argument as fit_weibull_mle does, or for confidence outside (0, 1).
WeibullProfileIntervals weibull_profile_intervals(std::vector<double> strengths, double confidence = 0.95);

}  // namespace powdem::analysis
