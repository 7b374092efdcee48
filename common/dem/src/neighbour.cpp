// Cell list + Verlet list with a skin. The list is rebuilt only when some particle moved
// more than half the skin since the last build (checked by the integrator). The pair order
// is canonical (i ascending, then j ascending) whatever the thread count, and contact
// history is carried over by pair key; bonded pairs (intact, broken or resumed) are never
// dropped from the list, so a bridge's history lives as long as the System.
#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <omp.h>
#include "impl.hpp"

namespace powdem::dem {


void System::Impl::build() {
  const int nth = engine_threads();
  build_begin(nth);
#pragma omp parallel num_threads(nth)
  build_candidates(omp_get_thread_num(), omp_get_num_threads());
  build_end();
}

// Serial part: wrap positions, size the grid, sort particles by cell.
void System::Impl::build_begin(int threads) {
  const std::size_t N = particles.size();
  for (auto& x : particles.x) domain.wrap(x);

  double r_max = 0.0;
  for (double r : particles.r) r_max = std::max(r_max, r);
  const double cut = 2.0 * r_max + skin;
  r_max_at_build = r_max;

  Grid& g = scratch.grid;
  g = Grid{};
  Vec3 lo = domain.lo, hi = domain.hi;
  for (int k = 0; k < 3; ++k) {
    if (!domain.periodic[k]) {
      lo[k] = hi[k] = N ? particles.x[0][k] : 0.0;
      for (const auto& x : particles.x) { lo[k] = std::min(lo[k], x[k]); hi[k] = std::max(hi[k], x[k]); }
      hi[k] += 1e-9 * cut;
    } else if (hi[k] - lo[k] < 2.0 * cut) {
      throw NumericalError("periodic cell too small: length " + std::to_string(hi[k] - lo[k]) +
                           " m along axis " + std::to_string(k) + " is below twice the cutoff " +
                           std::to_string(cut) + " m");
    }
    const double L = hi[k] - lo[k];
    g.n[k] = std::max(1, std::min(int(L / cut), 1 << 10));
    g.size[k] = L > 0 ? L / g.n[k] : cut;
  }
  // Particles far from the rest on an open axis (thrown off, frozen after escaping) would
  // make the grid mostly empty cells: coarser cells on the open axes keep it O(N). The
  // pair list does not depend on the grid (candidates are sorted per particle).
  const double budget = std::max(64.0, 16.0 * double(N));
  const double cells = double(g.n[0]) * g.n[1] * g.n[2];
  const int open_axes = int(!domain.periodic[0]) + int(!domain.periodic[1]) + int(!domain.periodic[2]);
  if (cells > budget && open_axes > 0) {
    const double f = std::pow(cells / budget, 1.0 / open_axes);
    for (int k = 0; k < 3; ++k) {
      if (domain.periodic[k]) continue;
      g.n[k] = std::max(1, int(g.n[k] / f));
      g.size[k] = (hi[k] - lo[k]) / g.n[k];
    }
  }
  g.lo = lo;
  const int ncell = g.n[0] * g.n[1] * g.n[2];

  // Counting sort of particles by cell (stable: ascending index inside a cell).
  auto& cell_of = scratch.cell_of;
  auto& start = scratch.start;
  cell_of.resize(N);
  start.assign(std::size_t(ncell) + 1, 0);
  for (std::size_t i = 0; i < N; ++i) { cell_of[i] = g.index(particles.x[i], domain.periodic); ++start[cell_of[i] + 1]; }
  for (int c = 0; c < ncell; ++c) start[c + 1] += start[c];
  auto& sorted = scratch.sorted;
  sorted.resize(N);
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (std::size_t i = 0; i < N; ++i) sorted[fill[cell_of[i]]++] = std::uint32_t(i);
  }

  scratch.local.resize(std::size_t(threads));
  for (auto& l : scratch.local) l.clear();
}

