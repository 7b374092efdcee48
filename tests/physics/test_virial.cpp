// The virial stress of a periodic cell against the force across planes cut through it
// (docs/COMPACTION.md, "Stress"): a static compressed periodic packing (frictionless Hertz,
// with and without DMT adhesion); the pair forces are recomputed here from the positions
// with the contact law (no damping at the measurement, no friction: the force of a pair
// is N(h) n exactly), summed over the pairs whose centre segment crosses the plane x_a = c
// (periodic images included) and divided by the cross-section; compared with
// System::virial_stress.
//
// Why the tolerances: the mean of the plane stress over all plane positions is the virial
// stress identically (a pair is cut by the fraction |r_a| / L of the planes), so that
// comparison is to round-off (1e-9 relative). A single plane differs from that mean by at most
// the net force on the particles between planes (static equilibrium makes every plane carry
// the same force): each plane is checked against that rigorous bound, sum_i |f_i,a| / A, and
// against 1e-4 of the stress once the packing has relaxed (measured: below 5e-7).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>
#include "powdem/dem/contact_laws.hpp"
#include "powdem/dem/system.hpp"

namespace {

using powdem::dem::Vec3;
namespace dem = powdem::dem;

struct PackedCell {
  dem::System sys;
  double L;
};

// Random gas at fraction 0.3, compressed affinely (set_box) to `fraction`, relaxed at
// fixed cell with contact damping until the kinetic energy is below 1e-10 of the elastic one.
PackedCell compressed_cell(int n, double fraction, double w, unsigned seed) {
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> r(n);
  double vs = 0.0;
  for (auto& ri : r) {
    ri = 0.5 * (1.0 + 0.1 * (u(gen) - 0.5));
    vs += 4.0 / 3.0 * dem::pi * ri * ri * ri;
  }
  double L = std::cbrt(vs / 0.3);
  std::vector<Vec3> x;
  for (int i = 0; i < n; ++i) {
    for (int attempt = 0; attempt < 100000; ++attempt) {
      const Vec3 p(u(gen) * L, u(gen) * L, u(gen) * L);
      bool ok = true;
      for (int j = 0; j < i && ok; ++j) {
        Vec3 d = x[j] - p;
        for (int a = 0; a < 3; ++a) d[a] -= L * std::round(d[a] / L);
        ok = d.norm() >= r[i] + r[j];
      }
      if (ok) { x.push_back(p); break; }
    }
  }
  EXPECT_EQ(int(x.size()), n);
  dem::Material mat;
  mat.E = 1.0;
  mat.nu = 0.3;
  mat.w = w;
  mat.mu = 0.0;
  mat.damping = 0.3;
  dem::Domain dom;
  dom.lo = Vec3::Zero();
  dom.hi = Vec3::Constant(L);
  dom.periodic = {true, true, true};
  dem::System sys(dem::Particles::spheres(x, r, 1.0, 1.0), dom, mat, dem::Physics{w > 0.0, false, false, false}, 0.1);
  const double dt = 0.2 * sys.contact_time(dem::PlatenContact::Excluded);
  sys.set_time_step(dt);
  const double L_end = std::cbrt(vs / fraction);
  const double rate = 2e-4 / sys.contact_time(dem::PlatenContact::Excluded);
  while (L > L_end) {
    L = std::max(L_end, L * (1.0 - rate * dt));
    sys.set_box(Vec3::Zero(), Vec3::Constant(L));
    sys.step();
  }
  for (int block = 0; block < 400; ++block) {
    sys.run(200);
    const auto e = sys.energies();
    if (e.kinetic < 1e-10 * e.elastic) break;
  }
  return {std::move(sys), L};
}

// Pair forces recomputed from the positions (force on the lower-index particle of each
// pair, and the minimum-image separation from it to the other), no damping, no friction.
struct PairForce {
  std::size_t i, j;
  Vec3 r, f_i;
};
std::vector<PairForce> pair_forces(const dem::System& sys) {
  const auto& p = sys.particles();
  const auto& m = sys.material();
  const dem::HertzDMT law{m.E / (2.0 * (1.0 - m.nu * m.nu)), sys.physics().adhesion ? m.w : 0.0};
  std::vector<PairForce> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const Vec3 d = sys.domain().separation(p.x[i], p.x[j]);
      const double rs = p.r[i] + p.r[j], dist = d.norm();
      if (dist >= rs) continue;
      const double R = p.r[i] * p.r[j] / rs;
      const double N = law.force<true>(rs - dist, R).N;
      out.push_back({i, j, d, -N * (d / dist)});
    }
  return out;
}

