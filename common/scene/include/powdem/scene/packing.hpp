#pragma once
// Random dense packing in a periodic cube, dimensionless (unit mean diameter).
//
// Procedure (docs/SAMPLES.md): random sequential addition of non-overlapping spheres at a
// packing fraction of 0.30, then frictional isotropic compression of this gas (Hertz-
// Mindlin, damped, no adhesion) by shrinking the periodic cell affinely: fast while the
// gas has no contact network, slow near jamming, until the confining pressure reaches
// p_stop with a kinetic energy below 1 % of the elastic one (a static network, not a
// colliding gas); then 2000 steps of relaxation at fixed cell, and the remaining elastic
// overlaps are pushed apart geometrically into point contacts. The friction coefficient of the preparation sets the jamming fraction; its
// default gives 0.61 +- 0.01 (measured, docs/SAMPLES.md).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>
#include "powdem/dem/types.hpp"

namespace powdem::scene {

struct PackingSpec {
  int particles = 20000;
  double spread = 0.05;          // radii uniform within +-spread of the mean
  std::uint64_t seed = 1;
  double friction = 0.003;       // preparation friction (sets the jamming fraction: ~0.61)
  double pressure = 1e-7;        // final pressure / E (overlaps ~ (p/E)^(2/3) d)
  double initial_fraction = 0.30;
};

struct Packing {
  double L = 0.0;                        // cube edge (unit mean diameter)
  std::vector<dem::Vec3> x;              // in [0, L)^3
  std::vector<double> r;
  double fraction = 0.0;                 // solid fraction
  double max_overlap = 0.0;              // largest overlap / mean diameter
  double coordination = 0.0;             // mean contacts per particle (gap < 1e-4 d)
  long long steps = 0;
  double seconds = 0.0;
};

// Cache key: every parameter that changes the packing.
std::string packing_key(const PackingSpec& spec);

// Progress: (solid fraction reached, steps) ; may be empty.
using PackingProgress = std::function<void(double, long long)>;
Packing make_packing(const PackingSpec& spec, const PackingProgress& progress = {});

}  // namespace powdem::scene
