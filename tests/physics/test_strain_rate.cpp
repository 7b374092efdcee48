// The cell's affine velocity field in the pair kinematics (System::set_strain_rate) and the
// neighbour-list rebuild check under cell strain (System::set_box).
//
// Convention: with a strain rate D (diagonal), particle velocities are relative to the
// cell's affine field u(x) = D x: set_box maps the positions, the drift adds v dt. A pair
// then moves relative to itself at v_i - v_j + D (x_i - x_j) = v_i - v_j - D r_ij, r_ij the
// minimum-image vector from i to j. So
//  - a pair that keeps its shape while the cell strains around it (v_i = -D x_i: at rest in
//    the laboratory) sees no relative velocity: the forces of the same pair with D = 0 and
//    zero velocities (no tangential increment, no damping force);
//  - a pair carried by the cell (v = 0, D) is deformed as by the velocity field v = D x with
//    D = 0 (same forces), also across a periodic face, where that velocity field jumps by
//    D L and would be wrong (the reason the rate is an engine input, docs/COMPACTION.md).
// The forces are compared after one evaluate(), which advances the histories by the
// relative velocities times the time step and includes the damping terms. Tolerances: the
// same quantities summed in a different order, relative 1e-9 of the force scale.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>
#include "powdem/dem/system.hpp"

