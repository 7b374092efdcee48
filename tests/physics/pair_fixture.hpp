#pragma once
// Two-particle set-ups shared by the analytic contact-law tests.
#include "powdem/dem/system.hpp"

namespace powdem::test {
using dem::Vec3;

inline dem::Material material(bool adhesion_on = true) {
  dem::Material m;
  m.E = 200e9; m.nu = 0.3; m.w = adhesion_on ? 2.0 : 0.0; m.mu = 0.5;
  m.sigma_b = 2e9; m.a_star = 0.3; m.f_N = 1.4; m.f_T = 1.1; m.damping = 0.0;
  return m;
}

inline dem::Domain open_domain(double L = 1e-5) {
  dem::Domain d;
  d.lo = Vec3::Constant(-L);
  d.hi = Vec3::Constant(L);
  return d;
}

// Two spheres on the x axis at centre distance `d`; masses multiplied by mass_scale.
inline dem::System pair(double r1, double r2, double d, dem::Physics ph, dem::Material m,
                        double mass_scale = 1.0, double skin = 10e-9) {
  std::vector<Vec3> x{Vec3(0, 0, 0), Vec3(d, 0, 0)};
  std::vector<double> r{r1, r2};
  auto p = dem::Particles::spheres(x, r, 6000.0, mass_scale);
  dem::System s(std::move(p), open_domain(), m, ph, skin);
  s.set_time_step(1e-12);
  return s;
}

inline double E_star(const dem::Material& m) { return m.E / (2.0 * (1.0 - m.nu * m.nu)); }
inline double G_star(const dem::Material& m) { return m.E / (4.0 * (2.0 - m.nu) * (1.0 + m.nu)); }
}  // namespace powdem::test
