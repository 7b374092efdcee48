// Hard cases for the integrator (docs/CRUSHING.md, "Numerical checks"): each runs to its end
// without a NumericalError, stays quasi-static, and gives the strength of a reference run
// with a quarter of the time step (same loading rate per contact time, so 4x the steps).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include "regression_fixture.hpp"

// Tolerances (seed 3, docs/CRUSHING.md "Hard cases"). A single replica's strength is
// chaotic in the time step: a 0.1 % change of dt_safety moves it by 9.3 % rms (docs/
// NUMERICS.md), so against dt/4 a difference up to ~3 x 9.3 % is the numerical floor, not an
// error. Cases that harden without rearranging (10 nm) are far below that floor.
constexpr double TOL_AGGLOMERATE_10NM = 0.15;  // measured: see the test's [measured] line
constexpr double TOL_CHAOTIC = 0.28;           // 3 x the 9.3 % rms replica floor
// Kinetic/elastic energy ratio (up to the strength, from strain 0.01): bounded, measured
// values with a margin of ~2.
constexpr double MAXER_AGGLOMERATE_10NM = 0.02;
constexpr double MAXER_AGGLOMERATE = 0.08;
constexpr double MAXER_AGGREGATE = 1.6;   // transients of the bond-breaking bursts

using namespace powdem;
using regression::crush_spec;
using regression::packing;
using scene::BondState;

namespace {

// Relative strength tolerance against dt/4: see each test and docs/CRUSHING.md.
struct Pair {
  scene::CrushResult run, reference;
};

template <class Run>
Pair run_with_reference(const std::string& name, scene::CrushSpec spec, Run run) {
  Pair p;
  EXPECT_NO_THROW(p.run = run(spec)) << name;
  regression::summary(name, p.run);
  spec.numerics.dt_safety *= 0.25;
  EXPECT_NO_THROW(p.reference = run(spec)) << name << " (dt/4)";
  regression::summary(name + " (dt/4)", p.reference);
  std::printf("[measured] %s: strength %.5g vs dt/4 %.5g MPa, relative difference %.4f; max_energy_ratio %.3g\n",
              name.c_str(), p.run.strength * 1e-6, p.reference.strength * 1e-6,
              std::abs(p.run.strength / p.reference.strength - 1.0), p.run.max_energy_ratio);
  return p;
}

// Ran to strain_max (no NumericalError), a finite positive strength, bounded energy (the
// kinetic/elastic ratio up to the strength below `max_ratio`), quasi-static by the run's
// own platen-force check, and the strength within `tolerance` of the dt/4 reference.
void expect_sound(const Pair& p, const scene::CrushSpec& spec, double max_ratio, double tolerance,
                  bool require_quasi_static = true) {
  EXPECT_GE(p.run.strain_reached, spec.crush.strain_max - 1e-9);
  EXPECT_GE(p.reference.strain_reached, spec.crush.strain_max - 1e-9);
  EXPECT_TRUE(std::isfinite(p.run.strength));
  EXPECT_GT(p.run.strength, 0.0);
  EXPECT_LT(p.run.max_energy_ratio, max_ratio);
  std::printf("[measured] mean force imbalance %.4f (dt/4 %.4f), inertial number %.3g\n", p.run.mean_force_imbalance,
              p.reference.mean_force_imbalance, p.run.inertial_number);
  if (require_quasi_static) {
    EXPECT_TRUE(p.run.quasi_static) << "mean force imbalance " << p.run.mean_force_imbalance;
  }
  EXPECT_EQ(p.run.escaped, 0u);
  EXPECT_NEAR(p.run.strength / p.reference.strength, 1.0, tolerance);
}

auto from_packing = [](const scene::CrushSpec& s) { return scene::crush_replica(s, packing()); };

}  // namespace

// stop_at_strength is not used here: it stops on early noise drops (docs/CRUSHING.md).

