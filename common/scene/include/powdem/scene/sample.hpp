#pragma once
// Samples cut from a packing, and their preparation as agglomerates (DMT equilibrium) or
// aggregates (sintered, bridges on every touching pair). MODEL.md, "Sample preparation".
#include <cstdint>
#include <vector>
#include "powdem/dem/system.hpp"
#include "powdem/scene/crush_spec.hpp"
#include "powdem/scene/packing.hpp"

namespace powdem::scene {

struct Sample {
  std::vector<dem::Vec3> x;   // m, centred on the sample's centroid
  std::vector<double> r;      // m
};

// The n particles nearest to a random centre of the periodic packing (images unwrapped),
// scaled from unit mean diameter to `diameter` metres, in spatial_order. The centre comes
// from `seed`.
Sample cut_sample(const Packing& packing, int n, std::uint64_t seed, double diameter);

// An order of the points x in which neighbours are close in index: recursive coordinate
// bisection (halves by count across the longest extent, down to 16 points), the result a
// permutation (order[k] = the point at position k). The engine's threads own contiguous
// index ranges (docs/BENCHMARKS.md, issue 12): in this order two threads meet across one
// plane through the sample, and the pairs they share (and the memory their cores
// exchange each step) are fewer than in the packing's order (random: 80 % of one thread's
// pairs crossed to the other) or in order of distance from the centre (a spherical cut,
// 2.3x the pairs of this one).
std::vector<std::uint32_t> spatial_order(const std::vector<dem::Vec3>& x);

// Radius of the smallest sphere about the centroid enclosing every particle (the open box,
// the sphere of internal_density). One protruding surface particle sets it.
double sample_radius(const Sample& s);
// Radius of the sphere that holds the sample's solid volume at its internal relative density,
// R = (3 V_solid / (4 pi D))^(1/3), D = internal_density(s): the radius of the crushing
// stress normalisation pi R^2 (docs/CRUSHING.md, "Stress and strain"). Every particle counts
// by its volume, so no single one sets it.
double equivalent_radius(const Sample& s);
// Internal relative density: solid fraction in a sphere of 0.7 sample radii.
double internal_density(const Sample& s);
double mean_diameter(const Sample& s);
// Moves the sample so that its centroid is the origin (the frame every scene assumes).
void centre_on_centroid(Sample& s);
// The open box [-4 R_max, 4 R_max]^3 (R_max = sample_radius) about the centroid of a centred
// sample: a particle that leaves it is frozen or reported (dem::Guards, docs/CRUSHING.md).
dem::Domain open_box(const Sample& s);

// The engine's material from the spec's (work of adhesion w = 2 gamma).
dem::Material engine_material(const Material& m, double damping);

struct Preparation {
  Sample sample;
  double shrink = 1.0;          // homothetic factor applied to the positions
  long long relax_steps = 0;
  bool relaxed = true;           // agglomerates: rest reached (kinetic < 1e-4 elastic)
  double relax_ratio = 0.0;      // kinetic / elastic energy at the end of the relaxation
  double mean_a_star = 0.0;     // aggregates: mean geometric a* = sqrt(h / R*) of bonded pairs
  int overlaps_limited = 0;      // agglomerates: pair pushes bringing deep overlaps to 2 h_e
  double initial_max_overlap = 0.0;  // m, deepest overlap before that (after the approach)
};

// Agglomerate: contacts brought to the DMT equilibrium indentation h_e (MODEL.md:
// a_e^3 = 3 pi w R*^2 (1-nu^2)/E, h_e = a_e^2/R*) by a homothetic approach of h_e per
// contact (approach = false: a sample already prepared, e.g. exported), overlaps deeper
// than 2 h_e brought geometrically to 2 h_e, then relaxed with adhesion, friction and
// damping to rest (N = 0 per contact).
Preparation prepare_agglomerate(const Sample& s, const Material& m, const Numerics& num, bool approach = true);

// Aggregate: homothetic densification until the mean a* over overlapping pairs equals
// m.bond_radius, with the neck-growth relation a_b^2 = 4 R* h (MODEL.md). Bridges are
// then formed stress-free on every overlapping pair by the crushing scene.
Preparation prepare_aggregate(const Sample& s, const Material& m);

}  // namespace powdem::scene
