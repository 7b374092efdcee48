// Expected behaviour of the crushing test (MODEL.md, "Crushing test"; the paper, Section 3):
// agglomerates peak then plateau, their strength scales about inversely with the particle
// size; 100 nm aggregates are brittle, 10 nm aggregates plastic-like.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>
#include "powdem/io/packing_cache.hpp"
#include "regression_fixture.hpp"

using namespace powdem;
using regression::crush_spec;
using scene::BondState;

TEST(CrushAgglomerate, PeakThenPlateau100nm) {
  const auto r = regression::run("agglomerate 100 nm", crush_spec(BondState::Agglomerate, 100e-9, 0.2));
  EXPECT_EQ(r.behaviour, analysis::Behaviour::agglomerate);
  // A plateau clearly above zero (no collapse). Where the peak lies: the 5000-particle test
  // below (500 particles do not show it reliably).
  const double end = regression::end_stress(r);
  EXPECT_GT(end, 0.2 * r.max_stress);
  // Rumpf (Eq. 11) overestimates: the strength is a fraction of it.
  ASSERT_GT(r.rumpf, 0.0);
  const double ratio = r.strength / r.rumpf;
  std::printf("[measured] agglomerate 100 nm: strength / rumpf %.3f, end / peak %.3f\n", ratio, end / r.max_stress);
  EXPECT_GT(ratio, 0.1);
  EXPECT_LT(ratio, 1.0);
  // No chunks: one body (wedge-like opening), not fragments.
  EXPECT_GT(r.fragments.largest_fraction, 0.8);
}

// The paper's agglomerates peak early, then fall to a plateau below the peak (Fig. 3a, 5000
// particles). With 5000 particles (the default 20000-particle packing) this is what we get
// at 100 nm on every seed tried (1-5: maximum at strain 0.049-0.062, the last 5 % of the
// curve at 0.77-0.85 of it). With 500 particles it is not reproduced on average: half the
// sample is surface shell (Z 3.9 against 5.4 inside), platen-contact and rearrangement
// spikes of +-20-25 % hide the 15-25 % dilatant softening, and hardening as the platen
// flats grow takes the maximum to 0.15-0.19 on 7 of 12 seeds (docs/CRUSHING.md). ~30-60 s.
TEST(CrushAgglomerate, PeakThenLowerPlateau100nm5000Particles) {
  scene::PackingSpec ps;  // the default: 20000 particles, seed 1
  const auto big = io::load_or_make_packing(ps, regression::cache_dir());
  auto spec = crush_spec(BondState::Agglomerate, 100e-9, 0.2);
  spec.particles = 5000;
  spec.sample.packing_particles = ps.particles;
  const auto r = scene::crush_replica(spec, big);
  regression::summary("agglomerate 100 nm, 5000 particles", r);
  const double end = regression::end_stress(r);
  std::printf("[measured] agglomerate 100 nm, 5000 particles: end / max %.3f\n", end / r.max_stress);
  EXPECT_EQ(r.behaviour, analysis::Behaviour::agglomerate);
  EXPECT_GT(r.strain_at_max, 0.02);
  EXPECT_LT(r.strain_at_max, 0.1);
  EXPECT_LT(end, 0.92 * r.max_stress);
  EXPECT_GT(end, 0.3 * r.max_stress);          // a plateau, not a collapse
  EXPECT_GT(r.fragments.largest_fraction, 0.8);  // no chunks
}

TEST(CrushAgglomerate, StrengthRisesAsParticlesShrink) {
  // sigma ~ (w/R)^1.2 in the paper: a decade in size is a factor ~10-16 in strength.
  // Full curves to 0.1, not stop_at_strength (it stops on early noise drops). The 10 nm
  // agglomerate has no peak before 0.1 (it levels off near 0.14, see the hard cases): its
  // value is the stress at 0.1, a lower bound of its strength.
  double s[3];
  const double sizes[3] = {10e-9, 100e-9, 1e-6};
  for (int k = 0; k < 3; ++k) {
    s[k] = regression::run("agglomerate " + std::to_string(int(sizes[k] * 1e9 + 0.5)) + " nm",
                           crush_spec(BondState::Agglomerate, sizes[k], 0.1))
               .strength;
  }
  std::printf("[measured] agglomerate strength ratios: 10nm/100nm %.3f, 100nm/1um %.3f\n", s[0] / s[1], s[1] / s[2]);
  EXPECT_GT(s[0] / s[1], 3.0);
  EXPECT_LT(s[0] / s[1], 30.0);
  EXPECT_GT(s[1] / s[2], 3.0);
  EXPECT_LT(s[1] / s[2], 30.0);
}

TEST(CrushAggregate, Brittle100nm) {
  const auto r = regression::run("aggregate 100 nm", crush_spec(BondState::Aggregate, 100e-9, 0.1));
  EXPECT_EQ(r.behaviour, analysis::Behaviour::brittle);
  EXPECT_GE(r.fragments.count_significant, 2u);
  EXPECT_GT(r.breaks_tensile, r.breaks_shear);
  EXPECT_NEAR(r.relative_density, 0.65, 0.02);
}

TEST(CrushAggregate, Plastic10nm) {
  const auto r = regression::run("aggregate 10 nm", crush_spec(BondState::Aggregate, 10e-9, 0.1));
  EXPECT_EQ(r.behaviour, analysis::Behaviour::plastic);
  EXPECT_TRUE(r.first_drop);
  // A plateau after the drop, not a collapse; no fragments.
  EXPECT_GT(regression::end_stress(r), 0.5 * r.strength);
  EXPECT_EQ(r.fragments.count_significant, 0u);
}