// Candidate pairs of the particles [N tid / nt, N (tid + 1) / nt), each particle's sorted
// by j: the chunks joined in order give the same list whatever the thread count.
void System::Impl::build_candidates(int tid, int nt) {
  const std::size_t N = particles.size();
  const Grid& g = scratch.grid;
  const auto& cell_of = scratch.cell_of;
  const auto& start = scratch.start;
  const auto& sorted = scratch.sorted;
  // Neighbour cells of each cell, without duplicates (small periodic grids: with fewer
  // than 3 cells along a periodic axis, two offsets wrap to the same cell).
  const bool may_repeat = [&] {
    for (int k = 0; k < 3; ++k)
      if (domain.periodic[k] && g.n[k] < 3) return true;
    return false;
  }();
  auto neighbours = [&](int c, std::array<int, 27>& out) {
    const int cx = c % g.n[0], cy = (c / g.n[0]) % g.n[1], cz = c / (g.n[0] * g.n[1]);
    int cnt = 0;
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          std::array<int, 3> q{cx + dx, cy + dy, cz + dz};
          bool ok = true;
          for (int k = 0; k < 3; ++k) {
            if (q[k] < 0 || q[k] >= g.n[k]) {
              if (domain.periodic[k]) q[k] = (q[k] + g.n[k]) % g.n[k];
              else ok = false;
            }
          }
          if (!ok) continue;
          const int id = (q[2] * g.n[1] + q[1]) * g.n[0] + q[0];
          if (!may_repeat || std::find(out.begin(), out.begin() + cnt, id) == out.begin() + cnt) out[cnt++] = id;
        }
    return cnt;
  };
  const bool per = domain.any_periodic();
  const std::size_t b = N * std::size_t(tid) / std::size_t(nt), e = N * std::size_t(tid + 1) / std::size_t(nt);
  auto& out = scratch.local[std::size_t(tid)];
  std::vector<std::uint32_t> js;
  std::array<int, 27> nb{};
  // The last particle's cell, its neighbour cells and how many particles they hold
  // (particles come in spatial order: runs of particles share a cell).
  int cell = -1, cnt = 0;
  std::size_t room = 0;
  for (std::size_t i = b; i < e; ++i) {
    if (cell_of[i] != cell) {
      cell = cell_of[i];
      cnt = neighbours(cell, nb);
      room = 0;
      for (int q = 0; q < cnt; ++q) room += std::size_t(start[std::size_t(nb[q]) + 1] - start[std::size_t(nb[q])]);
    }
    // Every candidate is tested and appended without a branch (written, then kept or
    // overwritten): j > i and the distance test are each true for an unpredictable share of
    // the candidates (~50 % and ~15 %), and their mispredicted branches were most of the
    // build's time.
    js.resize(room);
    std::size_t kept = 0;
    const Vec3 xi = particles.x[i];
    const double ri = particles.r[i];
    for (int q = 0; q < cnt; ++q) {
      for (int s = start[std::size_t(nb[q])]; s < start[std::size_t(nb[q]) + 1]; ++s) {
        const std::uint32_t j = sorted[std::size_t(s)];
        const Vec3 d = per ? domain.separation(xi, particles.x[j]) : Vec3(particles.x[j] - xi);
        const double rc = ri + particles.r[j] + skin;
        js[kept] = j;
        kept += std::size_t((j > i) & (d.squaredNorm() < rc * rc));
      }
    }
    js.resize(kept);
    std::sort(js.begin(), js.end());
    for (auto j : js) out.push_back((std::uint64_t(i) << 32) | j);
  }
}

// Serial part: merge the candidates with the old list.
void System::Impl::build_end() {
  auto& local = scratch.local;
  // Merge with the old list: carry history by key, keep every bonded pair.
  auto& merged_i = scratch.merged_i;
  auto& merged_j = scratch.merged_j;
  PairHistory& merged_history = scratch.merged_history;
  merged_i.clear();
  merged_j.clear();
  merged_history.bonds = physics.bonds;
  merged_history.clear();
  std::size_t total = 0;
  for (auto& l : local) total += l.size();
  reserve_room(merged_i, total); reserve_room(merged_j, total); merged_history.reserve(total);
  auto push_old = [&](std::size_t k) {
    merged_i.push_back(pairs.i[k]); merged_j.push_back(pairs.j[k]);
    merged_history.push_from(history, k);
  };
  std::size_t ko = 0;
  const std::size_t nold = pairs.size();
  for (auto& l : local) {
    for (std::uint64_t key : l) {
      while (ko < nold && pairs.key(ko) < key) {
        if (history.bonded(ko)) push_old(ko);
        ++ko;
      }
      if (ko < nold && pairs.key(ko) == key) { push_old(ko); ++ko; continue; }
      merged_i.push_back(std::uint32_t(key >> 32)); merged_j.push_back(std::uint32_t(key & 0xffffffffu));
      merged_history.push_new();
    }
  }
  for (; ko < nold; ++ko)
    if (history.bonded(ko)) push_old(ko);

  pairs.i.swap(merged_i); pairs.j.swap(merged_j);
  std::swap(history, merged_history);  // (the old list's memory is the next build's)
  const std::size_t np = pairs.size();
  reserve_room(pairs.force_on_i, np);
  reserve_room(pairs.touching, np);
  pairs.force_on_i.assign(np, Vec3::Zero());
  pairs.touching.assign(np, 0);
  partition.valid = false;
  pair_constants();
  x_at_build = particles.x;
  scale_since_build = Vec3::Ones();
  need_build = false;
  ++rebuilds;
}

void System::Impl::pair_constants() {
  const std::size_t np = pairs.size();
  for (auto* v : {&pairs.R_star, &pairs.inv_R_star, &pairs.m_star}) {
    reserve_room(*v, np);
    v->resize(np);
  }
  if (physics.bonds) {
    reserve_room(pairs.bridge_damping, np);
    pairs.bridge_damping.resize(np);
  }
  const SolidBridge& bridge = model.bridge;
  for (std::size_t k = 0; k < np; ++k) {
    const auto i = pairs.i[k], j = pairs.j[k];
    const double ri = particles.r[i], rj = particles.r[j], mi = particles.m[i], mj = particles.m[j];
    pairs.R_star[k] = ri * rj / (ri + rj);
    pairs.inv_R_star[k] = 1.0 / pairs.R_star[k];
    pairs.m_star[k] = mi * mj / (mi + mj);
    if (physics.bonds)
      pairs.bridge_damping[k] = damping_coefficient(model.damping, pairs.m_star[k], bridge.k_N(pairs.R_star[k]));
  }
}

}  // namespace powdem::dem
