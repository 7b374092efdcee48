#pragma once
// The volume element of the closed-die compaction (docs/COMPACTION.md, the paper's Section 5):
// n samples prepared like crushing replicas, given uniform random orientations and inserted
// at random without overlap in a cubic periodic cell, then the packing stage that brings
// the cell to the tap density with every sample kept rigid (no friction, no adhesion, no
// breakage: the particles of a sample keep their prepared relative positions exactly).
#include <cstdint>
#include <functional>
#include <vector>
#include <Eigen/Geometry>
#include "powdem/scene/compact_spec.hpp"
#include "powdem/scene/packing.hpp"
#include "powdem/scene/sample.hpp"

namespace powdem::scene {

struct VolumeElement {
  dem::Vec3 box = dem::Vec3::Zero();      // periodic cell [0, box), m
  std::vector<dem::Vec3> x;               // particle positions, m, wrapped into the cell
  std::vector<double> r;                  // radii, m
  std::vector<std::uint32_t> sample;      // sample of each particle
  std::vector<std::uint32_t> first;       // sample k owns particles [first[k], first[k+1])
  std::vector<dem::Vec3> body;            // position in its sample's frame (about the centre of mass), m
  std::vector<dem::Vec3> centre;          // centre of mass of each sample, m (in the cell)
  std::vector<Eigen::Quaterniond> orientation;  // sample frame -> cell frame
  std::vector<double> bounding_radius;    // largest |body| + r per sample, m
  double solid_volume = 0.0;              // sum of the sphere volumes, m^3

  // Preparation summary (docs/SAMPLES.md quantities, over all samples).
  double internal_density = 0.0;          // mean internal relative density
  double coordination = 0.0;              // mean contacts per particle inside the samples
  double mean_diameter = 0.0;             // m
  double mean_a_star = 0.0;               // aggregates: mean geometric a*
  double mean_shrink = 1.0;               // mean homothetic factor of the preparation
  bool all_relaxed = true;                // agglomerates: every relaxation reached rest
  long long relax_steps = 0;              // summed over the samples
  std::size_t intra_pairs = 0;            // overlapping pairs inside samples (aggregates: the bridges)
  double prep_seconds = 0.0;

  std::size_t samples() const { return first.empty() ? 0 : first.size() - 1; }
  std::size_t size() const { return x.size(); }
  double density() const { return solid_volume / box.prod(); }
  // Positions from the rigid-body state (centre, orientation, body), wrapped into the cell.
  void place();
};

// Prepares spec.compact.samples samples (sample k cut with sample_seed(spec.seed, k), then
// prepare_agglomerate / prepare_aggregate at spec.diameter, in parallel over samples) and
// inserts their bounding spheres at random without overlap in a periodic cube at
// numerics.initial_density, each with a uniform random orientation (seeded by spec.seed).
// Throws std::invalid_argument when the cell at packing_density would be smaller than twice a
// bounding radius (a sample would touch its own periodic image: use more samples).
VolumeElement make_volume_element(const CompactSpec& spec, const Packing& packing);

// The packing stage's record.
struct PackStats {
  double target = 0.0;            // spec.compact.packing_density
  double density = 0.0;           // reached, after opening the last inter-sample overlaps
  bool jammed = false;            // stopped below target: no room made for pack_stall_steps
  long long steps = 0;
  long long rebuilds = 0;         // inter-sample neighbour list builds
  double time_step = 0.0;         // s (rigid-sample dynamics)
  // Mean normal stress of the inter-sample contacts at the end of the stage, before the
  // opening, Pa (the paper: "very small").
  double pressure = 0.0;
  double max_overlap = 0.0;       // deepest inter-sample overlap met / mean diameter
  // Relative expansion of the cell and the sample centres that opened the inter-sample
  // overlaps left after the relaxation (the density falls by ~3x this).
  double opening = 0.0;
  double kinetic_energy = 0.0;    // of the samples at the end, J
  double seconds = 0.0;
};

// Return false to cancel (Cancelled is thrown).
using PackProgress = std::function<bool(double density, long long steps)>;

// The packing stage, on the rigid samples of `ve` (docs/COMPACTION.md, "Packing stage"): the
// cell and the sample centres shrink affinely at numerics.pack_rate while the samples move as
// rigid bodies under frictionless, non-adhesive, damped Hertz contacts between samples (none
// inside a sample), shrinking only while the deepest inter-sample overlap is below
// numerics.pack_overlap, until spec.compact.packing_density or until the samples jam (no room
// made for pack_stall_steps steps); then pack_relax_steps at fixed cell; then the cell and the
// sample centres are expanded by the least factor that leaves no inter-sample overlap (so that
// the compaction system can bond the touching pairs of each sample and no pair of two
// different samples). Updates ve (centre, orientation, x, box).
PackStats pack_volume_element(VolumeElement& ve, const CompactSpec& spec, const PackProgress& progress = {});

}  // namespace powdem::scene
