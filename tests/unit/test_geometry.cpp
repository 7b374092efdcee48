// Scene geometry (common/scene/src/geometry.cpp): near_pairs against brute force, open and
// periodic; solid_fraction_in_sphere against closed forms and Monte Carlo.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <tuple>
#include <vector>

#include "powdem/scene/geometry.hpp"

using powdem::dem::pi;
using powdem::dem::Vec3;
using powdem::scene::GapPair;
using powdem::scene::near_pairs;
using powdem::scene::near_pairs_grid_cells;
using powdem::scene::solid_fraction_in_sphere;

namespace {

struct Cloud {
  std::vector<Vec3> x;
  std::vector<double> r;
};

// Random spheres (overlaps allowed) in [0, side)^3, radii in [0.45, 0.55].
Cloud random_cloud(int n, Vec3 side, unsigned seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Cloud c;
  for (int i = 0; i < n; ++i) {
    c.x.emplace_back(u(g) * side.x(), u(g) * side.y(), u(g) * side.z());
    c.r.push_back(0.45 + 0.1 * u(g));
  }
  return c;
}

std::vector<GapPair> brute_pairs(const Cloud& c, double tol, double L) {
  std::vector<GapPair> out;
  for (std::size_t i = 0; i < c.x.size(); ++i)
    for (std::size_t j = i + 1; j < c.x.size(); ++j) {
      Vec3 d = c.x[j] - c.x[i];
      if (L > 0) for (int k = 0; k < 3; ++k) d[k] -= L * std::round(d[k] / L);
      const double gap = d.norm() - c.r[i] - c.r[j];
      if (gap < tol) out.push_back({std::uint32_t(i), std::uint32_t(j), gap});
    }
  return out;  // already sorted by (a, b)
}

void expect_same_pairs(const std::vector<GapPair>& got, const std::vector<GapPair>& want) {
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t k = 0; k < got.size(); ++k) {
    EXPECT_EQ(got[k].a, want[k].a) << k;
    EXPECT_EQ(got[k].b, want[k].b) << k;
    EXPECT_NEAR(got[k].gap, want[k].gap, 1e-12) << k;
  }
}

// Volume of a spherical cap of height h (0 <= h <= 2R) of a sphere of radius R.
double cap(double R, double h) { return pi * h * h * (3.0 * R - h) / 3.0; }

// Intersection of the probe (radius Rp, at the origin) and a sphere (radius a, distance d)
// as the sum of two caps cut by the radical plane: an independent closed form.
double lens_by_caps(double Rp, double a, double d) {
  const double x0 = (d * d + Rp * Rp - a * a) / (2.0 * d);  // plane, from the probe centre
  return cap(Rp, Rp - x0) + cap(a, a - (d - x0));
}

double sphere_volume(double r) { return 4.0 / 3.0 * pi * r * r * r; }

}  // namespace

TEST(NearPairs, OpenSpaceMatchesBruteForce) {
  const Cloud c = random_cloud(400, Vec3(8, 8, 8), 11);
  for (double tol : {0.0, 0.05, 0.3}) {
    SCOPED_TRACE(tol);
    const auto want = brute_pairs(c, tol, 0.0);
    EXPECT_GT(want.size(), 10u);
    expect_same_pairs(near_pairs(c.x, c.r, tol, 0.0), want);
  }
}

TEST(NearPairs, OpenFlatAndElongatedClouds) {
  // One axis thinner than a cell (a single layer of cells) and one long axis.
  Cloud c = random_cloud(300, Vec3(30, 4, 0.5), 5);
  expect_same_pairs(near_pairs(c.x, c.r, 0.1, 0.0), brute_pairs(c, 0.1, 0.0));
  // All on one point: every pair overlaps.
  Cloud same;
  for (int i = 0; i < 5; ++i) { same.x.emplace_back(1, 2, 3); same.r.push_back(0.5); }
  const auto p = near_pairs(same.x, same.r, 0.0, 0.0);
  EXPECT_EQ(p.size(), 10u);
  expect_same_pairs(p, brute_pairs(same, 0.0, 0.0));
  // Fewer than two particles: nothing.
  EXPECT_TRUE(near_pairs({Vec3(0, 0, 0)}, {0.5}, 1.0, 0.0).empty());
}

