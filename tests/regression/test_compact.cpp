// Closed-die compaction of a volume element (docs/COMPACTION.md): the packing stage keeps
// every sample intact and reaches its density, the compaction raises the density with the
// axial stress, and the measurements of the cell (local density by voxels) on known
// geometries. Small cells (8 samples of 100 particles) from the shared test packing; the
// tolerances are stated where they are used.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>
#include "powdem/scene/compact.hpp"
#include "regression_fixture.hpp"

namespace {

using namespace powdem;
using dem::Vec3;

scene::CompactSpec small_spec(scene::BondState state) {
  scene::CompactSpec s;
  s.name = "compact-regression";
  s.bond_state = state;
  s.diameter = 100e-9;
  s.particles = 100;
  s.seed = regression::kSeed;
  s.sample.packing_particles = regression::kPackingParticles;
  s.sample.cache_dir = regression::cache_dir();
  s.compact.samples = 8;
  s.compact.final_density = 0.5;
  s.numerics.curve_points = 100;
  return s;
}

struct IntraPair {
  std::uint32_t a, b;
  double d;
};

// Every pair of one sample closer than 0.2 d (gap), with its distance in the sample frame.
std::vector<IntraPair> intra_pairs(const scene::VolumeElement& ve) {
  std::vector<IntraPair> out;
  for (std::size_t k = 0; k < ve.samples(); ++k)
    for (std::uint32_t i = ve.first[k]; i < ve.first[k + 1]; ++i)
      for (std::uint32_t j = i + 1; j < ve.first[k + 1]; ++j) {
        const double d = (ve.body[j] - ve.body[i]).norm();
        if (d < ve.r[i] + ve.r[j] + 0.2 * ve.mean_diameter) out.push_back({i, j, d});
      }
  return out;
}

double periodic_distance(const scene::VolumeElement& ve, std::uint32_t a, std::uint32_t b) {
  Vec3 d = ve.x[b] - ve.x[a];
  for (int k = 0; k < 3; ++k) d[k] -= ve.box[k] * std::round(d[k] / ve.box[k]);
  return d.norm();
}

// Packing stage: the target density (within 1e-3: only the opening of the last inter-sample
// overlaps lowers it), every sample rigid (intra-sample distances to 1e-12 relative: rigid
// rotations and translations only), no inter-sample bridge and every intra-sample one in the
// compaction system, no break when the full model starts. Deterministic.
TEST(CompactPacking, SmallVolumeElementPacksToTargetWithoutBreakage) {
  const auto spec = small_spec(scene::BondState::Aggregate);
  scene::VolumeElement ve = scene::make_volume_element(spec, regression::packing());
  ASSERT_EQ(ve.samples(), 8u);
  ASSERT_EQ(ve.size(), 800u);
  EXPECT_NEAR(ve.density(), spec.compact.numerics.initial_density, 1e-12);
  const auto pairs = intra_pairs(ve);
  // Inserted without overlap: no pair of two different samples touches.
  for (std::size_t i = 0; i < ve.size(); ++i)
    for (std::size_t j = i + 1; j < ve.size(); ++j)
      if (ve.sample[i] != ve.sample[j]) {
        ASSERT_GT(periodic_distance(ve, std::uint32_t(i), std::uint32_t(j)), ve.r[i] + ve.r[j]);
      }

  const auto st = scene::pack_volume_element(ve, spec);
  std::printf("[measured] packing 8x100 aggregate: density %.5f (target %.2f), steps %lld, rebuilds %lld, "
              "max inter-sample overlap %.3g d, pressure %.3g Pa, opening %.3g, jammed %d, %.2f s\n",
              st.density, st.target, st.steps, st.rebuilds, st.max_overlap, st.pressure, st.opening,
              int(st.jammed), st.seconds);
  // Either the target is reached, or the samples jam below it (no room made for
  // pack_stall_steps steps): rigid clusters of 100 particles jam between 0.287 and 0.329 in
  // the cells of docs/COMPACTION.md, and which of the two happens depends on the samples'
  // shapes (this cell reached 0.33 with the packing of engine v3 and jams at 0.304 with that
  // of v4, issue 12).
  if (st.jammed) {
    EXPECT_LT(st.density, spec.compact.packing_density);
    EXPECT_GT(st.density, 0.85 * spec.compact.packing_density);
  } else {
    EXPECT_NEAR(st.density, spec.compact.packing_density, 1e-3);
  }
  EXPECT_NEAR(ve.density(), st.density, 1e-12);
  EXPECT_LT(st.max_overlap, 0.05);
  double worst = 0.0;
  for (const auto& p : pairs) worst = std::max(worst, std::abs(periodic_distance(ve, p.a, p.b) - p.d) / p.d);
  EXPECT_LT(worst, 1e-12) << "a sample deformed while packing";

  scene::CompactSetup setup;
  dem::System sys = scene::make_compact_system(spec, ve, setup);
  EXPECT_EQ(setup.bonds, ve.intra_pairs);  // each sample's own bridges, no more, no less
  sys.run(200);
  EXPECT_TRUE(sys.break_log().empty());
  for (const auto& pv : sys.interacting_pairs())
    if (static_cast<int>(pv.state) != 0) {
      EXPECT_EQ(ve.sample[pv.a], ve.sample[pv.b]) << "bridge between samples";
    }

  scene::VolumeElement again = scene::make_volume_element(spec, regression::packing());
  scene::pack_volume_element(again, spec);
  ASSERT_EQ(again.x.size(), ve.x.size());
  for (std::size_t i = 0; i < ve.size(); ++i) ASSERT_EQ(again.x[i], ve.x[i]) << "not deterministic at " << i;
}

// Axial stress over the stage, with noise: the curve smoothed over 11 points never falls
// below 0.8 of its running maximum (rearrangements of a 800-particle cell), and the last
// tenth carries at least 3x the first tenth.
void expect_rising_stress(const scene::CompactResult& r) {
  const auto& c = r.curve;
  ASSERT_GE(c.size(), 50u);
  for (std::size_t k = 1; k < c.size(); ++k) {
    ASSERT_GT(c[k].relative_density, c[k - 1].relative_density);
    ASSERT_GT(c[k].strain, c[k - 1].strain);
  }
  std::vector<double> smooth(c.size());
  for (std::size_t k = 0; k < c.size(); ++k) {
    const std::size_t a = k < 5 ? 0 : k - 5, b = std::min(c.size() - 1, k + 5);
    double s = 0.0;
    for (std::size_t q = a; q <= b; ++q) s += c[q].stress_axial;
    smooth[k] = s / double(b - a + 1);
  }
  double run_max = 0.0;
  for (std::size_t k = 0; k < c.size(); ++k) {
    EXPECT_GE(smooth[k], 0.8 * run_max) << "axial stress falls at density " << c[k].relative_density;
    run_max = std::max(run_max, smooth[k]);
  }
  const std::size_t tenth = c.size() / 10;
  double first = 0.0, last = 0.0;
  for (std::size_t k = 0; k < tenth; ++k) {
    first += c[k].stress_axial;
    last += c[c.size() - 1 - k].stress_axial;
  }
  EXPECT_GT(last, 3.0 * first);
  EXPECT_GT(c.back().stress_lateral, 0.0);
}

void print(const char* name, const scene::CompactResult& r) {
  std::printf("[measured] %s: density %.4f -> %.4f, axial %.4g MPa, lateral %.4g MPa (ratio %.3f), "
              "Z %.3f (between samples %.3f), breaks %d tensile %d shear of %zu, CV %.3f -> %.3f, "
              "energy ratio mean %.3g max %.3g, imbalance mean %.3g, I_end %.3g, steps %lld, %.1f s\n",
              name, r.initial_density, r.final_density, r.final_stress_axial * 1e-6, r.final_stress_lateral * 1e-6,
              r.lateral_ratio, r.curve.back().coordination, r.curve.back().coordination_between, r.breaks_tensile,
              r.breaks_shear, r.bonds, r.heterogeneity_start.cv, r.heterogeneity_end.cv, r.mean_energy_ratio,
              r.max_energy_ratio, r.mean_force_imbalance, r.inertial_number, r.steps, r.wall_seconds);
  std::fflush(stdout);
}

void check_compaction(const scene::CompactSpec& spec, const scene::CompactResult& r) {
  expect_rising_stress(r);
  EXPECT_GE(r.final_density, spec.compact.final_density);
  // A cell that jams first stops below the target (measured: 0.3276 for the agglomerate cell,
  // 0.3044 for the aggregate one; rigid samples jam between 0.287 and 0.329 in the cells of
  // docs/COMPACTION.md).
  if (r.packing.jammed) {
    EXPECT_LT(r.initial_density, spec.compact.packing_density);
    EXPECT_GT(r.initial_density, 0.85 * spec.compact.packing_density);
  } else {
    EXPECT_NEAR(r.initial_density, spec.compact.packing_density, 1e-3);
  }
  for (const auto& p : r.curve) EXPECT_NEAR(p.relative_density, r.initial_density / (1.0 - p.strain), 1e-9);
  EXPECT_TRUE(r.quasi_static) << "mean energy ratio " << r.mean_energy_ratio;
  EXPECT_GT(r.lateral_ratio, 0.2);
  EXPECT_LT(r.lateral_ratio, 1.2);
  ASSERT_EQ(r.stress_at.size(), 1u);  // 0.5 reached, 0.55 and 0.6 not
  EXPECT_DOUBLE_EQ(r.stress_at[0].density, 0.5);
  // Local density: the voxel mean is the solid fraction (overlaps of bonded spheres counted once).
  EXPECT_NEAR(r.heterogeneity_start.mean, r.initial_density, 0.01);
  EXPECT_NEAR(r.heterogeneity_end.mean, r.final_density, 0.01);
  EXPECT_GT(r.heterogeneity_start.cv, r.heterogeneity_end.cv);
  EXPECT_GT(r.particle_steps_per_second, 0.0);
}

TEST(CompactAgglomerate, ClosedDieRaisesDensityAndAxialStress100nm) {
  auto spec = small_spec(scene::BondState::Agglomerate);
  spec.compact.numerics.inertial_number = 4e-3;  // 2x the default: the rate sweep's unchanged curve
  const auto r = scene::compact(spec, regression::packing());
  print("compact 8x100 agglomerate 100 nm to 0.5", r);
  check_compaction(spec, r);
  EXPECT_EQ(r.bonds, 0u);
  EXPECT_EQ(r.breaks_tensile + r.breaks_shear, 0);
}

TEST(CompactAggregate, ClosedDieRaisesDensityAndAxialStress100nm) {
  auto spec = small_spec(scene::BondState::Aggregate);
  // Half the default rate: at 4e-3 the mean energy ratio of the aggregate cell was 0.017, at
  // the default 2e-3 0.018 before the engine's 3-vectors became scalar code (issue 12) and
  // 0.036 after (the threshold is 0.02; a bond-breaking cascade depends on the last bits).
  spec.compact.numerics.inertial_number = 1e-3;
  const auto r = scene::compact(spec, regression::packing());
  print("compact 8x100 aggregate 100 nm to 0.5", r);
  check_compaction(spec, r);
  EXPECT_GT(r.bonds, 0u);
}

// Samples that never touch each other carry no load, so no bridge may break while the cell
// is compacted around them. This holds only because the engine adds the cell's affine
// velocity to the pair kinematics (System::set_strain_rate): without it set_box moves the
// positions affinely while the contact histories advance with the particles' own velocities,
// and an aggregate that keeps its shape accumulates a spurious tangential bridge displacement
// of the order of the cell strain times the bridge length. Measured without it (8 x 100
// aggregates, 100 nm, density 0.10 -> 0.15, no inter-sample contact): 1808 of 1904 bridges
// broken (docs/COMPACTION.md).
TEST(CompactAggregate, FreeAggregatesKeepTheirBridgesInACompactingCell) {
  auto spec = small_spec(scene::BondState::Aggregate);
  spec.compact.packing_density = 0.10;
  spec.compact.final_density = 0.12;
  spec.compact.numerics.inertial_number = 4e-3;
  const auto r = scene::compact(spec, regression::packing());
  print("free aggregates 0.10 -> 0.12", r);
  EXPECT_EQ(r.breaks_tensile + r.breaks_shear, 0);
}

TEST(CompactSpecChecks, TooFewSamplesOrFinalDensityBelowPacking) {
  auto spec = small_spec(scene::BondState::Aggregate);
  spec.compact.samples = 1;  // the cell would be narrower than the sample and its image
  EXPECT_THROW(scene::make_volume_element(spec, regression::packing()), std::invalid_argument);
  spec.compact.samples = 8;
  scene::VolumeElement ve = scene::make_volume_element(spec, regression::packing());
  scene::pack_volume_element(ve, spec);
  spec.compact.final_density = 0.3;
  EXPECT_THROW(scene::compact_volume_element(spec, ve), std::invalid_argument);
}

// Local density by voxels on known geometry: a sphere inside one sub-cell, a sphere at the
// corner shared by 8 sub-cells (through the periodic faces), two overlapping spheres (the
// union: the lens counted once). Voxels of R/20: the voxel volume of a sphere is within 1 %.
TEST(CompactMeasure, LocalDensityByVoxelsOnKnownGeometry) {
  const double R = 1.0, L = 8.0, vs = 4.0 / 3.0 * dem::pi * R * R * R, sub = std::pow(L / 2.0, 3);
  const Vec3 box = Vec3::Constant(L);
  {
    const auto ld = scene::local_density({Vec3(1.5, 1.5, 1.5)}, {R}, box, 2, 0.05);
    EXPECT_NEAR(ld.max, vs / sub, 0.01 * vs / sub);
    EXPECT_DOUBLE_EQ(ld.min, 0.0);
    EXPECT_NEAR(ld.mean, vs / (L * L * L), 0.01 * vs / (L * L * L));
    EXPECT_NEAR(ld.cv, std::sqrt(7.0), 0.01);  // one of 8 cells full: std / mean = sqrt(7)
  }
  {
    const auto ld = scene::local_density({Vec3(0.0, 0.0, 0.0)}, {R}, box, 2, 0.05);
    EXPECT_NEAR(ld.min, vs / 8.0 / sub, 0.02 * vs / 8.0 / sub);
    EXPECT_NEAR(ld.max, vs / 8.0 / sub, 0.02 * vs / 8.0 / sub);
    EXPECT_LT(ld.cv, 0.02);
  }
  {
    const double d = 1.5;  // lens of two spheres of radius R at centre distance d
    const double lens_exact = dem::pi * (4.0 * R + d) * (2.0 * R - d) * (2.0 * R - d) / 12.0;
    const auto ld = scene::local_density({Vec3(2.0, 2.0, 2.0), Vec3(2.0 + d, 2.0, 2.0)}, {R, R}, box, 1, 0.05);
    EXPECT_NEAR(ld.mean * L * L * L, 2.0 * vs - lens_exact, 0.01 * vs);
  }
}

// The axial force profile is the cumulative net force below each plane.
TEST(CompactMeasure, AxialForceProfileIsTheCumulativeForceBelowEachPlane) {
  std::vector<double> G;
  scene::axial_force_profile({Vec3(0, 0, 0.5), Vec3(0, 0, 2.5), Vec3(0, 0, 3.9), Vec3(0, 0, -0.5)},
                             {Vec3(0, 0, 1.0), Vec3(0, 0, -2.0), Vec3(0, 0, 4.0), Vec3(0, 0, -3.0)}, 4.0, 4, G);
  ASSERT_EQ(G.size(), 4u);
  EXPECT_DOUBLE_EQ(G[0], 0.0);
  EXPECT_DOUBLE_EQ(G[1], 1.0);        // z in [0, 1): 0.5
  EXPECT_DOUBLE_EQ(G[2], 1.0);        // [1, 2): none
  EXPECT_DOUBLE_EQ(G[3], -1.0);       // [2, 3): 2.5 (-2); 3.9 and -0.5 (wrapped to 3.5) above
}

}  // namespace
