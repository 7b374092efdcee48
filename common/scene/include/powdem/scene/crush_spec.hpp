#pragma once
// The crushing test's spec: the common core (spec_core.hpp) plus the "crush" block (final
// strain, snapshots and the loading numerics of the platens). Plain C++; common/io parses
// JSON into it.
#include <vector>
#include "powdem/scene/spec_core.hpp"

namespace powdem::scene {

// Loading numerics of the platens (the "crush.numerics" block of a job spec).
struct CrushNumerics {
  // Axial strain rate times the contact time t_c = sqrt(m_min/k_max): the quasi-static
  // knob. Steps to strain e = e / (loading_rate * dt_safety) (25000 to 0.15 by default).
  double loading_rate = 2e-5;
  // > 0: load at this inertial number instead, rate = I / (d sqrt(rho_scaled / sigma_R)),
  // sigma_R the Rumpf estimate of the sample (Eq. 11; bridges for aggregates). Replaces
  // loading_rate; without a Rumpf estimate (no adhesion, no bridges) loading_rate is used.
  double inertial_number = 0.0;
  // Adaptive loading: the rate may rise up to loading_rate * adaptive_boost while the
  // kinetic/elastic energy ratio stays below energy_ratio_target (1 = constant speed).
  double adaptive_boost = 1.0;
  double energy_ratio_target = 1e-3;
  bool stop_at_strength = false;   // stop once the strength is certain (strength-only jobs)
  // Quasi-static check: the interval-averaged net platen force relative to the load,
  // |F_top + F_bottom| / (F_top - F_bottom), averaged from strain 0.01 up to the strength
  // (where the stress is at least 0.1 of it). Above imbalance_max the run is flagged not
  // quasi-static. Measured (docs/CRUSHING.md): strengths agree with 4x slower loading up
  // to a mean imbalance of ~0.12 and are biased by inertia from ~0.15 (1 um agglomerates).
  double imbalance_max = 0.15;
};

struct CrushParams {
  double strain_max = 0.2;               // final axial strain
  std::vector<double> snapshot_strains;  // strains at which to write VTK/PNG snapshots
  CrushNumerics numerics;
};

struct CrushSpec : SpecCore {
  CrushParams crush;
};

// The crush block's share of a named preset (see apply_preset in spec_core.hpp).
void apply_crush_preset(CrushNumerics& numerics, const std::string& name);

}  // namespace powdem::scene