TEST(NearPairs, SparseCloudSpreadFarApartKeepsASmallGrid) {
  // 60 particles spread over 1e5 radii (a nonsensical material once spread a sample so): the
  // cutoff-wide grid would be 512^3 cells; it is capped at 4 N and finds the same pairs.
  Cloud c = random_cloud(60, Vec3::Constant(1e5), 7);
  c.x[1] = c.x[0] + Vec3(0.9, 0, 0);  // two pairs that do overlap, wherever the others are
  c.x[3] = c.x[2] + Vec3(0, 0.5, 0.4);
  for (double tol : {0.0, 1.0}) {
    SCOPED_TRACE(tol);
    EXPECT_LE(near_pairs_grid_cells(c.x, c.r, tol, 0.0), 240u);
    const auto want = brute_pairs(c, tol, 0.0);
    EXPECT_GE(want.size(), 2u);
    expect_same_pairs(near_pairs(c.x, c.r, tol, 0.0), want);
  }
  // A dense cloud keeps its cutoff-wide cells (8 / (2 r_max + tol) per axis).
  const Cloud dense = random_cloud(400, Vec3(8, 8, 8), 11);
  const std::size_t cells = near_pairs_grid_cells(dense.x, dense.r, 0.05, 0.0);
  EXPECT_EQ(cells, 216u);  // 6 per axis: floor(7.9x / 1.15)
  // A flat cloud keeps a single layer of cells when capped.
  Cloud flat = random_cloud(50, Vec3(1e4, 1e4, 0.5), 3);
  expect_same_pairs(near_pairs(flat.x, flat.r, 0.1, 0.0), brute_pairs(flat, 0.1, 0.0));
  EXPECT_LE(near_pairs_grid_cells(flat.x, flat.r, 0.1, 0.0), 200u);
}

TEST(NearPairs, PeriodicMatchesMinimumImageBruteForce) {
  // L = 7.3: 6 cells per axis; L = 3.1: fewer than 3 cells, one cell per axis.
  for (double L : {7.3, 3.1}) {
    SCOPED_TRACE(L);
    const Cloud c = random_cloud(L > 5 ? 500 : 40, Vec3::Constant(L), 23);
    for (double tol : {0.0, 0.1}) {
      const auto want = brute_pairs(c, tol, L);
      EXPECT_GT(want.size(), 5u);
      expect_same_pairs(near_pairs(c.x, c.r, tol, L), want);
    }
  }
}

TEST(NearPairs, PeriodicPairAcrossTheFaces) {
  // Two spheres near opposite faces (and a corner) touch through the boundary only.
  const double L = 10.0;
  const std::vector<Vec3> x{Vec3(0.1, 5, 5), Vec3(9.2, 5, 5), Vec3(0.2, 0.2, 0.2), Vec3(9.9, 9.9, 9.9)};
  const std::vector<double> r{0.5, 0.5, 0.5, 0.5};
  const auto per = near_pairs(x, r, 1e-9, L);
  ASSERT_EQ(per.size(), 2u);
  EXPECT_EQ(per[0].a, 0u); EXPECT_EQ(per[0].b, 1u); EXPECT_NEAR(per[0].gap, -0.1, 1e-12);
  EXPECT_EQ(per[1].a, 2u); EXPECT_EQ(per[1].b, 3u); EXPECT_NEAR(per[1].gap, std::sqrt(3.0) * 0.3 - 1.0, 1e-12);
  EXPECT_TRUE(near_pairs(x, r, 1e-9, 0.0).empty());  // open space: far apart
}

TEST(SolidFraction, WholeSpheresInsideOutsideAndEnclosing) {
  // Fully inside: its volume fraction (a / Rp)^3; outside: nothing.
  EXPECT_NEAR(solid_fraction_in_sphere({Vec3(0.3, -0.2, 0.1)}, {0.5}, Vec3::Zero(), 2.0), 0.125 * 0.125, 1e-15);
  EXPECT_DOUBLE_EQ(solid_fraction_in_sphere({Vec3(3, 0, 0)}, {0.5}, Vec3::Zero(), 2.0), 0.0);
  // Just touching from outside (d = Rp + a): nothing; from inside (d + a = Rp): whole.
  EXPECT_DOUBLE_EQ(solid_fraction_in_sphere({Vec3(0, 2.5, 0)}, {0.5}, Vec3::Zero(), 2.0), 0.0);
  EXPECT_NEAR(solid_fraction_in_sphere({Vec3(0, 1.5, 0)}, {0.5}, Vec3::Zero(), 2.0), 1.0 / 64.0, 1e-15);
  // A particle enclosing the probe: the probe is full.
  EXPECT_DOUBLE_EQ(solid_fraction_in_sphere({Vec3(0.1, 0, 0)}, {3.0}, Vec3::Zero(), 1.0), 1.0);
  // Several whole spheres add up; the probe centre matters, not the origin.
  const std::vector<Vec3> xs{Vec3(10.5, 0, 0), Vec3(9.5, 0, 0), Vec3(10, 0.7, 0.3)};
  const std::vector<double> rs{0.3, 0.4, 0.2};
  EXPECT_NEAR(solid_fraction_in_sphere(xs, rs, Vec3(10, 0, 0), 2.0), (0.027 + 0.064 + 0.008) / 8.0, 1e-14);
}

TEST(SolidFraction, EqualSpheresCentredOnTheBoundaryGiveFiveTwelfthsPiR3) {
  // d = Rp = a = r: the lens is two caps of height r/2, 2 * pi (r/2)^2 (3r - r/2)/3 =
  // 5/12 pi r^3, i.e. a fraction 5/16 of the probe.
  for (double r : {1.0, 0.37, 2e-8}) {
    const double f = solid_fraction_in_sphere({Vec3(r, 0, 0)}, {r}, Vec3::Zero(), r);
    EXPECT_NEAR(f, 5.0 / 16.0, 1e-13) << r;
    EXPECT_NEAR(f * sphere_volume(r), 5.0 / 12.0 * pi * r * r * r, 1e-13 * r * r * r);
  }
}

