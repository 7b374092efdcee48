#include "powdem/analysis/behaviour.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace powdem::analysis {

std::string_view to_string(Behaviour b) {
  switch (b) {
    case Behaviour::agglomerate: return "agglomerate";
    case Behaviour::brittle: return "brittle";
    case Behaviour::plastic: return "plastic";
  }
  return "unknown";
}

BehaviourResult classify_behaviour(const BehaviourInput& in, const BehaviourOptions& opt) {
  const std::size_t n = in.stress.size();
  if (n == 0 || in.strain.size() != n) {
    throw std::invalid_argument("classify_behaviour: strain and stress need the same non-zero length");
  }
  if (!in.breaks.empty() && in.breaks.size() != n) {
    throw std::invalid_argument("classify_behaviour: breaks must be empty or as long as the curve");
  }
  BehaviourResult r;
  const std::size_t ip = static_cast<std::size_t>(std::max_element(in.stress.begin(), in.stress.end()) -
                                                  in.stress.begin());
  r.peak_stress = in.stress[ip];
  r.peak_strain = in.strain[ip];

  const double window_end = r.peak_strain + opt.drop_strain_window * (1.0 + 1e-9);
  r.min_stress_after_peak = r.peak_stress;
  for (std::size_t i = ip + 1; i < n && in.strain[i] <= window_end; ++i) {
    r.min_stress_after_peak = std::min(r.min_stress_after_peak, in.stress[i]);
  }
  r.window_complete = in.strain.back() >= r.peak_strain + opt.drop_strain_window * (1.0 - 1e-9);
  if (r.peak_stress > 0.0) {
    r.retained_fraction = r.min_stress_after_peak / r.peak_stress;
    r.final_retained_fraction = in.stress.back() / r.peak_stress;
  }

  // A relative slack of 1e-9 keeps grid points on the window edge inside despite rounding.
  const double half = opt.break_peak_window * (1.0 + 1e-9);
  for (std::size_t i = 0; i < in.breaks.size(); ++i) {
    r.total_breaks += in.breaks[i];
    if (std::abs(in.strain[i] - r.peak_strain) <= half) r.break_peak_fraction += in.breaks[i];
  }
  r.break_peak_fraction = r.total_breaks > 0.0 ? r.break_peak_fraction / r.total_breaks : 0.0;

  if (in.fragments) {
    r.significant_fragments = in.fragments->count_significant;
    r.largest_fraction = in.fragments->largest_fraction;
  }

  if (!in.bonded) {
    r.kind = Behaviour::agglomerate;
    return r;
  }
  r.by_stress_drop = r.peak_stress > 0.0 && r.retained_fraction < opt.drop_fraction;
  r.by_fragments = in.fragments && r.significant_fragments >= 2 && r.largest_fraction < opt.largest_fraction_max;
  r.kind = (r.by_stress_drop || r.by_fragments) ? Behaviour::brittle : Behaviour::plastic;
  return r;
}

}  // namespace powdem::analysis
