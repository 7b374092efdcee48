#pragma once
// Strength of a crushed sample from its stress-strain curve (MODEL.md, "Strength"): the
// maximum stress, except for plastic-like aggregates whose strength is the first clear load
// drop. The drop detector is defined objectively (docs/ANALYSIS.md) so that it can be
// applied blind to 100 replicas:
//
//   smoothed      m_j = median of stress_{j-h..j+h} (h = 1: isolated spikes removed, a step
//                 stays at its index, a monotone stretch is unchanged)
//   running max   M_i = max_{j<i} m_j
//   noise level   s_i = 1.4826 * MAD(d_j) / sqrt(2) over the W point-to-point differences
//                 d_j = stress_j - stress_{j-1} preceding point i (MAD about their median, so
//                 a steady rise or fall is not counted as noise); this is a robust estimate
//                 of the standard deviation of white noise on the stress
//   drop at i     M_i - m_i > rel_threshold * M_i  AND  M_i - m_i > noise_factor * s_i
//                 AND the next confirm_points points also satisfy the first two tests
//                 against the same M_i  AND  M_i >= min_peak_fraction * max(stress)
//                 AND (if required) a burst of bond breaks within +-burst_strain_window of
//                 strain_i: breaks in that window > burst_factor * (mean breaks per point
//                 before the window) * (points in the window), and >= min_burst_breaks.
//
// The strength is the raw running maximum max_{j<i} stress_j just before the first drop, at
// the strain of the point where it was reached (a median would clip a sharp brittle peak);
// without a clear drop it falls back to the maximum stress.
#include <cstddef>
#include <vector>

namespace powdem::analysis {

struct DropDetectorOptions {
  double rel_threshold = 0.03;     // drop must exceed this fraction of the running maximum
  double noise_factor = 6.0;       // ... and this many noise standard deviations
  std::size_t noise_window = 50;   // point-to-point differences used for the noise level
  std::size_t median_half_width = 1;  // detection on a centred running median of 2h+1 points
  std::size_t confirm_points = 1;  // following points that must stay below (rejects spikes)
  double min_peak_fraction = 0.25; // ignore drops from a running max below this x max(stress)
  double min_strain = 0.0;         // ignore drops at strain below this (settling of platens)
  bool require_break_burst = false;
  double burst_strain_window = 0.005;  // half-width in strain of the burst window
  double burst_factor = 3.0;           // burst = breaks above this multiple of the mean rate
  double min_burst_breaks = 1.0;
};

struct StrengthResult {
  // (a) the maximum
  double max_stress = 0.0;
  double strain_at_max = 0.0;
  std::size_t index_at_max = 0;
  // (b) the first clear drop
  bool drop_found = false;
  std::size_t drop_index = 0;      // first point below the running max (valid if drop_found)
  double drop_strain = 0.0;
  double drop_stress = 0.0;        // stress at drop_index
  std::size_t peak_index = 0;      // where the running max before the drop was reached
  double noise_level = 0.0;        // s at drop_index (or at the last point if no drop)
  double breaks_in_window = 0.0;   // breaks counted around the drop (if breaks were given)
  // the answer: the running max before the drop, or the maximum if no clear drop exists
  double strength = 0.0;
  double strength_strain = 0.0;
};

// Robust noise level of a series (see above) over the differences ending before index `end`
// (differences d_j for j in [max(1, end - window), end)); 0 if fewer than 2 differences.
double noise_level(const std::vector<double>& stress, std::size_t end, std::size_t window);

// Centred running median of 2h+1 points (window shrunk symmetrically at the ends); h = 0
// returns the input. Removes isolated spikes, keeps a step at its index.
std::vector<double> running_median(const std::vector<double>& v, std::size_t half_width);

// strain and stress must have the same non-zero length (std::invalid_argument otherwise);
// breaks, if not empty, holds the bond breaks in the interval ending at each point (same
// length). Strain must be non-decreasing.
StrengthResult analyse_strength(const std::vector<double>& strain, const std::vector<double>& stress,
                                const std::vector<double>& breaks = {},
                                const DropDetectorOptions& options = {});

}  // namespace powdem::analysis
