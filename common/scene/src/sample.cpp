#include "powdem/scene/sample.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include "powdem/scene/geometry.hpp"
#include "powdem/scene/random.hpp"

namespace powdem::scene {

using dem::Vec3;

Sample cut_sample(const Packing& packing, int n, std::uint64_t seed, double diameter) {
  const std::size_t N = packing.x.size();
  if (n < 1 || std::size_t(n) > N)
    throw std::invalid_argument("sample of " + std::to_string(n) + " particles from a packing of " + std::to_string(N));
  Rng rng(seed ^ 0x5a3c1e2d4b6f7089ull);
  const double L = packing.L;
  const Vec3 c(rng.uniform() * L, rng.uniform() * L, rng.uniform() * L);
  std::vector<std::pair<double, std::uint32_t>> dist(N);
  std::vector<Vec3> rel(N);
  for (std::size_t i = 0; i < N; ++i) {
    Vec3 d = packing.x[i] - c;
    for (int k = 0; k < 3; ++k) d[k] -= L * std::round(d[k] / L);  // nearest image
    rel[i] = d;
    dist[i] = {d.squaredNorm(), std::uint32_t(i)};
  }
  std::partial_sort(dist.begin(), dist.begin() + n, dist.end());
  std::vector<std::uint32_t> chosen(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) chosen[std::size_t(k)] = dist[std::size_t(k)].second;
  std::vector<Vec3> chosen_x(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) chosen_x[std::size_t(k)] = rel[chosen[std::size_t(k)]];
  Sample s;
  for (const std::uint32_t k : spatial_order(chosen_x)) {
    s.x.push_back(rel[chosen[k]] * diameter);
    s.r.push_back(packing.r[chosen[k]] * diameter);
  }
  centre_on_centroid(s);
  return s;
}

namespace {
// Recursive coordinate bisection of idx[b, e) (a leaf: at most kLeaf particles, by index).
// Each half is the unique set of the smallest (coordinate, index) and each leaf is sorted,
// so the order does not depend on how the standard library arranges nth_element's output.
void bisect(const std::vector<Vec3>& x, std::vector<std::uint32_t>& idx, std::size_t b, std::size_t e) {
  constexpr std::size_t kLeaf = 16;
  if (e - b <= kLeaf) {
    std::sort(idx.begin() + std::ptrdiff_t(b), idx.begin() + std::ptrdiff_t(e));
    return;
  }
  Vec3 lo = x[idx[b]], hi = lo;
  for (std::size_t q = b; q < e; ++q) {
    lo = lo.cwiseMin(x[idx[q]]);
    hi = hi.cwiseMax(x[idx[q]]);
  }
  int axis = 0;
  (hi - lo).maxCoeff(&axis);
  const std::size_t m = b + (e - b) / 2;
  // (ties by index: the order depends on the positions only)
  std::nth_element(idx.begin() + std::ptrdiff_t(b), idx.begin() + std::ptrdiff_t(m), idx.begin() + std::ptrdiff_t(e),
                   [&](std::uint32_t a, std::uint32_t c) {
                     return x[a][axis] < x[c][axis] || (x[a][axis] == x[c][axis] && a < c);
                   });
  bisect(x, idx, b, m);
  bisect(x, idx, m, e);
}
}  // namespace

std::vector<std::uint32_t> spatial_order(const std::vector<Vec3>& x) {
  std::vector<std::uint32_t> idx(x.size());
  std::iota(idx.begin(), idx.end(), 0u);
  bisect(x, idx, 0, idx.size());
  return idx;
}

void centre_on_centroid(Sample& s) {
  if (s.x.empty()) return;
  Vec3 centroid = Vec3::Zero();
  for (const auto& x : s.x) centroid += x;
  centroid /= double(s.x.size());
  for (auto& x : s.x) x -= centroid;
}

dem::Domain open_box(const Sample& s) {
  dem::Domain d;
  const double R = sample_radius(s);
  d.lo = Vec3::Constant(-4.0 * R);
  d.hi = Vec3::Constant(4.0 * R);
  return d;
}

double sample_radius(const Sample& s) {
  double R = 0.0;
  for (std::size_t i = 0; i < s.x.size(); ++i) R = std::max(R, s.x[i].norm() + s.r[i]);
  return R;
}

double equivalent_radius(const Sample& s) {
  double v_solid = 0.0;
  for (double r : s.r) v_solid += 4.0 / 3.0 * dem::pi * r * r * r;
  return std::cbrt(3.0 * v_solid / (4.0 * dem::pi * internal_density(s)));
}

double internal_density(const Sample& s) {
  Vec3 c = Vec3::Zero();
  for (const auto& x : s.x) c += x;
  c /= double(s.x.size());
  return solid_fraction_in_sphere(s.x, s.r, c, 0.7 * sample_radius(s));
}

double mean_diameter(const Sample& s) {
  return 2.0 * std::accumulate(s.r.begin(), s.r.end(), 0.0) / double(s.r.size());
}

dem::Material engine_material(const Material& m, double damping) {
  dem::Material e;
  e.E = m.E;
  e.nu = m.nu;
  e.w = 2.0 * m.gamma;
  e.mu = m.mu;
  e.sigma_b = m.sigma_b;
  e.a_star = m.bond_radius;
  e.f_N = m.f_N;
  e.f_T = m.f_T;
  e.damping = damping;
  e.platen_adhesion = m.platen_adhesion;
  e.platen_friction = m.platen_friction;
  return e;
}

namespace {
void scale_positions(Sample& s, double f) {
  for (auto& x : s.x) x *= f;
}
}  // namespace


Preparation prepare_agglomerate(const Sample& s, const Material& m, const Numerics& num, bool approach) {
  Preparation out;
  out.sample = s;
  const double d = mean_diameter(s), Rs = 0.25 * d;  // R* of two mean spheres
  const double w = 2.0 * m.gamma;
  double h_e = 0.0;
  if (w > 0.0) {
    const double a_e = std::cbrt(3.0 * dem::pi * w * Rs * Rs * (1.0 - m.nu * m.nu) / m.E);
    h_e = a_e * a_e / Rs;
  }
  if (approach && h_e > 0.0) {
    out.shrink = 1.0 - h_e / d;
    scale_positions(out.sample, out.shrink);
  }
  // Particles that start deeper than a few equilibrium indentations (a sample from another
  // code, or a hand-made one) store elastic energy that the relaxation would release as
  // a burst, throwing surface particles off: such pairs are first brought geometrically to
  // 2 h_e (1e-3 d without adhesion), then relaxed dynamically.
  const double h_cap = std::max(2.0 * h_e, 1e-3 * d);
  const auto lim = limit_overlaps(out.sample.x, out.sample.r, OverlapLimit{h_cap, 0.0, 1.01 * h_cap, 200});
  out.overlaps_limited = lim.pushes;
  out.initial_max_overlap = lim.worst_before;
  // Relaxation to rest: adhesion, friction, strong contact damping, no platens.
  auto mat = engine_material(m, 0.5);
  dem::Physics ph{w > 0.0, m.mu > 0.0, false, num.rotations};
  auto parts = dem::Particles::spheres(out.sample.x, out.sample.r, m.density, 1.0);
  // A rattler (a particle with no contact) may drift while the rest settles, or be thrown
  // off: it is frozen if it leaves the +-4 R_s box, and put back where it was (below).
  dem::Guards guards;
  guards.freeze_escaped = true;
  guards.max_overlap = num.max_overlap;
  dem::System sys(std::move(parts), open_box(out.sample), mat, ph, num.skin * d, guards);
  const double t_c = sys.contact_time(dem::PlatenContact::Excluded);
  sys.set_time_step(num.dt_safety * t_c);
  // Rest: kinetic energy below 1e-4 of the elastic energy, checked every 200 steps (at
  // most 100000 steps; whether rest was reached is reported).
  out.relaxed = false;
  for (int block = 0; block < 500; ++block) {
    sys.run(200);
    const auto e = sys.energies();
    out.relax_ratio = e.elastic > 0.0 ? e.kinetic / e.elastic : 0.0;
    if (e.kinetic <= 1e-4 * e.elastic) { out.relaxed = true; break; }
  }
  out.relax_steps = sys.step_count();
  const auto z = sys.coordination();
  for (std::size_t i = 0; i < z.size(); ++i)
    if (z[i] > 0) out.sample.x[i] = sys.particles().x[i];
  return out;
}

Preparation prepare_aggregate(const Sample& s, const Material& m) {
  Preparation out;
  out.sample = s;
  const double d = mean_diameter(s);
  const auto candidates = near_pairs(s.x, s.r, 0.1 * d);
  // Mean geometric a* = sqrt(h/R*) over overlapping pairs after scaling positions by f.
  auto mean_a_star = [&](double f) {
    double sum = 0.0;
    int cnt = 0;
    for (const auto& gp : candidates) {
      const double dist = f * (s.x[gp.b] - s.x[gp.a]).norm();
      const double h = s.r[gp.a] + s.r[gp.b] - dist;
      if (h <= 0.0) continue;
      const double R = s.r[gp.a] * s.r[gp.b] / (s.r[gp.a] + s.r[gp.b]);
      sum += std::sqrt(h / R);
      ++cnt;
    }
    return cnt ? sum / cnt : 0.0;
  };
  double lo = 0.8, hi = 1.0;  // mean a* decreases with f
  for (int it = 0; it < 60; ++it) {
    const double mid = 0.5 * (lo + hi);
    (mean_a_star(mid) > m.bond_radius ? lo : hi) = mid;
  }
  out.shrink = 0.5 * (lo + hi);
  out.mean_a_star = mean_a_star(out.shrink);
  scale_positions(out.sample, out.shrink);
  return out;
}

}  // namespace powdem::scene
