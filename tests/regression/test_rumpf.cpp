// Rumpf's estimate (Eq. 11) against the engine: the contact force N_c it uses for aggregates
// must be the force at which the engine's own bridge breaks.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include "powdem/analysis/rumpf.hpp"
#include "powdem/scene/sample.hpp"

using namespace powdem;
using dem::Vec3;

namespace {

// Two identical spheres of diameter d bridged by the scene's material (MODEL.md defaults,
// through scene::engine_material as the crushing scene does), pulled apart along their
// centre line quasi-statically: particle 1 is moved by 1e-6 d at a time, at rest, and the
// forces evaluated at each position, until the bridge breaks. Returns the largest tensile
// force the bridge carried, measured on the particles.
double pull_bonded_pair_apart(double d, int& steps_to_break) {
  const scene::Material mat;
  const dem::Physics ph{mat.gamma > 0.0, mat.mu > 0.0, true, true};
  const double overlap = 0.01 * d;
  std::vector<Vec3> x{Vec3(0, 0, 0), Vec3(d - overlap, 0, 0)};
  std::vector<double> r{0.5 * d, 0.5 * d};
  dem::Domain box;
  box.lo = Vec3::Constant(-10 * d);
  box.hi = Vec3::Constant(10 * d);
  dem::System sys(dem::Particles::spheres(x, r, mat.density, 1.0), box, scene::engine_material(mat, 0.0), ph, 0.1 * d);
  EXPECT_EQ(sys.bond_touching_pairs(0.0), 1u);
  sys.set_time_step(0.3 * sys.contact_time(dem::PlatenContact::Excluded));
  double max_tension = 0.0;
  for (steps_to_break = 0; steps_to_break < 100000 && sys.break_log().empty(); ++steps_to_break) {
    sys.set_position(1, x[1] + Vec3(1e-6 * d * (steps_to_break + 1), 0, 0));
    sys.evaluate();
    // The bridge pulls particle 1 back towards particle 0 (-x) while it holds.
    if (sys.break_log().empty()) max_tension = std::max(max_tension, -sys.particles().f[1].x());
  }
  EXPECT_EQ(sys.break_log().size(), 1u);
  if (!sys.break_log().empty()) {
    EXPECT_EQ(sys.break_log()[0].mode, dem::BreakMode::Tensile);
  }
  return max_tension;
}

}  // namespace

TEST(Rumpf, AggregateContactForceIsTheEngineBridgeStrength) {
  const scene::Material mat;
  for (double d : {10e-9, 100e-9, 1e-6}) {
    int steps = 0;
    const double N_c = pull_bonded_pair_apart(d, steps);
    // Eq. 11 with that measured N_c, for the D and Z of a sintered sample (docs/SAMPLES.md).
    const double D = 0.658, Z = 5.41;
    const double expected = D * Z * N_c / (dem::pi * d * d);
    const double rumpf = analysis::rumpf_aggregate_strength(D, Z, mat.sigma_b, mat.bond_radius, d);
    std::printf("[measured] bonded pair %g nm: breaks at %.6g N after %d increments of 1e-6 d; Eq. 11 with it %.5g MPa, "
                "rumpf_aggregate_strength %.5g MPa\n",
                d * 1e9, N_c, steps, expected * 1e-6, rumpf * 1e-6);
    EXPECT_GT(steps, 1000) << "pulled too fast to resolve the breaking force";
    EXPECT_NEAR(rumpf / expected, 1.0, 2e-3) << d;
  }
}
