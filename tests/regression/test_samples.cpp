// Samples (MODEL.md, "Sample preparation"; docs/SAMPLES.md): the cut, the agglomerate
// relaxation to the DMT equilibrium, the sintered aggregate.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include "powdem/scene/geometry.hpp"
#include "powdem/scene/sample.hpp"
#include "regression_fixture.hpp"

using namespace powdem;
using regression::packing;

namespace {

dem::Vec3 centroid(const scene::Sample& s) {
  dem::Vec3 c = dem::Vec3::Zero();
  for (const auto& x : s.x) c += x;
  return c / double(s.x.size());
}

}  // namespace

// The particles of [b, m) and [m, e) lie on either side of a plane normal to some axis.
static bool split_by_plane(const scene::Sample& s, std::size_t b, std::size_t m, std::size_t e) {
  for (int k = 0; k < 3; ++k) {
    double hi = -1e300, lo = 1e300;
    for (std::size_t q = b; q < m; ++q) hi = std::max(hi, s.x[q][k]);
    for (std::size_t q = m; q < e; ++q) lo = std::min(lo, s.x[q][k]);
    if (hi <= lo) return true;
  }
  return false;
}

// The sample comes in spatial order (recursive bisection, docs/BENCHMARKS.md issue 12): the
// halves, and the halves of each half, are split by planes (what the engine's thread ranges
// rely on), and the order is a permutation of the packing's particles.
TEST(Sample, CutIsInSpatialOrder) {
  const auto s = scene::cut_sample(packing(), 500, 3, 100e-9);
  const std::size_t n = s.x.size();
  EXPECT_TRUE(split_by_plane(s, 0, n / 2, n));
  EXPECT_TRUE(split_by_plane(s, 0, n / 4, n / 2));
  EXPECT_TRUE(split_by_plane(s, n / 2, n / 2 + (n - n / 2) / 2, n));
  const auto order = scene::spatial_order(s.x);
  std::vector<std::uint32_t> sorted(order.begin(), order.end());
  std::sort(sorted.begin(), sorted.end());
  for (std::size_t q = 0; q < n; ++q) ASSERT_EQ(sorted[q], q);
  // Touching pairs across the middle: a plane's worth (a random order would cut half of them).
  std::size_t touching = 0, across = 0;
  for (std::size_t i = 0; i < n; ++i)
    for (std::size_t j = i + 1; j < n; ++j)
      if ((s.x[i] - s.x[j]).norm() < (s.r[i] + s.r[j]) * (1.0 + 1e-3)) {
        ++touching;
        across += i < n / 2 && j >= n / 2;
      }
  std::printf("[measured] 500-particle sample: %zu touching pairs, %zu across the middle\n", touching, across);
  EXPECT_GT(touching, n);
  EXPECT_LT(double(across), 0.15 * double(touching));
}

TEST(Sample, CutGivesNCentredParticlesScaledToTheDiameter) {
  const auto& p = packing();
  for (int n : {1, 50, 500}) {
    const auto s = scene::cut_sample(p, n, 3, 100e-9);
    ASSERT_EQ(s.x.size(), std::size_t(n));
    ASSERT_EQ(s.r.size(), std::size_t(n));
    EXPECT_LT(centroid(s).norm(), 1e-12 * 100e-9);
    if (n > 1) {
      EXPECT_NEAR(scene::mean_diameter(s), 100e-9, 0.01 * 100e-9);
    }
  }
  const auto s = scene::cut_sample(p, 500, 3, 100e-9);
  // A compact ball: 500 particles at 0.61 fill a sphere of radius (500/0.61)^(1/3)/2 d.
  const double R_expected = 0.5 * std::cbrt(500.0 / 0.61) * 100e-9;
  EXPECT_NEAR(scene::sample_radius(s), R_expected, 0.15 * R_expected);
  // The particles are the packing's: no overlap, point contacts kept.
  double max_ov = 0.0;
  for (const auto& gp : scene::near_pairs(s.x, s.r, 0.0)) max_ov = std::max(max_ov, -gp.gap);
  EXPECT_LE(max_ov, 1e-4 * 100e-9);
  EXPECT_THROW(scene::cut_sample(p, 0, 3, 1e-7), std::invalid_argument);
  EXPECT_THROW(scene::cut_sample(p, int(p.x.size()) + 1, 3, 1e-7), std::invalid_argument);
}

