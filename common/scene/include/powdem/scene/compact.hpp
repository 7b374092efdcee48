#pragma once
// Closed-die compaction of a volume element (docs/COMPACTION.md; the paper's Section 5):
// n samples in a periodic cell packed to the tap density
// (compact_cell.hpp), then the full model (adhesion, friction, bridges that break, broken
// bridges, within and between samples) while the cell is strained along z at a constant
// logarithmic strain rate with x and y fixed, up to final_density or final_pressure.
// Stresses are the virial of the contact forces over the cell volume, compression positive.
// Known limitation until the engine adds the cell's affine velocity to the contact kinematics:
// tangential and bridge histories miss the affine part of the relative motion
// (docs/COMPACTION.md).
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>
#include "powdem/dem/system.hpp"
#include "powdem/scene/compact_cell.hpp"
#include "powdem/scene/compact_measure.hpp"
#include "powdem/scene/compact_spec.hpp"
#include "powdem/scene/curve_recorder.hpp"
#include "powdem/scene/packing.hpp"

namespace powdem::scene {

// A point of the compaction curve: the columns every loading curve shares (CurveState:
// strain = axial engineering strain 1 - Lz / Lz0, breaks since the previous point by mode,
// coordination = mean contacts (touching or bonded) per particle, kinetic / elastic energy
// ratio, largest overlap over the interval, step) and the compaction's own.
struct CompactPoint : CurveState {
  double relative_density = 0.0;   // sum of sphere volumes / cell volume
  // Virial stress of the contact forces, Pa, compression positive, averaged over the stress
  // samples of the interval since the previous point: axial sigma_zz, lateral (sigma_xx + sigma_yy) / 2.
  double stress_axial = 0.0;
  double stress_lateral = 0.0;
  double coordination_between = 0.0;  // contacts per particle with a particle of another sample
  // (max - min) / (2 mean) of the interval-averaged axial stress across the imbalance planes
  // (compact_measure.hpp): 0 when the stress is uniform along z.
  double force_imbalance = 0.0;
  // Coefficient of variation of the local relative density over the sub-cells at the point
  // (compact_measure.hpp: numerics.subcells^3 sub-cells, voxels of numerics.voxel d).
  double heterogeneity = 0.0;
};

// Axial and lateral stress at a reference density, interpolated on the curve.
struct DensityStress {
  double density = 0.0;
  double stress_axial = 0.0;
  double stress_lateral = 0.0;
};

enum class CompactStage { Prepare, Pack, Compact };

struct CompactProgress {
  CompactStage stage = CompactStage::Compact;
  double density = 0.0, target = 0.0;
  double start = 0.0;  // the stage's starting density (compaction: the packed density)
  long long steps = 0;
};

struct CompactObserver {
  // Return false to cancel (the run then throws Cancelled).
  std::function<bool(const CompactProgress&)> progress;
  // Called at each of spec.compact.snapshot_densities and at the end, with the state and the
  // volume element (sample of each particle).
  std::function<void(double density, const dem::System&, const VolumeElement&)> snapshot;
  // Checkpoints (docs/COMPACTION.md, "Checkpoints"): one when the compaction stage starts
  // (the prepared and packed volume element: what is long to redo), then whenever
  // want_checkpoint, polled after every compaction step, returns true. `checkpoint` gets the
  // whole state as bytes, from which compact_resume() continues bit for bit. Writing one
  // changes nothing in the run. None is written while the samples are prepared and packed.
  std::function<bool()> want_checkpoint;
  std::function<void(std::vector<std::uint8_t>, const CompactProgress&)> checkpoint;
};

struct CompactResult {
  std::vector<CompactPoint> curve;
  std::size_t samples = 0, particles = 0, bonds = 0;
  // Samples (means over the volume element, docs/SAMPLES.md).
  double internal_density = 0.0, coordination = 0.0, mean_a_star = 0.0;
  double rumpf = 0.0;                    // Eq. 11 with the means, Pa (the loading's stress scale)
  PackStats packing;
  // Compaction.
  double initial_density = 0.0;          // at the start of compaction (end of packing)
  double final_density = 0.0;
  double final_stress_axial = 0.0, final_stress_lateral = 0.0;
  double lateral_ratio = 0.0;            // final lateral / axial stress
  bool reached_pressure = false;         // stopped at final_pressure rather than final_density
  std::vector<DensityStress> stress_at;  // at 0.5, 0.55, 0.6 where reached
  LocalDensity heterogeneity_start, heterogeneity_end;
  // Quasi-static: mean_energy_ratio <= numerics.energy_ratio_max (docs/COMPACTION.md). The
  // means and maxima are over the curve points where the axial stress is >= 0.1 of its maximum.
  bool quasi_static = true;
  double mean_energy_ratio = 0.0, max_energy_ratio = 0.0;
  double mean_force_imbalance = 0.0, max_force_imbalance = 0.0;
  double strain_rate = 0.0;              // 1/s, logarithmic
  double loading_rate_used = 0.0;        // strain rate x t_c
  double inertial_number = 0.0;          // strain rate x d sqrt(rho_scaled / final axial stress)
  double max_overlap = 0.0;
  int breaks_tensile = 0, breaks_shear = 0;
  long long steps = 0;                   // compaction steps
  long long rebuilds = 0;                // neighbour list builds of the compaction
  double time_step = 0.0, contact_time = 0.0;
  double wall_seconds = 0.0, prep_seconds = 0.0, pack_seconds = 0.0, compact_seconds = 0.0;
  double particle_steps_per_second = 0.0;  // compaction stage
  // Set when a numerical guard fired after at least kMinCurveForGuardStop curve points: the
  // run ended there with the curve so far (docs/COMPACTION.md, "Numerical guards"); before,
  // the guard's dem::NumericalError propagates. strain: the cell's axial strain at the guard.
  std::optional<StoppedBy> stopped_by;
  double stopped_density = 0.0;          // relative density at the guard (with stopped_by)
};
inline constexpr std::size_t kMinCurveForGuardStop = 2;

// The compaction system of a packed volume element: the full model the spec enables, the
// periodic cell, a stress-free bridge on every overlapping pair for aggregates (after the
// packing stage no pair of two different samples overlaps: only pairs inside samples are
// bonded), and the time step. Used by compact_volume_element() and by the benchmarks.
struct CompactSetup {
  double contact_time = 0.0, time_step = 0.0;
  std::size_t bonds = 0;
};
dem::System make_compact_system(const CompactSpec& spec, const VolumeElement& ve, CompactSetup& setup);

// Compacts a packed volume element (after pack_volume_element).
CompactResult compact_volume_element(const CompactSpec& spec, const VolumeElement& ve,
                                     const CompactObserver& observer = {});

// The whole replica: prepare and place the samples cut from `packing`, pack, compact.
CompactResult compact(const CompactSpec& spec, const Packing& packing, const CompactObserver& observer = {});

// Continues a replica from the bytes a CompactObserver::checkpoint received: the volume
// element as packed and the packing record are in them (neither is redone). `spec` must be
// the spec of the run that wrote them (the runner checks a hash of it). Throws
// dem::CheckpointError for bytes it cannot use.
CompactResult compact_resume(const CompactSpec& spec, std::span<const std::uint8_t> checkpoint,
                             const CompactObserver& observer = {});

}  // namespace powdem::scene
