#pragma once
// A small compressed cluster between two platens (jittered lattice, slight overlaps) and a
// random periodic gas, for invariance, stability and checkpoint tests.
#include <cstdint>
#include <random>
#include <vector>
#include "pair_fixture.hpp"

namespace powdem::test {

// n spheres of radius R (1 +- 5 %) at uniformly random positions in the periodic cube
// [0, L)^3, drawn from mt19937_64(seed) (per sphere: x, y, z, then its radius). A gas: the
// first overlaps are large, so its Systems need a lenient overlap guard.
struct PeriodicGas {
  std::vector<Vec3> x;
  std::vector<double> r;
  dem::Domain domain;
};
inline PeriodicGas periodic_gas(int n, double L, double R, std::uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  PeriodicGas g;
  for (int i = 0; i < n; ++i) {
    g.x.emplace_back(u(gen) * L, u(gen) * L, u(gen) * L);
    g.r.push_back(R * (1.0 + 0.1 * (u(gen) - 0.5)));
  }
  g.domain.lo = Vec3::Zero();
  g.domain.hi = Vec3::Constant(L);
  g.domain.periodic = {true, true, true};
  return g;
}

inline dem::System cluster(int n_side, dem::Physics ph, double R = 50e-9, std::uint64_t seed = 7,
                           double spacing = 1.98, double platen_speed = 0.5, bool with_platens = true) {
  std::mt19937_64 rng(seed);
  auto u = [&] { return double(rng() >> 11) * 0x1.0p-53 - 0.5; };
  std::vector<Vec3> x;
  std::vector<double> r;
  for (int i = 0; i < n_side; ++i)
    for (int j = 0; j < n_side; ++j)
      for (int k = 0; k < n_side; ++k) {
        x.emplace_back(Vec3(i, j, k) * spacing * R + Vec3(u(), u(), u()) * 0.02 * R);
        r.push_back(R * (1.0 + 0.1 * u()));
      }
  auto p = dem::Particles::spheres(x, r, 6000.0, 1.0);
  auto m = material(true);
  m.damping = 0.05;
  dem::System s(std::move(p), open_domain(), m, ph, 0.1 * 2 * R);
  const double top = (n_side - 1) * spacing * R + R * 0.98;
  dem::Platen lo, hi;
  lo.point = Vec3(0, 0, -R * 0.98);
  lo.normal = Vec3::UnitZ();
  lo.velocity = Vec3(0, 0, platen_speed);
  hi.point = Vec3(0, 0, top);
  hi.normal = -Vec3::UnitZ();
  hi.velocity = Vec3(0, 0, -platen_speed);
  if (with_platens) {
    s.add_platen(lo);
    s.add_platen(hi);
  }
  if (ph.bonds) s.bond_touching_pairs(1e-3 * R);
  s.set_time_step(0.2 * s.contact_time(dem::PlatenContact::Included));
  return s;
}

}  // namespace powdem::test