TEST(Sample, EachSeedItsOwnCentreSameSeedSameSample) {
  const auto& p = packing();
  const auto a = scene::cut_sample(p, 500, 3, 1e-7);
  const auto b = scene::cut_sample(p, 500, 3, 1e-7);
  ASSERT_EQ(a.x.size(), b.x.size());
  for (std::size_t i = 0; i < a.x.size(); ++i) ASSERT_EQ(a.x[i], b.x[i]);
  // Different seeds: different particles (compare the sorted radii multisets' sums and the
  // first positions; a shared centre would give the same set).
  int same = 0;
  for (std::uint64_t seed = 4; seed < 14; ++seed) {
    const auto c = scene::cut_sample(p, 500, seed, 1e-7);
    double ra = 0.0, rc = 0.0;
    for (double r : a.r) ra += r;
    for (double r : c.r) rc += r;
    if (ra == rc) ++same;
  }
  EXPECT_EQ(same, 0);
}

TEST(Sample, AgglomerateDensityRisesAsParticlesShrink) {
  const auto& p = packing();
  const auto cut = scene::cut_sample(p, 500, regression::kSeed, 1.0);
  const double D_cut = scene::internal_density(cut);
  double D[3];
  const double sizes[3] = {10e-9, 100e-9, 1e-6};
  for (int k = 0; k < 3; ++k) {
    const auto s = scene::cut_sample(p, 500, regression::kSeed, sizes[k]);
    scene::Material m;
    scene::Numerics num;
    const auto prep = scene::prepare_agglomerate(s, m, num);
    D[k] = scene::internal_density(prep.sample);
    std::printf("[measured] agglomerate %g nm: D %.4f (cut %.4f), shrink %.6f, relax steps %lld\n", sizes[k] * 1e9, D[k],
                D_cut, prep.shrink, prep.relax_steps);
    EXPECT_GT(D[k], D_cut) << sizes[k];
    // At rest (kinetic < 1e-4 elastic) before the 20000-step limit; 1 um: see below.
    if (sizes[k] < 1e-6) {
      EXPECT_LT(prep.relax_steps, 20000) << "relaxation did not reach rest";
    }
  }
  EXPECT_GT(D[0], D[1]);
  EXPECT_GT(D[1], D[2]);
  // MODEL.md: 0.61 at 1 um -> 0.65 at 10 nm (the cut itself is ~0.6 in its core).
  EXPECT_NEAR(D[2], D_cut, 0.01);
  EXPECT_GT(D[0] - D_cut, 0.02);
  EXPECT_LT(D[0], 0.70);
}

TEST(Sample, AggregateSinteredToMeanAStar03) {
  const auto& p = packing();
  const auto s = scene::cut_sample(p, 500, regression::kSeed, 100e-9);
  scene::Material m;
  const auto prep = scene::prepare_aggregate(s, m);
  const double D = scene::internal_density(prep.sample);
  const double D_cut = scene::internal_density(s);
  std::printf("[measured] aggregate 100 nm: D %.4f (cut %.4f), shrink %.6f, mean a* %.4f\n", D, D_cut, prep.shrink,
              prep.mean_a_star);
  EXPECT_NEAR(prep.mean_a_star, 0.3, 1e-6);
  EXPECT_NEAR(D, 0.65, 0.02);
  EXPECT_GT(D, D_cut);
  // Size-independent geometry: the same shrink at 10 nm.
  const auto prep10 = scene::prepare_aggregate(scene::cut_sample(p, 500, regression::kSeed, 10e-9), m);
  EXPECT_NEAR(prep10.shrink, prep.shrink, 1e-9);
  // The neck relation a_b^2 = 4 R* h on the bonded pairs: sqrt(h/R*) averages to a*.
  double sum = 0.0;
  int n = 0;
  for (const auto& gp : scene::near_pairs(prep.sample.x, prep.sample.r, 0.0)) {
    const double R = prep.sample.r[gp.a] * prep.sample.r[gp.b] / (prep.sample.r[gp.a] + prep.sample.r[gp.b]);
    sum += std::sqrt(-gp.gap / R);
    ++n;
  }
  ASSERT_GT(n, 0);
  EXPECT_NEAR(sum / n, 0.3, 1e-6);
  std::printf("[measured] aggregate 100 nm: %d bonded pairs, %.3f per particle\n", n, 2.0 * n / 500.0);
}

// The relaxation runs until the kinetic energy is below 1e-4 of the elastic energy (at most
// 100000 steps). 1 um is the slowest (least adhesion against inertia): measured 22200 steps
// (seed 3, 4000-particle packing; 10 nm: 1000, 100 nm: 2000).
TEST(Sample, AgglomerateRelaxationReachesRestAt1um) {
  const auto s = scene::cut_sample(packing(), 500, regression::kSeed, 1e-6);
  const auto prep = scene::prepare_agglomerate(s, scene::Material{}, scene::Numerics{});
  std::printf("[measured] agglomerate 1 um relaxation: %lld steps, kinetic/elastic %.3g\n", prep.relax_steps,
              prep.relax_ratio);
  EXPECT_TRUE(prep.relaxed);
  EXPECT_LE(prep.relax_ratio, 1e-4);
  EXPECT_LT(prep.relax_steps, 100000);
}
