#include "powdem/analysis/strength.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace powdem::analysis {

namespace {
double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  double m = v[mid];
  if (v.size() % 2 == 0) {
    m = 0.5 * (m + *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return m;
}
}  // namespace

std::vector<double> running_median(const std::vector<double>& v, std::size_t half_width) {
  const std::size_t n = v.size();
  if (half_width == 0) return v;
  std::vector<double> out(n);
  std::vector<double> buf;
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t a = i > half_width ? i - half_width : 0;
    const std::size_t b = std::min(n, i + half_width + 1);
    // A truncated window at the ends is made symmetric so that a monotone ramp is kept.
    const std::size_t h = std::min(i - a, b - 1 - i);
    buf.assign(v.begin() + static_cast<std::ptrdiff_t>(i - h), v.begin() + static_cast<std::ptrdiff_t>(i + h + 1));
    out[i] = median(std::move(buf));
    buf.clear();
  }
  return out;
}

double noise_level(const std::vector<double>& stress, std::size_t end, std::size_t window) {
  end = std::min(end, stress.size());
  const std::size_t begin = std::max<std::size_t>(1, end > window ? end - window : 1);
  if (end < begin + 2) return 0.0;
  std::vector<double> d;
  d.reserve(end - begin);
  for (std::size_t j = begin; j < end; ++j) d.push_back(stress[j] - stress[j - 1]);
  const double med = median(d);
  for (double& x : d) x = std::abs(x - med);
  // 1.4826 MAD estimates a normal standard deviation; a difference of two independent
  // samples has sqrt(2) times the standard deviation of one.
  return 1.4826 * median(std::move(d)) / std::sqrt(2.0);
}

StrengthResult analyse_strength(const std::vector<double>& strain, const std::vector<double>& stress,
                                const std::vector<double>& breaks, const DropDetectorOptions& opt) {
  const std::size_t n = stress.size();
  if (n == 0 || strain.size() != n) {
    throw std::invalid_argument("analyse_strength: strain and stress need the same non-zero length");
  }
  if (!breaks.empty() && breaks.size() != n) {
    throw std::invalid_argument("analyse_strength: breaks must be empty or as long as the curve");
  }
  for (std::size_t i = 1; i < n; ++i) {
    if (strain[i] < strain[i - 1]) throw std::invalid_argument("analyse_strength: strain decreases");
  }

  StrengthResult r;
  const auto it_max = std::max_element(stress.begin(), stress.end());
  r.index_at_max = static_cast<std::size_t>(it_max - stress.begin());
  r.max_stress = *it_max;
  r.strain_at_max = strain[r.index_at_max];

  const bool use_breaks = opt.require_break_burst && !breaks.empty();
  // prefix sums of breaks, cum[k] = sum of breaks[0..k)
  std::vector<double> cum(n + 1, 0.0);
  for (std::size_t i = 0; i < n; ++i) cum[i + 1] = cum[i] + (breaks.empty() ? 0.0 : breaks[i]);

  // Detection runs on a centred running median (isolated spikes removed, steps kept at
  // their index); the strength is read on the raw curve.
  const std::vector<double> sm = running_median(stress, opt.median_half_width);
  auto exceeds = [&](double run_max, std::size_t j, double noise) {
    const double drop = run_max - sm[j];
    return drop > opt.rel_threshold * std::abs(run_max) && drop > opt.noise_factor * noise;
  };

  double sm_max = sm[0];     // running max of the smoothed curve (detection)
  double raw_max = stress[0];  // running max of the raw curve (the strength)
  std::size_t raw_idx = 0;
  for (std::size_t i = 1; i < n; ++i) {
    const double s = noise_level(stress, i, opt.noise_window);
    const bool eligible = strain[i] >= opt.min_strain && sm_max >= opt.min_peak_fraction * r.max_stress &&
                          sm_max > 0.0;
    if (eligible && exceeds(sm_max, i, s) && i + opt.confirm_points < n) {
      bool confirmed = true;
      for (std::size_t k = 1; k <= opt.confirm_points && confirmed; ++k) confirmed = exceeds(sm_max, i + k, s);
      double in_window = 0.0;
      if (confirmed && !breaks.empty()) {
        // points whose strain lies within the window around strain[i]
        const double half = opt.burst_strain_window * (1.0 + 1e-9);  // rounding slack on grid edges
        const double lo = strain[i] - half;
        const double hi = strain[i] + half;
        const std::size_t a = static_cast<std::size_t>(std::lower_bound(strain.begin(), strain.end(), lo) - strain.begin());
        const std::size_t b = static_cast<std::size_t>(std::upper_bound(strain.begin(), strain.end(), hi) - strain.begin());
        in_window = cum[b] - cum[a];
        if (use_breaks) {
          const double mean_rate = a > 0 ? cum[a] / static_cast<double>(a) : 0.0;
          const double expected = mean_rate * static_cast<double>(b - a);
          confirmed = in_window > opt.burst_factor * expected && in_window >= opt.min_burst_breaks;
        }
      }
      if (confirmed) {
        r.drop_found = true;
        r.drop_index = i;
        r.drop_strain = strain[i];
        r.drop_stress = stress[i];
        r.peak_index = raw_idx;
        r.noise_level = s;
        r.breaks_in_window = in_window;
        r.strength = raw_max;
        r.strength_strain = strain[raw_idx];
        return r;
      }
    }
    sm_max = std::max(sm_max, sm[i]);
    if (stress[i] > raw_max) {
      raw_max = stress[i];
      raw_idx = i;
    }
  }
  r.noise_level = noise_level(stress, n, opt.noise_window);
  r.peak_index = r.index_at_max;
  r.strength = r.max_stress;
  r.strength_strain = r.strain_at_max;
  return r;
}

}  // namespace powdem::analysis
