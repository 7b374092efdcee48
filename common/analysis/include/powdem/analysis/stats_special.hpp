#pragma once
// Distribution functions the Weibull and size-scaling statistics need (standard library only).
// Closed forms for integer degrees of freedom are enough here: the size-scaling fit has
// (jobs - 2) degrees of freedom.
namespace powdem::analysis {

// Standard normal quantile z_p (Phi(z_p) = p), 0 < p < 1: bisection on std::erfc to full
// double precision (called a few times per analysis, so speed does not matter).
double normal_quantile(double p);

// Student t with integer nu >= 1: P(T <= t) from Abramowitz & Stegun 26.7.3 (nu odd) and
// 26.7.4 (nu even), and its quantile by bisection.
double student_t_cdf(double t, int nu);
double student_t_quantile(double p, int nu);

// Chi-square survival function P(X >= x) for integer k >= 1 degrees of freedom
// (A&S 26.4.4 odd k, 26.4.5 even k, i.e. the Poisson-sum form of Q(k/2, x/2)).
double chi2_survival(double x, int k);

}  // namespace powdem::analysis
