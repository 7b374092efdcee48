#pragma once
// Weibull statistics of strengths (Section 4 of the paper).
//   Eq. 9:  rank ascending, i = 1..N, P_f,i = (i - 0.3) / (N + 0.4)
//   Eq. 10: P_f = 1 - exp(-(sigma / sigma_0)^m)
// fit_weibull: least squares of y = ln(-ln(1 - P_f)) on x = ln(sigma); m is the slope,
// sigma_0 = exp(-intercept / m), r2 the coefficient of determination of that line.
// fit_weibull_mle: maximum likelihood, Newton (safeguarded by bisection) on
//   g(m) = sum s^m ln s / sum s^m - 1/m - mean(ln s) = 0,  sigma_0 = (mean s^m)^(1/m);
// its r2 is that of the probability plot against the MLE line y = m (x - ln sigma_0).
#include <vector>

namespace powdem::analysis {

struct WeibullFit {
  int n;
  double sigma0, m, r2;
};

// Failure probabilities of Eq. 9 for N ranked samples (i = 1..N).
std::vector<double> weibull_ranks(int n);

// Both throw std::invalid_argument for n < 2, a non-positive or non-finite strength, or
// strengths that are all equal (no slope).
WeibullFit fit_weibull(std::vector<double> strengths);
WeibullFit fit_weibull_mle(std::vector<double> strengths);

// Eq. 10.
double weibull_cdf(double sigma, double sigma0, double m);

}  // namespace powdem::analysis