TEST(SolidFraction, CutSpheresMatchTwoCapsClosedForm) {
  // Centre outside the probe, centre inside, small and large particles, cap heights on both
  // sides of a hemisphere.
  const double Rp = 1.0;
  for (auto [a, d] : {std::pair{0.4, 0.9}, {0.4, 1.3}, {0.4, 0.7}, {0.9, 0.5}, {1.5, 1.0}, {2.0, 2.5}, {0.5, 1.45}}) {
    const double want = lens_by_caps(Rp, a, d) / sphere_volume(Rp);
    const Vec3 dir = Vec3(1, 2, -2).normalized();
    const Vec3 c(0.3, -0.1, 4.0);
    EXPECT_NEAR(solid_fraction_in_sphere({c + d * dir}, {a}, c, Rp), want, 1e-13) << "a " << a << " d " << d;
  }
}

TEST(SolidFraction, SeveralCutSpheresMatchMonteCarlo) {
  // A few overlapping-free spheres straddling the probe surface; 4e6 uniform points in the
  // probe's bounding cube, standard error ~ sqrt(p(1-p)/n_in) ~ 4e-4.
  const std::vector<Vec3> x{Vec3(0.9, 0, 0), Vec3(-0.8, 0.3, 0), Vec3(0, 0, 0), Vec3(0, -0.95, 0.4)};
  const std::vector<double> r{0.35, 0.4, 0.3, 0.25};
  const double Rp = 1.0;
  std::mt19937_64 g(3);
  std::uniform_real_distribution<double> u(-Rp, Rp);
  long long in_probe = 0, in_solid = 0;
  for (int k = 0; k < 4'000'000; ++k) {
    const Vec3 p(u(g), u(g), u(g));
    if (p.squaredNorm() > Rp * Rp) continue;
    ++in_probe;
    for (std::size_t i = 0; i < x.size(); ++i)
      if ((p - x[i]).squaredNorm() < r[i] * r[i]) { ++in_solid; break; }
  }
  const double mc = double(in_solid) / double(in_probe);
  const double se = std::sqrt(mc * (1 - mc) / double(in_probe));
  EXPECT_NEAR(solid_fraction_in_sphere(x, r, Vec3::Zero(), Rp), mc, 5.0 * se);
}

TEST(OverlapLimit, PairPushedSymmetricallyToTheLimit) {
  // Two unit spheres 0.1 deep: pushed apart along x to an overlap of exactly h_max, each by
  // half of the excess; the centroid does not move.
  std::vector<Vec3> x{Vec3(0, 0, 0), Vec3(1.9, 0, 0)};
  const std::vector<double> r{1.0, 1.0};
  const auto res = powdem::scene::limit_overlaps(x, r, {0.02, 0.0, 0.0202, 50});
  EXPECT_GE(res.pushes, 1);  // a second, rounding-size push may follow in the next sweep
  EXPECT_LE(res.pushes, 2);
  EXPECT_NEAR(res.worst_before, 0.1, 1e-12);
  EXPECT_NEAR(2.0 - (x[1] - x[0]).norm(), 0.02, 1e-12);
  EXPECT_NEAR(x[0].x() + x[1].x(), 1.9, 1e-12);
  EXPECT_EQ(x[0].y(), 0.0);
}

TEST(OverlapLimit, ChainRelaxesAndPeriodicPairAcrossAFace) {
  // A row of three, each contact 0.2 deep: Gauss-Seidel sweeps bring every pair to at most
  // the stop level.
  std::vector<Vec3> x{Vec3(0, 0, 0), Vec3(1.8, 0, 0), Vec3(3.6, 0, 0)};
  const std::vector<double> r{1.0, 1.0, 1.0};
  powdem::scene::limit_overlaps(x, r, {0.0, 1e-7, 1e-6, 2000});
  for (const auto& gp : near_pairs(x, r, 0.0)) EXPECT_GT(gp.gap, -1e-6);
  // Periodic cube of 10: spheres at x = 0.5 and 9.4 overlap by 0.1 through the face; they
  // are separated along the minimum image and wrapped back into [0, 10).
  std::vector<Vec3> y{Vec3(0.5, 5, 5), Vec3(9.4, 5, 5)};
  powdem::scene::limit_overlaps(y, r, {0.0, 1e-7, 1e-6, 2000}, 10.0);
  for (const auto& p : y) { EXPECT_GE(p.x(), 0.0); EXPECT_LT(p.x(), 10.0); }
  const auto pairs = near_pairs(y, r, 1e-3, 10.0);
  ASSERT_EQ(pairs.size(), 1u);
  EXPECT_GT(pairs[0].gap, -1e-6);
  EXPECT_LT(pairs[0].gap, 1e-3);
}
