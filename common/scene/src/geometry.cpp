#include "powdem/scene/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace powdem::scene {

using dem::Vec3;

std::vector<GapPair> near_pairs(const std::vector<Vec3>& x, const std::vector<double>& r, double tol, double L) {
  const std::size_t N = x.size();
  std::vector<GapPair> out;
  if (N < 2) return out;
  double r_max = 0.0;
  for (double ri : r) r_max = std::max(r_max, ri);
  const double cut = 2.0 * r_max + std::max(tol, 0.0);
  Vec3 lo = x[0], hi = x[0];
  for (const auto& p : x) { lo = lo.cwiseMin(p); hi = hi.cwiseMax(p); }
  const bool per = L > 0.0;
  if (per) { lo.setZero(); hi.setConstant(L); }
  std::array<int, 3> n{};
  for (int k = 0; k < 3; ++k) n[k] = std::clamp(int((hi[k] - lo[k]) / cut), 1, 512);
  if (per) for (int k = 0; k < 3; ++k) if (n[k] < 3) n[k] = 1;
  auto cell_of = [&](const Vec3& p, int k) {
    int c = int(std::floor((p[k] - lo[k]) / (hi[k] - lo[k] + 1e-300) * n[k]));
    return per ? ((c % n[k]) + n[k]) % n[k] : std::clamp(c, 0, n[k] - 1);
  };
  std::vector<std::vector<std::uint32_t>> cells(static_cast<std::size_t>(n[0]) * n[1] * n[2]);
  std::vector<std::array<int, 3>> ci(N);
  for (std::size_t i = 0; i < N; ++i) {
    for (int k = 0; k < 3; ++k) ci[i][k] = cell_of(x[i], k);
    cells[(std::size_t(ci[i][2]) * n[1] + ci[i][1]) * n[0] + ci[i][0]].push_back(std::uint32_t(i));
  }
  std::vector<std::uint32_t> js;
  for (std::size_t i = 0; i < N; ++i) {
    js.clear();
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          std::array<int, 3> q{ci[i][0] + dx, ci[i][1] + dy, ci[i][2] + dz};
          bool ok = true;
          for (int k = 0; k < 3; ++k) {
            if (q[k] < 0 || q[k] >= n[k]) {
              if (per) q[k] = (q[k] + n[k]) % n[k]; else ok = false;
            }
          }
          if (!ok) continue;
          for (auto j : cells[(std::size_t(q[2]) * n[1] + q[1]) * n[0] + q[0]])
            if (j > i) js.push_back(j);
        }
    std::sort(js.begin(), js.end());  // small periodic grids visit a cell more than once
    js.erase(std::unique(js.begin(), js.end()), js.end());
    for (auto j : js) {
      Vec3 d = x[j] - x[i];
      if (per) for (int k = 0; k < 3; ++k) d[k] -= L * std::round(d[k] / L);
      const double gap = d.norm() - r[i] - r[j];
      if (gap < tol) out.push_back({std::uint32_t(i), j, gap});
    }
  }
  return out;
}

OverlapLimitResult limit_overlaps(std::vector<Vec3>& x, const std::vector<double>& r, const OverlapLimit& o,
                                  double L) {
  OverlapLimitResult res;
  for (int sweep = 0; sweep < o.max_sweeps; ++sweep) {
    double worst = 0.0;
    for (const auto& gp : near_pairs(x, r, -o.h_max, L)) {
      Vec3 d = x[gp.b] - x[gp.a];
      if (L > 0.0) for (int k = 0; k < 3; ++k) d[k] -= L * std::round(d[k] / L);
      const double dist = d.norm(), h = r[gp.a] + r[gp.b] - dist;
      if (h <= o.h_max || dist <= 0.0) continue;
      worst = std::max(worst, h);
      const Vec3 push = (0.5 * (h - o.h_max + o.margin) / dist) * d;
      x[gp.a] -= push;
      x[gp.b] += push;
      ++res.pushes;
    }
    if (sweep == 0) res.worst_before = worst;
    if (worst < o.stop) break;
  }
  if (L > 0.0)
    for (auto& xi : x)
      for (int k = 0; k < 3; ++k) xi[k] -= L * std::floor(xi[k] / L);
  return res;
}

double solid_fraction_in_sphere(const std::vector<Vec3>& x, const std::vector<double>& r, const Vec3& c, double Rp) {
  double v = 0.0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double d = (x[i] - c).norm(), a = r[i];
    if (d >= Rp + a) continue;
    if (d + a <= Rp) { v += 4.0 / 3.0 * dem::pi * a * a * a; continue; }
    if (d + Rp <= a) { v += 4.0 / 3.0 * dem::pi * Rp * Rp * Rp; continue; }
    // Lens of two intersecting spheres (radii Rp and a, centre distance d).
    const double t = Rp + a - d;
    v += dem::pi * t * t * (d * d + 2.0 * d * a - 3.0 * a * a + 2.0 * d * Rp + 6.0 * a * Rp - 3.0 * Rp * Rp) / (12.0 * d);
  }
  return v / (4.0 / 3.0 * dem::pi * Rp * Rp * Rp);
}

}  // namespace powdem::scene
