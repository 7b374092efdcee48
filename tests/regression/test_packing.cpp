// The random dense packing (docs/SAMPLES.md): fraction 0.61 +- 0.01, point contacts,
// deterministic, and the disk cache gives back exactly what was made.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include "powdem/io/packing_cache.hpp"
#include "powdem/scene/geometry.hpp"
#include "regression_fixture.hpp"

using namespace powdem;
using regression::packing;

namespace {

void expect_identical(const scene::Packing& a, const scene::Packing& b) {
  ASSERT_EQ(a.x.size(), b.x.size());
  EXPECT_EQ(a.L, b.L);
  EXPECT_EQ(a.fraction, b.fraction);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.x.size(); ++i)
    if (a.x[i] != b.x[i] || a.r[i] != b.r[i]) ++differ;
  EXPECT_EQ(differ, 0u) << "particles whose position or radius differ";
}

}  // namespace

TEST(Packing, FractionOverlapAndContacts4000) {
  const auto& p = packing();
  ASSERT_EQ(p.x.size(), std::size_t(regression::kPackingParticles));
  std::printf("[measured] packing 4000: fraction %.4f, coordination %.3f, max_overlap %.3g, steps %lld, seconds %.2f\n",
              p.fraction, p.coordination, p.max_overlap, p.steps, p.seconds);
  EXPECT_NEAR(p.fraction, 0.61, 0.01);
  // Recomputed from the positions, not taken from the metadata.
  double Vs = 0.0;
  for (double r : p.r) Vs += 4.0 / 3.0 * dem::pi * r * r * r;
  EXPECT_NEAR(Vs / (p.L * p.L * p.L), p.fraction, 1e-12);
  double max_ov = 0.0;
  long long contacts = 0;
  for (const auto& gp : scene::near_pairs(p.x, p.r, 1e-4, p.L)) {
    max_ov = std::max(max_ov, -gp.gap);
    ++contacts;
  }
  EXPECT_LE(max_ov, 1e-4);  // of a (unit) mean diameter: point contacts
  EXPECT_NEAR(max_ov, p.max_overlap, 1e-12);
  // Golden value, not a physical bound: contacts (gap < 1e-4 d) per particle measured 3.20.
  // Below the 4 of a rigid frictional network: the overlap removal and the expansion to the
  // target pressure leave many near contacts (Z = 4.1 at gap < 1e-3 d, 5.75 at 1e-2 d;
  // docs/SAMPLES.md). A change of the generator that moves it is to be looked at.
  const double Z = 2.0 * double(contacts) / double(p.x.size());
  EXPECT_NEAR(Z, 3.2, 0.3);
  EXPECT_NEAR(Z, p.coordination, 1e-12);
  // Radii within +-5 % of the unit mean diameter, positions inside the cell.
  for (std::size_t i = 0; i < p.x.size(); ++i) {
    ASSERT_GE(p.r[i], 0.5 * 0.95 - 1e-12);
    ASSERT_LE(p.r[i], 0.5 * 1.05 + 1e-12);
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(p.x[i][k] >= 0.0 && p.x[i][k] < p.L) << i;
  }
}

TEST(Packing, SameSeedSamePositionsOtherSeedOthers) {
  scene::PackingSpec s;
  s.particles = 600;
  s.seed = 42;
  const auto a = scene::make_packing(s);
  const auto b = scene::make_packing(s);
  expect_identical(a, b);
  s.seed = 43;
  const auto c = scene::make_packing(s);
  ASSERT_EQ(c.x.size(), a.x.size());
  EXPECT_NE(a.x[0], c.x[0]);
}

TEST(Packing, CacheRoundTripIsExact) {
  namespace fs = std::filesystem;
  const std::string dir = regression::cache_dir() + "/roundtrip-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed());
  fs::remove_all(dir);
  scene::PackingSpec s;
  s.particles = 600;
  s.seed = 7;
  bool made = false;
  const auto a = io::load_or_make_packing(s, dir, &made);
  EXPECT_TRUE(made);
  const auto b = io::load_or_make_packing(s, dir, &made);
  EXPECT_FALSE(made);
  expect_identical(a, b);
  EXPECT_EQ(a.coordination, b.coordination);
  EXPECT_EQ(a.max_overlap, b.max_overlap);
  EXPECT_EQ(a.steps, b.steps);
  fs::remove_all(dir);
}

TEST(Packing, CachedTestPackingEqualsAFreshOne) {
  // Guards against a cache entry left by an older generator with the same key.
  // The key (packing_key) has no engine version: a change of the engine's arithmetic makes
  // old entries stale under the same name. If this fails after an engine change, delete
  // the test cache (and tell whoever owns packing_key: workers' caches are stale too).
  const auto fresh = scene::make_packing(regression::packing_spec());
  SCOPED_TRACE("stale packing cache? delete " + regression::cache_dir());
  expect_identical(packing(), fresh);
}