namespace {

namespace dem = powdem::dem;
using dem::Vec3;

constexpr double kR = 50e-9;     // radius
constexpr double kL = 1e-6;      // periodic cell edge
const Vec3 kRate(2e6, -1e6, -3e6);  // 1/s: |D r| ~ 0.1-0.3 m/s at the pair's distance

dem::Material material(double damping) {
  dem::Material m;
  m.E = 200e9; m.nu = 0.3; m.w = 2.0; m.mu = 0.5;
  m.sigma_b = 2e9; m.a_star = 0.3; m.f_N = 1.4; m.f_T = 1.1; m.damping = damping;
  return m;
}

dem::Domain periodic_cell() {
  dem::Domain d;
  d.lo = Vec3::Zero();
  d.hi = Vec3::Constant(kL);
  d.periodic = {true, true, true};
  return d;
}

struct PairCase {
  Vec3 x1;                 // first centre; the second at x1 + d n (wrapped into the cell)
  Vec3 rate = Vec3::Zero();
  // v = 0, -D x, +D x (D = kRate) on the pair's unwrapped positions (continuous across a
  // face, as a sample's own motion is), or +D x on the wrapped positions (jumps by D L).
  enum class Vel { Zero, AgainstCell, WithCell, WithCellWrapped } vel = Vel::Zero;
  bool bonded = false;
};

struct PairForces {
  Vec3 F, T0, T1;
};

// Two touching spheres along a direction off the axes (so a diagonal D has a tangential part).
PairForces evaluate(const PairCase& c) {
  const Vec3 n = Vec3(1.0, 2.0, 2.0) / 3.0;
  const double d = 2.0 * kR * (1.0 - 0.005);
  const dem::Domain dom = periodic_cell();
  const Vec3 x2_unwrapped = c.x1 + d * n;
  Vec3 x2 = x2_unwrapped;
  dom.wrap(x2);
  auto p = dem::Particles::spheres({c.x1, x2}, {kR, kR}, 6000.0, 1.0);
  dem::Physics ph;
  ph.adhesion = true; ph.friction = true; ph.rotation = true; ph.bonds = c.bonded;
  dem::System s(std::move(p), dom, material(0.2), ph, 10e-9);
  s.set_time_step(1e-12);
  if (c.bonded) {
    EXPECT_EQ(s.bond_touching_pairs(1e-12), 1u);
  }
  s.set_strain_rate(c.rate);
  for (std::size_t i = 0; i < 2; ++i) {
    const Vec3 x = c.vel == PairCase::Vel::WithCellWrapped ? s.particles().x[i] : i == 0 ? c.x1 : x2_unwrapped;
    if (c.vel == PairCase::Vel::AgainstCell) s.set_velocity(i, -kRate.cwiseProduct(x));
    if (c.vel == PairCase::Vel::WithCell || c.vel == PairCase::Vel::WithCellWrapped) s.set_velocity(i, kRate.cwiseProduct(x));
  }
  s.evaluate();
  return {s.particles().f[0], s.particles().t[0], s.particles().t[1]};
}

// Same forces and torques within 1e-9 of the scales (those of the pair carried by the cell).
void expect_same(const PairForces& a, const PairForces& b, const PairForces& scale, const char* what) {
  SCOPED_TRACE(what);
  const double fs = scale.F.norm(), ts = std::max(scale.T0.norm(), scale.T1.norm());
  EXPECT_LE((a.F - b.F).norm(), 1e-9 * fs);
  EXPECT_LE((a.T0 - b.T0).norm(), 1e-9 * ts);
  EXPECT_LE((a.T1 - b.T1).norm(), 1e-9 * ts);
}

const Vec3 kInterior = Vec3(0.3, 0.4, 0.45) * kL;
// The first centre just below the upper corner: the pair straddles all three faces.
const Vec3 kStraddling = Vec3::Constant(kL) - 0.3 * 2.0 * kR * Vec3(1.0, 2.0, 2.0) / 3.0;

class StrainRate : public ::testing::TestWithParam<bool> {};  // bonded?

TEST_P(StrainRate, PairKeepingItsShapeInAStrainingCellFeelsNoTangentialOrDampingForce) {
  const bool bonded = GetParam();
  for (const Vec3& x1 : {kInterior, kStraddling}) {
    const PairForces ref = evaluate({x1, Vec3::Zero(), PairCase::Vel::Zero, bonded});
    const PairForces still = evaluate({x1, kRate, PairCase::Vel::AgainstCell, bonded});
    const PairForces carried = evaluate({x1, kRate, PairCase::Vel::Zero, bonded});
    // The cell's deformation, seen by the pair, is not small: the check means something.
    ASSERT_GT((carried.F - ref.F).norm(), 1e-3 * std::max(ref.F.norm(), carried.F.norm()));
    ASSERT_GT(carried.T0.norm(), 0.0);
    expect_same(still, ref, carried, "keeps its shape: as at rest in a fixed cell");
  }
}

TEST_P(StrainRate, TheRateActsAsTheAffineVelocityFieldAlsoAcrossPeriodicFaces) {
  const bool bonded = GetParam();
  const PairForces field = evaluate({kInterior, Vec3::Zero(), PairCase::Vel::WithCell, bonded});
  const PairForces carried = evaluate({kInterior, kRate, PairCase::Vel::Zero, bonded});
  const PairForces carried_across = evaluate({kStraddling, kRate, PairCase::Vel::Zero, bonded});
  expect_same(carried, field, carried, "interior pair: rate = velocity field D x");
  expect_same(carried_across, carried, carried, "straddling pair: same as interior");
  // The velocity field D x on wrapped positions jumps by D L across a face: wrong there.
  const PairForces field_across = evaluate({kStraddling, Vec3::Zero(), PairCase::Vel::WithCellWrapped, bonded});
  EXPECT_GT((field_across.F - carried_across.F).norm(), 1e-2 * carried.F.norm());
}

INSTANTIATE_TEST_SUITE_P(Contact, StrainRate, ::testing::Values(false));
INSTANTIATE_TEST_SUITE_P(Bridge, StrainRate, ::testing::Values(true));

TEST(StrainRateApi, RefusedOnOpenAxesAndNonFinite) {
  auto p = dem::Particles::spheres({Vec3(0.5e-6, 0.5e-6, 0.5e-6)}, {kR}, 6000.0, 1.0);
  dem::Domain dom = periodic_cell();
  dom.periodic = {true, true, false};
  dem::System s(std::move(p), dom, material(0.0), dem::Physics{}, 10e-9);
  EXPECT_EQ(s.strain_rate(), Vec3::Zero());
  EXPECT_THROW(s.set_strain_rate(Vec3(0, 0, -1.0)), std::invalid_argument);
  EXPECT_THROW(s.set_strain_rate(Vec3(std::nan(""), 0, 0)), std::invalid_argument);
  s.set_strain_rate(Vec3(1.0, -2.0, 0.0));
  EXPECT_EQ(s.strain_rate(), Vec3(1.0, -2.0, 0.0));
}

// The rebuild check measures displacements relative to the cell map and adds the strain
// since the build: squeezing a gas by 40 % in small set_box steps, no contact is ever missed
// (every overlapping pair, by brute force over minimum images, is touching in the engine),
// and the list is not rebuilt at every step.
TEST(StrainRateRebuild, NoContactMissedWhileTheCellShrinks) {
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int n = 300;
  const double L0 = 1.6e-6;
  std::vector<Vec3> x;
  std::vector<double> r;
  for (int i = 0; i < n; ++i) {
    x.emplace_back(u(gen) * L0, u(gen) * L0, u(gen) * L0);
    r.push_back(kR * (1.0 + 0.1 * (u(gen) - 0.5)));
  }
  dem::Domain dom;
  dom.lo = Vec3::Zero();
  dom.hi = Vec3::Constant(L0);
  dom.periodic = {true, true, true};
  dem::Material m = material(0.0);
  m.w = 0.0;
  m.E = 1e3;  // soft: the particles barely move, the cell does (a purely geometric check)
  dem::Physics ph;
  ph.adhesion = false; ph.friction = false; ph.rotation = false;
  dem::Guards guards;
  guards.max_overlap = 1e9;  // overlaps are the point here
  dem::System s(dem::Particles::spheres(x, r, 6000.0, 1.0), dom, m, ph, 10e-9, guards);
  s.set_time_step(1e-12);
  s.run(1);
  const int steps = 400;
  const double shrink = std::pow(0.6, 1.0 / steps);
  s.set_strain_rate(Vec3(0.0, 0.0, std::log(shrink) / 1e-12));
  double Lz = L0;
  long long missed = 0, checked = 0;
  const long long rebuilds0 = s.rebuild_count();
  for (int k = 0; k < steps; ++k) {
    Lz *= shrink;
    s.set_box(Vec3::Zero(), Vec3(L0, L0, Lz));
    s.step();
    const auto& p = s.particles();
    int overlapping = 0;
    for (int i = 0; i < n; ++i)
      for (int j = i + 1; j < n; ++j) {
        const double rs = p.r[i] + p.r[j];
        if (s.domain().separation(p.x[i], p.x[j]).squaredNorm() < rs * rs) ++overlapping;
      }
    int touching = 0;
    for (const auto& pv : s.interacting_pairs()) touching += pv.touching ? 1 : 0;
    missed += overlapping - touching;
    checked += overlapping;
  }
  EXPECT_EQ(missed, 0);
  EXPECT_GT(checked, 0);
  const long long rebuilds = s.rebuild_count() - rebuilds0;
  EXPECT_GT(rebuilds, 0);
  EXPECT_LT(rebuilds, steps / 4);
  std::printf("cell squeezed 40 %% in %d steps: %lld rebuilds, %lld overlapping pair-steps checked\n", steps,
              rebuilds, checked);
}

}  // namespace
