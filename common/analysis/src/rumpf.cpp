#include "powdem/analysis/rumpf.hpp"

#include <numbers>
#include <stdexcept>

namespace powdem::analysis {

double rumpf_strength(double relative_density, double coordination, double contact_force, double diameter) {
  if (!(diameter > 0.0)) throw std::invalid_argument("rumpf_strength: diameter must be positive");
  return relative_density * coordination * contact_force / (std::numbers::pi * diameter * diameter);
}

double dmt_pull_off_force(double surface_energy, double r1, double r2) {
  if (!(r1 > 0.0) || !(r2 > 0.0)) throw std::invalid_argument("dmt_pull_off_force: radii must be positive");
  const double r_star = r1 * r2 / (r1 + r2);
  return 4.0 * std::numbers::pi * surface_energy * r_star;
}

double rumpf_agglomerate_strength(double relative_density, double coordination, double surface_energy,
                                  double diameter) {
  const double r = 0.5 * diameter;
  return rumpf_strength(relative_density, coordination, dmt_pull_off_force(surface_energy, r, r), diameter);
}

double rumpf_aggregate_strength(double relative_density, double coordination, double sigma_b, double a_star,
                                double diameter) {
  // a* = a_b / (2 R*) (MODEL.md, Eq. 4-7, as the engine's bridge): for two identical
  // spheres R* = R/2, so a_b = a* R = a* d/2.
  const double a_b = a_star * 0.5 * diameter;
  return rumpf_strength(relative_density, coordination, sigma_b * std::numbers::pi * a_b * a_b, diameter);
}

}  // namespace powdem::analysis
