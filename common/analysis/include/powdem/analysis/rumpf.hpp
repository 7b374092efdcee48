#pragma once
// Rumpf's estimate of the strength of a bonded assembly (Eq. 11 of the paper):
//   sigma_f = D Z N_c / (pi (2R)^2)
// D relative density, Z mean coordination, N_c the force to break one contact, 2R the
// particle diameter. For agglomerates N_c = |N_DMT| = 2 pi w R* = 4 pi gamma R* (Eq. 2,
// MODEL.md), i.e. 2 pi gamma R for two identical spheres (R* = R/2).
namespace powdem::analysis {

// SI units throughout; throws std::invalid_argument for a non-positive diameter.
double rumpf_strength(double relative_density, double coordination, double contact_force, double diameter);

// |N_DMT| = 4 pi gamma R* for the pull-off force of two spheres of radii r1, r2.
double dmt_pull_off_force(double surface_energy, double r1, double r2);

// Eq. 11 with N_c = |N_DMT| for identical spheres of diameter 2R.
double rumpf_agglomerate_strength(double relative_density, double coordination, double surface_energy,
                                  double diameter);

// Eq. 11 for aggregates of identical spheres: N_c = sigma_b pi a_b^2, the tensile strength
// of one bridge (Eq. 7), with a* = a_b / (2 R*) as in the engine, i.e. a_b = a* R = a* d/2
// for R* = R/2. The paper's size transition is where this equals |N_DMT|.
double rumpf_aggregate_strength(double relative_density, double coordination, double sigma_b, double a_star,
                                double diameter);

}  // namespace powdem::analysis
