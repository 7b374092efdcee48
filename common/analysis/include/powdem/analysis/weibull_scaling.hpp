#pragma once
// Size scaling of the characteristic strength across the jobs of a study (the paper's
// Figs. 6-7): sigma_0 = C (2R)^-n, fitted by weighted least squares of ln sigma_0 on ln(2R),
// each job weighted by 1/se^2 with se the standard error of ln sigma_0 read off its
// confidence interval, se = (ln hi - ln lo) / (2 z_((1+c)/2)) (docs/STATISTICS.md).
// Rumpf's prediction (Eq. 11, computed elsewhere: rumpf.hpp) can be given per job; its own
// power law is fitted beside, and the ratio sigma_0 / sigma_Rumpf reported per job.
#include <array>
#include <limits>
#include <string>
#include <vector>

namespace powdem::analysis {

struct WeibullAnalysis;

struct SizeScalingPoint {
  double diameter;                  // 2R [m]
  double sigma0;                    // characteristic strength [Pa] (the MLE of the job)
  std::array<double, 2> sigma0_ci;  // its confidence interval {lower, upper}
  double confidence = 0.95;         // level of sigma0_ci
  double rumpf = std::numeric_limits<double>::quiet_NaN();  // Rumpf's sigma_f for the job, or NaN
};

// A job's point from its Weibull analysis (the MLE sigma_0 and its interval).
SizeScalingPoint size_scaling_point(double diameter, const WeibullAnalysis& analysis,
                                    double rumpf = std::numeric_limits<double>::quiet_NaN());

struct PowerLaw {
  double prefactor;  // C: sigma = C d^-exponent (units: Pa m^exponent with d in m)
  double exponent;   // n
};
double power_law(const PowerLaw& law, double diameter);

struct SizeScalingOptions {
  double confidence = 0.95;
  // false: the jobs' standard errors are taken as known (normal quantile; chi2 tells whether
  // the scatter agrees). true: known up to a common factor, estimated from the scatter
  // (se scaled by sqrt(chi2/dof), Student t with dof = jobs - 2; needs >= 3 jobs).
  bool scale_by_scatter = false;
};

struct SizeScalingFit {
  int jobs;
  PowerLaw law;                       // sigma_0 = C (2R)^-n
  std::array<double, 2> exponent_ci;  // on n
  std::array<double, 2> prefactor_ci; // on C (an extrapolation to 2R = 1 m: wide)
  double reference_diameter;          // weighted geometric mean of the diameters, where the
  double sigma_at_reference;          // line's value is uncorrelated with its slope
  std::array<double, 2> sigma_at_reference_ci;
  double chi2;                        // sum of squared weighted residuals
  int dof;                            // jobs - 2
  double chi2_p_value;                // P(chi2_dof >= chi2); NaN for dof = 0
  double confidence;
  std::string method;
  bool has_rumpf;                     // Rumpf values on >= 2 jobs of different sizes
  PowerLaw rumpf;                     // least squares of ln sigma_Rumpf on ln(2R) (NaN if none)
  std::vector<double> rumpf_ratio;    // sigma_0 / sigma_Rumpf per job (NaN where absent)
  std::vector<std::string> warnings;
};

// Throws std::invalid_argument for fewer than 2 jobs, fewer than 2 distinct diameters (3 jobs
// with scale_by_scatter), or a non-positive diameter, sigma_0 or interval bound, or an interval
// that does not contain its sigma_0.
SizeScalingFit fit_size_scaling(const std::vector<SizeScalingPoint>& jobs, const SizeScalingOptions& options = {});

}  // namespace powdem::analysis
