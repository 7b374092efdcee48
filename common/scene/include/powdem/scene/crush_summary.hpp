#pragma once
// The summary of a crushing run from its recorded curve (docs/CRUSHING.md, "Strength and
// behaviour", "Quasi-static proof"; docs/ANALYSIS.md): strength (the maximum, or the first
// clear drop of a plastic aggregate), behaviour class, fragments, break totals, the
// quasi-static evidence over the loading branch and the inertial number at the strength.
#include "powdem/analysis/fragments.hpp"
#include "powdem/dem/system.hpp"
#include "powdem/scene/crush.hpp"

namespace powdem::scene {

// Fragments of the final state: the pairs held by an intact bridge (aggregates) or touching
// (agglomerates); significant from n/20 particles (at least 2).
analysis::FragmentStats final_fragments(const dem::System& sys, bool bonded);

struct SummaryInputs {
  bool bonded = false;          // aggregate (bridges): the behaviour may be brittle or plastic
  double imbalance_max = 0.15;  // crush.numerics.imbalance_max
  double strain_rate = 0.0;     // the base axial strain rate, 1/s
  double diameter = 0.0;        // mean particle diameter, m
  double density = 0.0;         // mass-scaled density, kg/m^3
};

// Fills strength, strain_at_strength, max_stress, strain_at_max, first_drop, behaviour
// (and details), breaks_tensile / _shear, max_energy_ratio, mean / max_force_imbalance,
// quasi_static and inertial_number of `r` from r.curve and r.fragments.
void summarise_crush(CrushResult& r, const SummaryInputs& in);

}  // namespace powdem::scene