// The paper's small drop "at approximately 4-5 % axial strain" (Section 3.2), over an
// ensemble: where the first burst of breaks comes varies from sample to sample (20000-
// particle packing, seeds 1-8: 0.029-0.079, median 0.054), and since the stress is still
// rising there the first-drop strength is spread widely (27-133 MPa, docs/CRUSHING.md).
// An ensemble statement: which sample is plastic and which shows a clear first drop
// depends on the last bits of the arithmetic (8 of 8 both before the engine's 3-vectors
// became scalar code, issue 12; 7 of 8 plastic and 6 of 8 with a first drop after), so at
// least three quarters of the seeds must show each.
TEST(CrushAggregate, Plastic10nmFirstDropNear4To5PercentOverSeeds) {
  std::vector<double> strains;
  int plastic = 0, dropped = 0;
  for (std::uint64_t seed = 1; seed <= 8; ++seed) {
    auto spec = crush_spec(BondState::Aggregate, 10e-9, 0.1);
    spec.seed = seed;
    const auto r = regression::run("aggregate 10 nm, seed " + std::to_string(seed), spec);
    plastic += r.behaviour == analysis::Behaviour::plastic;
    dropped += r.first_drop;
    strains.push_back(r.strain_at_strength);
  }
  std::printf("[measured] aggregate 10 nm: %d of 8 plastic, %d of 8 with a first drop\n", plastic, dropped);
  EXPECT_GE(plastic, 6);
  EXPECT_GE(dropped, 6);
  std::sort(strains.begin(), strains.end());
  const double median = 0.5 * (strains[3] + strains[4]);
  std::printf("[measured] aggregate 10 nm first drop: median strain %.4f, range %.4f-%.4f\n", median, strains.front(),
              strains.back());
  EXPECT_GT(median, 0.035);
  EXPECT_LT(median, 0.065);
}

// The run's own quasi-static check (mean platen force imbalance up to the strength below
// numerics.imbalance_max, docs/CRUSHING.md) passes at the default numerics for the 100 nm
// cases and fails when the loading is 16x faster, where the 1 um agglomerate's strength
// is biased by inertia (measured on the 20000 packing 0.55 MPa at the default rate, 0.78 at 4x, 2.13 at 16x).
TEST(CrushQuasiStatic, DefaultNumericsAreQuasiStatic) {
  for (auto [state, d] : {std::pair{BondState::Agglomerate, 100e-9}, {BondState::Aggregate, 100e-9}}) {
    const auto r = regression::run("quasi-static check", crush_spec(state, d, 0.1));
    std::printf("[measured] mean force imbalance %.4f, inertial number %.3g\n", r.mean_force_imbalance,
                r.inertial_number);
    EXPECT_TRUE(r.quasi_static) << d << " mean force imbalance " << r.mean_force_imbalance;
  }
}

TEST(CrushQuasiStatic, FastLoadingIsFlagged) {
  auto spec = crush_spec(BondState::Agglomerate, 1e-6, 0.12);
  spec.crush.numerics.loading_rate *= 16.0;
  const auto r = regression::run("quasi-static check, 16x faster", spec);
  std::printf("[measured] mean force imbalance %.4f, inertial number %.3g\n", r.mean_force_imbalance,
              r.inertial_number);
  EXPECT_FALSE(r.quasi_static);
  EXPECT_GT(r.inertial_number, 0.03);
}

// numerics.inertial_number: the loading rate follows the sample's Rumpf strength, so every
// size is loaded at the same inertial number. Measured (test packing, seed 3, to 0.12,
// I = 0.003): 10 nm 3972 steps (the default rate takes 20000), 100 nm 14375, 1 um 50079;
// mean imbalance 0.049, 0.052, 0.114; inertial number at the strength 0.0039-0.0051.
TEST(CrushQuasiStatic, InertialNumberLoadingAcrossSizes) {
  const double target = 0.003;
  for (double d : {10e-9, 100e-9, 1e-6}) {
    auto spec = crush_spec(BondState::Agglomerate, d, 0.12);
    spec.crush.numerics.inertial_number = target;
    const auto r = regression::run("inertial-number loading", spec);
    std::printf("[measured] inertial-number loading, %g m: loading_rate %.3g, steps %lld, mean imbalance %.4f, "
                "inertial number at the strength %.3g\n",
                d, r.loading_rate_used, r.steps, r.mean_force_imbalance, r.inertial_number);
    EXPECT_TRUE(r.quasi_static) << d;
    // Agglomerates reach 0.3-0.4 of Rumpf, so at the strength the inertial number is above
    // the target (by sqrt(rumpf / strength)).
    EXPECT_GT(r.inertial_number, target);
    EXPECT_LT(r.inertial_number, 3.0 * target);
    // The reported inertial number against one recomputed from what the run measured: the
    // strain rate actually applied (strain per physical time between the first and the last
    // curve point), the prepared sample's mean diameter and the mass-scaled density.
    ASSERT_GE(r.curve.size(), 2u);
    const auto& first = r.curve.front();
    const auto& last = r.curve.back();
    const double rate = (last.strain - first.strain) / (double(last.step - first.step) * r.time_step);
    double d_sum = 0.0;
    for (double ri : r.preparation.sample.r) d_sum += 2.0 * ri;
    const double d_mean = d_sum / double(r.preparation.sample.r.size());
    const double rho = spec.material.density * spec.numerics.mass_scaling;
    EXPECT_NEAR(r.inertial_number, rate * d_mean * std::sqrt(rho / r.strength), 1e-6 * r.inertial_number) << d;
    // ... and the applied rate is the one that puts the Rumpf stress at the target.
    EXPECT_NEAR(rate * d_mean * std::sqrt(rho / r.rumpf), target, 1e-6 * target) << d;
  }
}
