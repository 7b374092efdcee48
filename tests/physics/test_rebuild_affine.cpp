// The neighbour-list rebuild check of a strained periodic cell (System::set_box with
// System::set_strain_rate, the closed-die compaction scene): the list is rebuilt when
//   2 max|displacement relative to the affine map since the build| + (1 - a)(2 r_max + skin) > skin,
// a = the smallest stretch of the cell since the build (a pair left out of the list was
// farther apart than r_i + r_j + skin; the cell's stretch has brought it closer by at most
// (1 - a) times that, each particle's own motion by at most the non-affine displacement).
// Here a tall gas of adhesive, frictional spheres with random velocities is squeezed along
// z; at every step every overlapping pair found by a brute-force search over all pairs
// (minimum images) must be a touching pair of the engine (none missing), and the list
// must be rebuilt far less often than the raw-displacement test (half the skin, affine
// motion included) would have, replayed on the same trajectory.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <set>
#include <utility>
#include <vector>
#include "powdem/dem/system.hpp"

namespace {

namespace dem = powdem::dem;
using dem::Vec3;

TEST(StrainRateRebuild, TallCompactingCellMissesNoContactAndRebuildsLessThanTheRawTest) {
  const double R = 50e-9, d = 2.0 * R, skin = 0.1 * d;
  const double Lx = 5.0 * d, Lz0 = 24.0 * d;
  // Random sequential addition: ~0.25 solid fraction, no overlaps.
  std::mt19937_64 gen(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  dem::Domain dom;
  dom.lo = Vec3::Zero();
  dom.hi = Vec3(Lx, Lx, Lz0);
  dom.periodic = {true, true, true};
  std::vector<Vec3> x;
  std::vector<double> r;
  for (int tries = 0; tries < 200000 && x.size() < 290; ++tries) {
    const double ri = R * (1.0 + 0.1 * (u(gen) - 0.5));
    const Vec3 c(u(gen) * Lx, u(gen) * Lx, u(gen) * Lz0);
    bool free = true;
    for (std::size_t k = 0; k < x.size() && free; ++k) free = dom.separation(c, x[k]).norm() > ri + r[k];
    if (free) { x.push_back(c); r.push_back(ri); }
  }
  const std::size_t n = x.size();
  ASSERT_GE(n, 250u);
  dem::Material m;
  m.damping = 0.1;
  dem::Physics ph;  // adhesion, friction, rotation
  dem::Guards guards;
  guards.max_overlap = 1e9;  // only the geometry is checked here
  dem::System s(dem::Particles::spheres(x, r, 6000.0, 1.0), dom, m, ph, skin, guards);
  const double dt = 0.2 * s.contact_time(dem::PlatenContact::Excluded);
  s.set_time_step(dt);
  std::normal_distribution<double> g(0.0, 2.0);  // m/s per component: non-affine motion
  for (std::size_t i = 0; i < n; ++i) s.set_velocity(i, Vec3(g(gen), g(gen), g(gen)));

  // 40 % axial strain in 4000 steps: the top of the cell moves 2.4e-3 d per step, so the
  // raw test (affine motion included) rebuilds every ~20 steps.
  const int steps = 4000;
  const double shrink = std::pow(0.6, 1.0 / steps);
  s.set_strain_rate(Vec3(0.0, 0.0, std::log(shrink) / dt));
  s.run(1);
  double Lz = Lz0;
  long long missed = 0, checked = 0, raw_rebuilds = 0;
  const long long rebuilds0 = s.rebuild_count();
  std::vector<Vec3> prev = s.particles().x, raw(n, Vec3::Zero());
  for (int k = 0; k < steps; ++k) {
    Lz *= shrink;
    s.set_box(Vec3::Zero(), Vec3(Lx, Lx, Lz));
    s.step();
    const auto& p = s.particles();
    // Brute force over all pairs.
    std::set<std::pair<std::uint32_t, std::uint32_t>> touching;
    for (const auto& pv : s.interacting_pairs())
      if (pv.touching) touching.insert({pv.a, pv.b});
    for (std::size_t i = 0; i < n; ++i)
      for (std::size_t j = i + 1; j < n; ++j) {
        const double rs = p.r[i] + p.r[j];
        if (s.domain().separation(p.x[i], p.x[j]).squaredNorm() < rs * rs) {
          ++checked;
          if (!touching.count({std::uint32_t(i), std::uint32_t(j)})) ++missed;
        }
      }
    // The raw test replayed: displacement including the affine motion (a step moves a
    // particle far less than half the cell, so the minimum image is the displacement).
    double max2 = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      raw[i] += s.domain().separation(prev[i], p.x[i]);
      max2 = std::max(max2, raw[i].squaredNorm());
    }
    if (max2 > 0.25 * skin * skin) {
      ++raw_rebuilds;
      std::fill(raw.begin(), raw.end(), Vec3::Zero());
    }
    prev = p.x;
  }
  const long long rebuilds = s.rebuild_count() - rebuilds0;
  std::printf("tall cell (%zu particles, 5 x 5 x 24 d) squeezed 40 %% in %d steps: %lld rebuilds (raw test: %lld), "
              "%lld overlapping pair-steps checked\n", n, steps, rebuilds, raw_rebuilds, checked);
  EXPECT_EQ(missed, 0);
  EXPECT_GT(checked, 10000);
  EXPECT_GT(rebuilds, 0);
  EXPECT_LT(3 * rebuilds, raw_rebuilds);
}

// The Verlet list holds exactly the pairs closer than r_i + r_j + skin (minimum images),
// counted by brute force over all pairs: in open space, in a periodic cell of many cells,
// and in one with only two cells along an axis (where two neighbour offsets wrap to the
// same cell and the build must not count its particles twice).
TEST(NeighbourList, HoldsExactlyThePairsWithinTheCutoff) {
  const double R = 50e-9, skin = 0.2 * R;
  const double cut = 2.0 * 1.05 * R + skin;  // the build's cell size: 2 r_max + skin
  struct Case {
    const char* name;
    Vec3 L;
    bool periodic;
  };
  for (const Case& c : {Case{"open", Vec3(1.2e-6, 1.2e-6, 1.2e-6), false},
                        Case{"periodic", Vec3(1.2e-6, 1.2e-6, 1.2e-6), true},
                        Case{"periodic, two cells along z", Vec3(1.2e-6, 1.2e-6, 2.5 * cut), true}}) {
    std::mt19937_64 gen(5);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    std::vector<Vec3> x;
    std::vector<double> r;
    for (int k = 0; k < 600; ++k) {  // a gas (overlaps allowed: only the geometry counts)
      x.emplace_back(u(gen) * c.L[0], u(gen) * c.L[1], u(gen) * c.L[2]);
      r.push_back(R * (1.0 + 0.1 * (u(gen) - 0.5)));
    }
    std::size_t want = 0;
    for (std::size_t i = 0; i < x.size(); ++i)
      for (std::size_t j = i + 1; j < x.size(); ++j) {
        Vec3 dx = x[j] - x[i];
        if (c.periodic)
          for (int k = 0; k < 3; ++k) dx[k] -= c.L[k] * std::round(dx[k] / c.L[k]);
        const double rc = r[i] + r[j] + skin;
        want += dx.squaredNorm() < rc * rc;
      }
    dem::Domain dom;
    dom.lo = Vec3::Zero();
    dom.hi = c.L;
    dom.periodic = {c.periodic, c.periodic, c.periodic};
    dem::Guards guards;
    guards.max_overlap = 1e9;
    dem::System s(dem::Particles::spheres(x, r, 6000.0, 1.0), dom, dem::Material{}, dem::Physics{}, skin, guards);
    s.evaluate();
    EXPECT_GT(want, 300u) << c.name;
    EXPECT_EQ(s.pair_count(), want) << c.name;
  }
}

}  // namespace
