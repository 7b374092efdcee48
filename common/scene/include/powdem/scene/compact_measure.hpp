#pragma once
// Measurements of the compaction cell (docs/COMPACTION.md): the heterogeneity of the local
// relative density, and the axial force profile through planes z = const used by the
// quasi-static check.
#include <vector>
#include "powdem/dem/types.hpp"

namespace powdem::scene {

struct LocalDensity {
  double mean = 0.0;   // mean solid fraction of the sub-cells (overlaps counted once)
  double cv = 0.0;     // coefficient of variation: population std / mean over the sub-cells
  double min = 0.0, max = 0.0;
  int subcells = 0;    // per axis
};

// Local relative density over subcells^3 equal sub-cells of the periodic cell [0, box), by
// fine voxel sampling: the cell is cut into voxels of edge close to `voxel` (m), a whole
// number of them per sub-cell and axis; a voxel is solid when its centre lies inside some
// sphere. The solid volume is thus the union of the spheres (the lenses of overlapping,
// bonded spheres counted once), and each sphere's volume is shared between the sub-cells it
// straddles at the voxel resolution.
LocalDensity local_density(const std::vector<dem::Vec3>& x, const std::vector<double>& r, const dem::Vec3& box,
                           int subcells, double voxel);

// Cumulative axial force below each of `planes` planes z_m = m Lz / planes (m = 0..planes-1)
// of the periodic cell: G_m = sum of f_z over the particles whose wrapped z lies in [0, z_m).
// The force the part above a plane exerts across it differs between planes by the
// differences of G (the net force on the slab between them), so
//   sigma_zz(z_m) = sigma_zz(virial) - (G_m - mean G) / A
// (compression positive, A the cross-section; the mean over planes of the plane stress is
// the virial stress). Exact for pair forces; f is the net force per particle.
void axial_force_profile(const std::vector<dem::Vec3>& x, const std::vector<dem::Vec3>& f, double Lz, int planes,
                         std::vector<double>& G);

}  // namespace powdem::scene