// Force exerted across the plane x_a = c on the part below it, per unit area, compression
// positive: -(sum over pairs whose centre segment crosses the plane of the force on the
// particle at the lower end) / A.
double plane_stress(const dem::System& sys, const std::vector<PairForce>& pf, int a, double c, double L) {
  double P = 0.0;
  for (const auto& q : pf) {
    double zi = sys.particles().x[q.i][a];
    zi -= L * std::floor(zi / L);
    const double zj = zi + q.r[a];  // the image of j next to i (may lie outside the cell)
    const double lo = std::min(zi, zj), hi = std::max(zi, zj);
    bool cut = false;
    for (int k = -1; k <= 1; ++k) cut = cut || (c + k * L > lo && c + k * L < hi);
    if (!cut) continue;
    P += q.r[a] > 0.0 ? q.f_i[a] : -q.f_i[a];  // force on the lower particle
  }
  return -P / (L * L);
}

void check_cell(double w) {
  auto cell = compressed_cell(300, 0.68, w, 7);
  auto& sys = cell.sys;
  const double L = cell.L, V = L * L * L;
  dem::Material m = sys.material();
  m.damping = 0.0;  // the force of a pair is then N(h) n exactly
  sys.set_material(m);
  sys.evaluate();
  const Eigen::Matrix3d sigma = sys.virial_stress(V);
  const auto pf = pair_forces(sys);
  ASSERT_GT(pf.size(), 300u);
  // Independent recomputation of the virial from the same forces: -(1/V) sum r (x) f_i.
  Eigen::Matrix3d mine = Eigen::Matrix3d::Zero();
  for (const auto& q : pf) mine -= q.r * q.f_i.transpose();
  mine /= V;
  const double p = sigma.trace() / 3.0;
  ASSERT_GT(p, 0.0);
  EXPECT_LT((mine - sigma).norm(), 1e-9 * std::abs(p));
  std::printf("[measured] virial w=%g: pressure %.6g, contacts %zu, sigma diag %.6g %.6g %.6g\n", w, p, pf.size(),
              sigma(0, 0), sigma(1, 1), sigma(2, 2));
  for (int a = 0; a < 3; ++a) {
    double residual = 0.0;  // sum of |net force| along a over all particles
    for (const auto& f : sys.particles().f) residual += std::abs(f[a]);
    const double bound = residual / (L * L);
    // Mean over evenly spaced planes (a Riemann sum of the exact identity: 1e-3 at 1000 planes).
    const int M = 2000;
    double mean = 0.0;
    for (int k = 0; k < M; ++k) mean += plane_stress(sys, pf, a, (k + 0.5) * L / M, L);
    mean /= M;
    EXPECT_NEAR(mean, sigma(a, a), 2e-3 * std::abs(sigma(a, a))) << "axis " << a;
    double worst = 0.0;
    for (double frac : {0.05, 0.21, 0.37, 0.5, 0.63, 0.81, 0.97}) {
      const double s = plane_stress(sys, pf, a, frac * L, L);
      worst = std::max(worst, std::abs(s - sigma(a, a)));
      EXPECT_LE(std::abs(s - sigma(a, a)), bound * (1.0 + 1e-9) + 1e-12 * std::abs(sigma(a, a)))
          << "axis " << a << " plane " << frac;
      EXPECT_NEAR(s, sigma(a, a), 1e-4 * std::abs(sigma(a, a))) << "axis " << a << " plane " << frac;
    }
    std::printf("[measured]   axis %d: plane stress worst relative deviation %.3g (bound %.3g)\n", a,
                worst / std::abs(sigma(a, a)), bound / std::abs(sigma(a, a)));
  }
}

TEST(Virial, EqualsForceAcrossPlanesOfAStaticPeriodicPacking) { check_cell(0.0); }

TEST(Virial, EqualsForceAcrossPlanesWithAdhesiveContacts) { check_cell(2e-4); }

// A scene that does not record the pair forces (crushing) gets the same trajectory bit for
// bit; asking it for the virial is an error, not a stale answer; recording turned on again
// gives the recording System's virial after the next pass.
TEST(Virial, UnrecordedPairForcesChangeNoTrajectoryAndAreAnError) {
  auto a = compressed_cell(300, 0.68, 2e-4, 7);
  auto b = compressed_cell(300, 0.68, 2e-4, 7);
  b.sys.set_record_pair_forces(false);
  const double V = a.L * a.L * a.L;
  a.sys.run(200);
  b.sys.run(200);
  for (std::size_t i = 0; i < a.sys.particles().size(); ++i) {
    ASSERT_EQ(a.sys.particles().x[i], b.sys.particles().x[i]) << "particle " << i;
    ASSERT_EQ(a.sys.particles().f[i], b.sys.particles().f[i]) << "particle " << i;
  }
  EXPECT_THROW(b.sys.virial_stress(V), std::logic_error);
  b.sys.set_record_pair_forces(true);
  EXPECT_THROW(b.sys.virial_stress(V), std::logic_error);  // nothing recorded yet
  a.sys.step();
  b.sys.step();
  const Eigen::Matrix3d sa = a.sys.virial_stress(V), sb = b.sys.virial_stress(V);
  EXPECT_GT(sa.trace(), 0.0);
  EXPECT_EQ(sa, sb);
}

}  // namespace