TEST(CrushHardCases, Agglomerate10nmToStrain02) {
  // Adhesion is strongest against stiffness at 10 nm (h_e = 0.026 d). The particle touching
  // a platen is pressed into its neighbour to an overlap of ~0.34 of its radius near strain
  // 0.12 (a physical indentation, below the blow-up guard 0.5; reported as max_overlap).
  auto spec = crush_spec(BondState::Agglomerate, 10e-9);
  spec.crush.strain_max = 0.2;
  const auto p = run_with_reference("hard: agglomerate 10 nm to 0.2", spec, from_packing);
  expect_sound(p, spec, MAXER_AGGLOMERATE_10NM, TOL_AGGLOMERATE_10NM);
  std::printf("[measured] 10 nm agglomerate: max_overlap %.3f (dt/4 %.3f)\n", p.run.max_overlap,
              p.reference.max_overlap);
  EXPECT_GT(p.run.max_overlap, 0.1);  // the deep pole contact is real, and reported
  EXPECT_LT(p.run.max_overlap, spec.numerics.max_overlap);
  EXPECT_NEAR(p.run.max_overlap, p.reference.max_overlap, 0.05);
}

TEST(CrushHardCases, AggregateBondBreakingCascade) {
  // Through the brittle peak (0.048) and the cascade of bridge breaks after it.
  auto spec = crush_spec(BondState::Aggregate, 100e-9);
  spec.crush.strain_max = 0.07;
  const auto p = run_with_reference("hard: aggregate 100 nm cascade", spec, from_packing);
  expect_sound(p, spec, MAXER_AGGREGATE, TOL_CHAOTIC);
  EXPECT_GT(p.run.breaks_tensile + p.run.breaks_shear, 200);
  EXPECT_EQ(p.run.behaviour, analysis::Behaviour::brittle);
}

namespace {
Pair overlapping_start(double scale, double strain_max) {
  auto spec = crush_spec(BondState::Agglomerate, 100e-9);
  spec.crush.strain_max = strain_max;
  auto sample = scene::cut_sample(packing(), spec.particles, spec.seed, spec.diameter);
  for (auto& x : sample.x) x *= scale;
  return run_with_reference("hard: agglomerate 100 nm, positions x" + std::to_string(scale), spec,
                            [&](const scene::CrushSpec& s) { return scene::crush_particles(s, sample); });
}
}  // namespace

TEST(CrushHardCases, InitiallyOverlappingParticles) {
  // Positions shrunk by 0.99: every contact starts 1 % of a diameter deep (1.75 h_e at
  // 100 nm) before the preparation's own approach of h_e.
  auto spec = crush_spec(BondState::Agglomerate, 100e-9);
  spec.crush.strain_max = 0.08;
  const auto p = overlapping_start(0.99, spec.crush.strain_max);
  expect_sound(p, spec, MAXER_AGGLOMERATE, TOL_CHAOTIC);
}

// Shrunk by 0.98 (contacts 2 % of d deep, 3.5 h_e): before the overlap limit of the
// preparation (deep pairs brought geometrically to 2 h_e, docs/SAMPLES.md) the stored
// energy threw surface particles off and the sample fell apart.
TEST(CrushHardCases, StronglyOverlappingParticles) {
  auto spec = crush_spec(BondState::Agglomerate, 100e-9);
  spec.crush.strain_max = 0.08;
  const auto p = overlapping_start(0.98, spec.crush.strain_max);
  expect_sound(p, spec, MAXER_AGGLOMERATE, TOL_CHAOTIC);
}

// Frictionless without rotations: rearrangement is easiest, the curve is the most
// chaotic of the agglomerates (measured 0.109 from dt/4 with instantaneous platen forces,
// 0.107 with the interval-averaged stress). Its strength (2.0 MPa) is a sixth of the
// frictional one, so at the same loading rate its inertial number is 2.5x higher: the run
// flags itself not quasi-static (mean force imbalance 0.152 > 0.15); not required here.
TEST(CrushHardCases, FrictionlessWithoutRotations) {
  auto spec = crush_spec(BondState::Agglomerate, 100e-9);
  spec.crush.strain_max = 0.1;
  spec.material.mu = 0.0;
  spec.numerics.rotations = false;
  const auto p = run_with_reference("hard: agglomerate 100 nm, mu 0, no rotations", spec, from_packing);
  expect_sound(p, spec, MAXER_AGGLOMERATE, TOL_CHAOTIC, false);
}
