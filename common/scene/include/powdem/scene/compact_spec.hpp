#pragma once
// The closed-die compaction test's spec (docs/COMPACTION.md; the paper's Section 5): the
// common core (spec_core.hpp: bond state, particle size, particles per sample, replica seed,
// material, shared numerics, sample source) plus the "compact" block. Plain C++; common/io
// parses JSON into it.
#include <string>
#include <vector>
#include "powdem/scene/spec_core.hpp"

namespace powdem::scene {

// Numerics of the volume element's preparation and loading (the "compact.numerics" block).
struct CompactNumerics {
  // Axial strain rate x t_c, used only when the samples have no strength scale (no adhesion,
  // no bridges: no Rumpf estimate to load by inertial number against).
  double loading_rate = 2e-5;
  // Loading: axial strain rate = inertial_number / (d sqrt(rho_scaled / sigma_R)), sigma_R
  // the mean Rumpf strength of the samples (Eq. 11): every size and bond state is equally
  // far from inertia (as crush.numerics.inertial_number, docs/CRUSHING.md). A numerics knob
  // like the crushing one (presets change it); > 0 replaces loading_rate.
  double inertial_number = 2e-3;
  // Random sequential insertion of the samples' bounding spheres at this relative density
  // (solid volume / cell volume) before the packing stage.
  double initial_density = 0.08;
  // Packing stage (rigid samples, frictionless, non-adhesive Hertz contacts between
  // samples): the cell shrinks by up to this logarithmic strain per contact time of two
  // samples, then relaxes at fixed size for pack_relax_steps.
  double pack_rate = 2e-4;
  double pack_damping = 0.5;       // contact damping ratio between samples while packing
  // The cell shrinks only while the deepest inter-sample overlap is below pack_overlap mean
  // diameters (else it waits for the samples to rearrange): the packing stays quasi-static
  // whatever the number of samples. The samples are jammed when the cell has waited
  // pack_stall_steps steps in a row; the stage then ends below packing_density.
  double pack_overlap = 0.005;
  int pack_stall_steps = 5000;
  int pack_relax_steps = 2000;
  // Stress sampling: the virial and the plane-force profile every stress_every steps,
  // averaged over each curve interval.
  int stress_every = 10;
  // Planes z = const at which the axial force is measured (the uniformity of the stress
  // along the loading axis, a diagnostic: docs/COMPACTION.md).
  int imbalance_planes = 16;
  // Quasi-static: the mean kinetic/elastic energy ratio over the curve points where the
  // axial stress is at least 0.1 of its maximum stays below this. Measured
  // (docs/COMPACTION.md, rate sweep): 0.0024 at I = 4e-3, 0.013 at 1.6e-2 (coordination 4 %
  // low), 0.14 at 6.4e-2 (coordination 14 % low).
  double energy_ratio_max = 0.02;
  // Heterogeneity: local relative density over subcells^3 sub-cells of the cell, by voxels
  // of voxel x the mean diameter.
  int subcells = 4;
  double voxel = 0.125;
};

struct CompactParams {
  int samples = 100;                // samples (agglomerates or aggregates) in the cell
  double packing_density = 0.33;    // relative density at the end of the packing stage (tap density)
  double final_density = 0.6;       // compaction stops here ...
  double final_pressure = 0.0;      // ... or at this axial stress, Pa (0 = none)
  std::vector<double> snapshot_densities;  // relative densities at which to call the snapshot observer
  CompactNumerics numerics;
};

struct CompactSpec : SpecCore {
  CompactParams compact;
};

// The compact block's share of a named preset (see apply_preset in spec_core.hpp).
void apply_compact_preset(CompactNumerics& numerics, const std::string& name);

// Seed of sample k of a replica: each sample is cut at its own random centre.
std::uint64_t sample_seed(std::uint64_t replica_seed, int k);

}  // namespace powdem::scene
