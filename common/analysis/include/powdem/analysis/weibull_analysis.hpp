#pragma once
// The Weibull analysis of one condition's replica strengths (docs/STATISTICS.md):
//  - the paper's median-rank regression (Eqs. 9-10, fit_weibull), kept for comparison;
//  - the headline: maximum-likelihood sigma_0 and m with confidence intervals from the pivotal
//    quantities m^/m and m^ ln(sigma_0^/sigma_0), whose distributions depend on N only
//    (Thoman, Bain & Antle, Technometrics 11 (1969) 445; the method of ASTM C1239 and
//    ISO 20501). Their quantiles are simulated here (a seeded parametric bootstrap from the
//    standard law sigma_0 = m = 1), so the interval is exact up to Monte Carlo error at any N;
//  - the unbiased modulus b_N m^, b_N = 1 / E[m^/m] from the same simulation (the definition
//    of the unbiasing factor tabulated in ASTM C1239);
//  - the Anderson-Darling test of the Weibull law with both parameters estimated: the modified
//    statistic A*^2 = A^2 (1 + 0.2/sqrt N) of Stephens, Biometrika 64 (1977) 583, with its
//    p-value from the same simulation (A^2 with ML estimates is itself pivotal).
// Deterministic for a given seed; standard library only.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace powdem::analysis {

enum class WeibullInterval {
  pivotal_bootstrap,  // default: exact coverage at any N up to Monte Carlo error
  likelihood_ratio,   // profile likelihood-ratio interval (asymptotic; weibull_profile.hpp)
};

struct WeibullOptions {
  double confidence = 0.95;   // two-sided level of both intervals
  double alpha = 0.05;        // level of the Anderson-Darling test
  int min_replicas = 5;       // below this: point estimates only, with a warning
  int samples = 10000;        // simulated samples of the pivotal quantities (>= 1000)
  std::uint64_t seed = 20100802;  // of the simulation (mt19937_64)
  WeibullInterval interval = WeibullInterval::pivotal_bootstrap;
};

// The simulated null distributions for one sample size N (sorted ascending), from `samples`
// samples of the standard Weibull law (sigma_0 = m = 1) fitted by maximum likelihood.
// Depends on (n, samples, seed) only: compute once per N and reuse it for many analyses.
struct WeibullReference {
  int n = 0;
  int samples = 0;
  std::uint64_t seed = 0;
  std::vector<double> m_ratio;    // m^ / m
  std::vector<double> scale_t;    // m^ ln(sigma_0^ / sigma_0)
  std::vector<double> ad_star;    // A*^2 = A^2 (1 + 0.2/sqrt n) against the fitted law
  double mean_m_ratio = 0.0;      // E[m^/m]; the unbiasing factor is b_N = 1 / mean_m_ratio
  double m_ratio_sd = 0.0;        // its standard deviation over the samples
};

// Throws std::invalid_argument for n < 2 or samples < 1000.
WeibullReference weibull_reference(int n, const WeibullOptions& options = {});

struct WeibullLeastSquares {  // Eqs. 9-10 (fit_weibull)
  double sigma0, m, r2;
};

struct WeibullMle {
  double sigma0, m;                 // maximum-likelihood estimates
  double m_unbiased;                // unbiasing_factor * m (NaN below min_replicas)
  double unbiasing_factor;          // b_N = 1 / E[m^/m] (NaN below min_replicas)
  std::array<double, 2> sigma0_ci;  // {lower, upper} (NaN below min_replicas)
  std::array<double, 2> m_ci;       // {lower, upper}, an interval on m (not on m_unbiased)
  double confidence;
  std::string method;               // how the intervals were obtained, with samples and seed
};

struct WeibullGoodnessOfFit {
  std::string test = "anderson-darling";
  double a2;                        // A^2 against the ML law
  double statistic;                 // A*^2 = A^2 (1 + 0.2/sqrt N) (Stephens 1977)
  double p_value;                   // P(A*^2 >= statistic | Weibull), simulated
  double alpha;
  double critical_value;            // simulated (1 - alpha) quantile of A*^2 for this N
  double critical_value_stephens;   // Stephens' (1977) asymptotic table, NaN if alpha is not
                                    // one of 0.25, 0.10, 0.05, 0.025, 0.01
  bool reject;                      // p_value < alpha
};

struct WeibullAnalysis {
  int n;
  bool enough;                      // n >= min_replicas: intervals, b_N and the test exist
  WeibullLeastSquares least_squares;
  WeibullMle mle;
  WeibullGoodnessOfFit goodness_of_fit;
  std::vector<std::string> warnings;  // a too-small sample, a rejected Weibull law, ...
};

// Throws std::invalid_argument as fit_weibull does (n < 2, a non-positive or non-finite
// strength, all strengths equal) and for options out of range.
WeibullAnalysis analyse_weibull(std::vector<double> strengths, const WeibullOptions& options = {});
// The same with a precomputed reference (reference.n must equal the number of strengths);
// the reference's samples and seed take precedence over those of options.
WeibullAnalysis analyse_weibull(std::vector<double> strengths, const WeibullReference& reference,
                                const WeibullOptions& options = {});

// A^2 (unmodified) of the strengths against a given Weibull law (sigma0, m).
double anderson_darling_weibull(std::vector<double> strengths, double sigma0, double m);

// Stephens (1977) asymptotic critical values of A*^2 for the extreme-value (ln Weibull) law,
// both parameters estimated: 0.474, 0.637, 0.757, 0.877, 1.038 at alpha = 0.25, 0.10, 0.05,
// 0.025, 0.01; NaN for any other alpha.
double anderson_darling_critical_stephens(double alpha);

}  // namespace powdem::analysis
