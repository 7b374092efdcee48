#include "powdem/scene/geometry.hpp"

#include <algorithm>
#include <cmath>

namespace powdem::scene {

using dem::Vec3;

namespace {

// The cell grid of near_pairs: its box (lo, hi) and cells per axis. Cells are at least `cut`
// wide (so every pair within the cutoff is in neighbouring cells) and, for a sparse cloud,
// wider: the grid has at most max(27, 4 N) cells, whatever the spread of the positions (60
// particles spread over centimetres by a nonsensical material once asked for 512^3 cells of
// empty vectors, 3.2 GB). Coarser cells change the work, not the pairs found.
struct Grid {
  Vec3 lo, hi;
  std::array<int, 3> n{};
};

Grid make_grid(const std::vector<Vec3>& x, const std::vector<double>& r, double tol, double L) {
  Grid g;
  double r_max = 0.0;
  for (double ri : r) r_max = std::max(r_max, ri);
  const double cut = 2.0 * r_max + std::max(tol, 0.0);
  g.lo = x[0];
  g.hi = x[0];
  for (const auto& p : x) { g.lo = g.lo.cwiseMin(p); g.hi = g.hi.cwiseMax(p); }
  const bool per = L > 0.0;
  if (per) { g.lo.setZero(); g.hi.setConstant(L); }
  double m[3];
  for (int k = 0; k < 3; ++k) m[k] = std::clamp(std::floor((g.hi[k] - g.lo[k]) / cut), 1.0, 512.0);
  const double cap = std::max(27.0, 4.0 * double(x.size()));
  if (m[0] * m[1] * m[2] > cap) {
    // Shrink every axis by the same factor (flat clouds keep their single layer), rounding
    // down, so cells only get wider; repeat while rounding left too many.
    double f = std::cbrt(cap / (m[0] * m[1] * m[2]));
    while (m[0] * m[1] * m[2] > cap) {
      for (int k = 0; k < 3; ++k) m[k] = std::max(1.0, std::floor(m[k] * f));
      f = 0.9;
    }
  }
  for (int k = 0; k < 3; ++k) g.n[k] = int(m[k]);
  if (per) for (int k = 0; k < 3; ++k) if (g.n[k] < 3) g.n[k] = 1;
  return g;
}

}  // namespace

std::size_t near_pairs_grid_cells(const std::vector<Vec3>& x, const std::vector<double>& r, double tol, double L) {
  if (x.size() < 2) return 0;
  const Grid g = make_grid(x, r, tol, L);
  return std::size_t(g.n[0]) * std::size_t(g.n[1]) * std::size_t(g.n[2]);
}

std::vector<GapPair> near_pairs(const std::vector<Vec3>& x, const std::vector<double>& r, double tol, double L) {
  const std::size_t N = x.size();
  std::vector<GapPair> out;
  if (N < 2) return out;
  const bool per = L > 0.0;
  const Grid g = make_grid(x, r, tol, L);
  const Vec3 lo = g.lo, hi = g.hi;
  const std::array<int, 3> n = g.n;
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
