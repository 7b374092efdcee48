#pragma once
// Behaviour class of a crushed sample (Section 3 of the paper, MODEL.md "Expected
// behaviour"), decided from objective numbers so that replicas can be sorted blind:
//   agglomerate  the sample had no solid bridges (bond_state agglomerate): adhesion only
//   brittle      an aggregate whose stress falls below drop_fraction x peak within
//                drop_strain_window of strain after the peak, OR that broke into >= 2
//                significant fragments with the largest holding < largest_fraction_max of
//                the particles
//   plastic      any other aggregate: the stress is retained after the peak (a plateau)
//                and the breaks are spread over the strain rather than concentrated at the
//                peak (break_peak_fraction reports how concentrated they were)
// The numbers used are returned with the class (docs/ANALYSIS.md).
#include <cstddef>
#include <optional>
#include <string_view>
#include <vector>

#include "powdem/analysis/fragments.hpp"

namespace powdem::analysis {

enum class Behaviour { agglomerate, brittle, plastic };

std::string_view to_string(Behaviour b);

struct BehaviourOptions {
  double drop_fraction = 0.5;            // brittle if stress < this x peak ...
  double drop_strain_window = 0.05;      // ... within this strain after the peak
  double largest_fraction_max = 0.9;     // brittle if >= 2 significant and largest below this
  double break_peak_window = 0.005;      // half-width (strain) around the peak for break_peak_fraction
};

struct BehaviourInput {
  bool bonded = true;                      // false: bond_state agglomerate
  std::vector<double> strain;              // the curve (same length, non-empty)
  std::vector<double> stress;
  std::vector<double> breaks;              // breaks per curve point (optional: empty)
  std::optional<FragmentStats> fragments;  // of the final state (optional; its min_size
                                           // defines "significant", e.g. 10 particles)
};

struct BehaviourResult {
  Behaviour kind = Behaviour::plastic;
  double peak_stress = 0.0;
  double peak_strain = 0.0;
  double min_stress_after_peak = 0.0;   // minimum within (peak, peak + drop_strain_window]
  double retained_fraction = 1.0;       // min_stress_after_peak / peak_stress
  bool window_complete = false;         // the curve reaches peak + drop_strain_window
  double final_retained_fraction = 1.0; // last stress / peak stress
  std::size_t significant_fragments = 0;// 0 if fragments not given
  double largest_fraction = 1.0;        // 1 if fragments not given
  double break_peak_fraction = 0.0;     // breaks within +-break_peak_window of the peak / all breaks
  double total_breaks = 0.0;
  bool by_stress_drop = false;          // which brittle criterion fired
  bool by_fragments = false;
};

// Throws std::invalid_argument for an empty curve or mismatched lengths.
BehaviourResult classify_behaviour(const BehaviourInput& in, const BehaviourOptions& options = {});

}  // namespace powdem::analysis
