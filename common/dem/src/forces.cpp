// Force pass: one compiled kernel per physics combination (Physics flags become template
// parameters, so a disabled law is not in the loop at all). The kernel owns the loop, the
// kinematics and the memory; the laws of each bridge state are the evaluators of
// pair_evaluators.hpp.
//
// Deterministic sums without a gather pass: every particle sums its pair contributions in
// descending pair order (the list is sorted by (i, j)), then its platen contacts. Thread t
// owns the particles [b_t, b_t+1) and the pairs whose i is one of them (a contiguous range
// of the list). It walks its pairs from the last down, adding each result to i and, when
// j is its own too, to j. A pair whose j lies beyond the owner's range (a boundary pair)
// leaves j's share in the pair's slot instead. Each thread ends the sums of its particles
// that receive such contributions with them, once the earlier ranges' walks are done (a
// done flag per thread; the other particles are finished first, without waiting): they
// come from pairs (i', j) with i' in an earlier range, the lowest pair indices of j's, so
// the last ones in descending order. Every particle thus adds the same terms in the same order for any
// thread count: bitwise identical results with 1 or N threads. Then, still per owned
// particle: platen contacts, second kick and guards.
//
// Every pair is computed by the thread that owns its i, which also owns the pair's history
// and result slots; a boundary pair reads its j's position, velocity and spin from a ghost
// copy that j's owner writes after the first kick (ThreadPartition). A step thus moves
// across cores only the ghosts and the boundary pairs' slots, compact arrays, and no line
// of a range's particle or pair arrays (issue 12: computing the boundary pairs on any
// thread, in a phase before the walk, wrote cache lines of the owner's pair arrays from the
// other core, and two threads spent ~25 % more per contact than one; reading j's data in
// place pulled the owner's particle lines, with their neighbours, to the other core, and
// the owner's kick and second kick of particles near the cut then ran at half speed;
// docs/BENCHMARKS.md).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <limits>
#include <memory>
#include <optional>
#include <sstream>
#include <type_traits>
#include <utility>
#include <omp.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
#include "impl.hpp"
#include "isa.hpp"
#include "bridge_lanes.hpp"
#include "pair_evaluators.hpp"
#include "threads.hpp"

namespace powdem::dem {

namespace {
// The ghosts (ThreadPartition) are written by their owner and read by another core: a
// plain store must first take the line back from the reader's cache (a round trip between
// the cores, ~300 ns on this host when its vCPUs are far apart), so the owner's kick ran
// 1.7x slower per particle than the other thread's. A non-temporal store (movnti) writes
// without that wait; the reader then takes the lines from memory in its sequential copy
// (issue 12 session 11: two threads +2 % on the agglomerate, docs/BENCHMARKS.md).
// Followed by an sfence before the barrier that publishes them.
[[gnu::always_inline]] inline void stream_store(Vec3& dst, const Vec3& src) {
#if defined(__SSE2__)
  for (int c = 0; c < 3; ++c) {
    long long bits;
    std::memcpy(&bits, &src[c], sizeof bits);
    _mm_stream_si64(reinterpret_cast<long long*>(&dst[c]), bits);
  }
#else
  dst = src;
#endif
}
// n Vec3 from src to dst with non-temporal stores, as stream_store, 16 bytes at a time
// (movntpd) where dst is 16-byte aligned: half the instructions of one double at a time.
inline void stream_copy(Vec3* dst, const Vec3* src, std::size_t n) {
#if defined(__SSE2__)
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  double* d = reinterpret_cast<double*>(dst);
  const double* s = reinterpret_cast<const double*>(src);
  std::size_t m = 3 * n, e = 0;
  const auto one = [&](std::size_t k) {
    long long bits;
    std::memcpy(&bits, &s[k], sizeof bits);
    _mm_stream_si64(reinterpret_cast<long long*>(&d[k]), bits);
  };
  if (m > 0 && reinterpret_cast<std::uintptr_t>(d) % 16 != 0) one(e++);
  for (; e + 2 <= m; e += 2) _mm_stream_pd(&d[e], _mm_loadu_pd(&s[e]));
  if (e < m) one(e);
#else
  std::copy_n(src, n, dst);
#endif
}
inline void stream_fence() {
#if defined(__SSE2__)
  _mm_sfence();
#endif
}
// A thread's clock between the phase boundaries of a pass (System::set_phase_timing);
// sums null: not timing (no clock read).
struct PhaseClock {
  std::array<double, kPassPhases>* sums = nullptr;
  double t = 0.0;
  static double now() { return steady_seconds(); }
  void lap(PassPhase phase) {
    if (!sums) return;
    const double n = now();
    (*sums)[std::size_t(phase)] += n - t;
    t = n;
  }
};
struct alignas(64) PhaseSlot {  // (a cache line of its own per thread)
  std::array<double, kPassPhases> seconds{};
  double end = 0.0;
};
}  // namespace

// Estimated cost of the work items of a step, in units of about 25 instructions (callgrind,
// issue 12: ~390 instructions per contact, ~580 per intact bridge, ~25 per pair out of
// contact, ~265 per particle for the kicks, drift, platens and guards). With AVX2 (four
// contacts, or four bridges, per instruction) the ratio of a bridge to a contact stays
// about the same: ~28 against ~17 ns one thread on the shared sample (session 11).
namespace {
constexpr double kFarPairCost = 1.0, kContactCost = 16.0, kBridgeCost = 24.0, kParticleCost = 10.0;
// What crosses cores, beyond the arithmetic: a boundary pair (its j's ghost read, its slot
// written on the other core) and a receiver (its ghost written, its slots read). Measured
// with two threads on the shared agglomerate (docs/BENCHMARKS.md, issue 12 session 10): a
// boundary pair cost its walk ~45 ns more than a pair within the range, ~40 of these units
// there, and 40 and 20 balanced the two threads best of 0-80 (session 10, +5 %). Since the
// slots are streamed from the writer's own buffer (ThreadPartition), 20 and 10 balance best
// of 0/0-40/20 (session 12: agglomerate +2 %, aggregate +1 %; 10/5 is 1 % better still on
// the aggregate, 1 % worse on the agglomerate). Since the boundary pairs' staging is
// compiled apart from the others' (walk_batched), 12 and 6 (of 10-20): agglomerate and
// aggregate +1.5 % (session 13). Since a step that cannot rebuild has no barrier after the
// kick and the receivers' ghosts are computed before the rest of it (force_pass), the
// receiver's owner ended each step 5-10 us after the other thread: a receiver at 30 (of
// 6-40) balances both scenes (the first thread's idle time at the end 5-10 -> ~0-2 us per
// step; median step -2.7 % on the shared agglomerate and aggregate, session 14).
constexpr double kBoundaryPairCost = 12.0, kReceiverCost = 30.0;
// Measured speeds (ThreadPartition::busy): at least this many ordinary steps per partition,
// and shares by speed only when two threads' speeds differ by more than this fraction. It
// was 0.10, so as not to chase the measurement's scatter; but the cost model's error is of
// that order too and always the same way (since the walk without bonds needs no velocity
// bound, the receivers' owner idled 9-12 us at the end of each agglomerate step), and
// shares by speed always balance it: that idle 11.1 -> 4.4 us on the own agglomerate, 12.0
// -> 4.7 on the shared one, +1.1-1.2 % overall (band 0.03: 5.0 and 6.1 us; the aggregate,
// already balanced, the same with either; 5 alternated runs each, docs/BENCHMARKS.md issue
// 12 session 19).
constexpr long long kSpeedPasses = 50;
constexpr double kSpeedBand = 0.0;
}  // namespace

// Thread t owns the particles [b_t, b_t+1) and the pairs whose i is one of them; its work is
// those pairs plus its particles. The cuts balance that work by estimated cost (a contact
// or bridge costs ~16-24x a pair out of contact): balancing by pair count alone left one
// of two threads 12 % more work on the agglomerate. Any partition gives bitwise the same
// results (every particle sums in descending pair order), so this is a speed choice only.
void System::Impl::prepare_partition_work(int threads) {
  reserve_room(partition_work.work, particles.size());
  partition_work.work.resize(particles.size());
  partition_work.part.assign(std::size_t(threads), 0.0);
}

// The work of the particles thread tid of `threads` owns in the partition now ending
// (ThreadPartition::last_range), from the geometry (the touching flags are reset at a
// rebuild).
void System::Impl::estimate_partition_work(int tid, int threads) {
  const auto [b, e] = partition.last_range(tid, threads, particles.size());
  const std::size_t kb = std::size_t(std::lower_bound(pairs.i.begin(), pairs.i.end(), std::uint32_t(b)) - pairs.i.begin());
  const std::size_t ke = std::size_t(std::lower_bound(pairs.i.begin(), pairs.i.end(), std::uint32_t(e)) - pairs.i.begin());
  double* const work = partition_work.work.data();
  for (std::size_t q = b; q < e; ++q) work[q] = kParticleCost;
  const bool per = domain.any_periodic();
  double total = double(e - b) * kParticleCost;
  for (std::size_t k = kb; k < ke; ++k) {
    const std::uint32_t i = pairs.i[k], j = pairs.j[k];
    const BridgeState st = physics.bonds ? history.bridge[k] : BridgeState::None;
    double c = kBridgeCost;
    if (st != BridgeState::Intact) {
      const Vec3& xi = particles.x[i];
      const Vec3& xj = particles.x[j];
      const Vec3 dx = per ? domain.separation(xi, xj) : Vec3(xj - xi);
      const double rs = particles.r[i] + particles.r[j];
      c = dx.squaredNorm() < rs * rs ? kContactCost : kFarPairCost;
    }
    work[i] += c;
    total += c;
  }
  partition_work.part[std::size_t(tid)] = total;
}

void System::Impl::partition_threads(int threads, bool estimated) {
  ThreadPartition& tp = partition;
  const std::size_t N = particles.size(), np = pairs.size();
  // Each thread's speed, from the partition now ending (ThreadPartition::busy): its range's
  // estimated work per busy second, averaged with the earlier partitions' figure. (Also
  // when a neighbour rebuild ended that partition: in a run that rebuilds more often than
  // every kMaxAge steps, every partition ends so.)
  if (tp.speed.size() != std::size_t(threads)) tp.speed.assign(std::size_t(threads), 0.0);
  if (tp.threads == threads) update_speeds(tp.speed, tp.busy, tp.work_of, kSpeedPasses);
  // The shares of the work (work_shares.hpp): by the measured speeds (kSpeedBand).
  const std::vector<double> share = work_shares(tp.speed, kSpeedBand);
  tp.busy.assign(std::size_t(threads), {});
  tp.threads = threads;
  tp.made_at_step = step_count;
  tp.particle_begin.assign(std::size_t(threads) + 1, 0);
  tp.pair_begin.assign(std::size_t(threads) + 1, 0);
  tp.particle_begin[std::size_t(threads)] = std::uint32_t(N);
  tp.pair_begin[std::size_t(threads)] = np;
  // f(k) for each boundary pair of the current cuts (j beyond its i's range), ascending.
  // (the last range has none: its pairs, whose lines are in its thread's cache, not read)
  const auto for_each_boundary_pair = [&](auto&& f) {
    std::size_t t = 0;
    const std::size_t end = std::size_t(
        std::lower_bound(pairs.i.begin(), pairs.i.end(), tp.particle_begin[std::size_t(threads) - 1]) - pairs.i.begin());
    for (std::size_t k = 0; k < end; ++k) {
      while (pairs.i[k] >= tp.particle_begin[t + 1]) ++t;
      if (pairs.j[k] >= tp.particle_begin[t + 1]) f(k);
    }
  };

  if (threads > 1) {
    // Work per particle (estimate_partition_work): by the region's threads, or here.
    if (!estimated) {
      prepare_partition_work(1);
      estimate_partition_work(0, 1);
    }
    std::vector<double>& work = partition_work.work;
    double total = 0.0;
    for (const double part : partition_work.part) total += part;
    // Cut t where the running work first reaches the shares of the ranges before t.
    const auto cut = [&] { cut_by_work(work, total, share, tp.particle_begin); };
    cut();
    // Then again with the cost of the pairs across these cuts (on their i) and of the
    // particles receiving them (the ghost copy, the slots read): lines that cross cores.
    std::vector<std::uint8_t> receives(N, 0);
    for_each_boundary_pair([&](std::size_t k) {
      const std::uint32_t i = pairs.i[k], j = pairs.j[k];
      work[i] += kBoundaryPairCost;
      total += kBoundaryPairCost;
      if (!receives[j]) {
        receives[j] = 1;
        work[j] += kReceiverCost;
        total += kReceiverCost;
      }
    });
    cut();
    tp.work_of.assign(std::size_t(threads), 0.0);
    for (int t = 0; t < threads; ++t)
      for (std::uint32_t q = tp.particle_begin[std::size_t(t)]; q < tp.particle_begin[std::size_t(t) + 1]; ++q)
        tp.work_of[std::size_t(t)] += work[q];
  }
  for (int t = 1; t < threads; ++t)
    tp.pair_begin[std::size_t(t)] = std::size_t(
        std::lower_bound(pairs.i.begin(), pairs.i.end(), tp.particle_begin[std::size_t(t)]) - pairs.i.begin());

  reserve_room(tp.is_boundary, np);  // (the list grows a little at each build: no new pages each time)
  tp.is_boundary.assign(np, 0);
  std::vector<std::uint32_t> boundary;
  for_each_boundary_pair([&](std::size_t k) {
    boundary.push_back(std::uint32_t(k));
    tp.is_boundary[k] = 1;
  });
  // Per particle, the slots of the boundary pairs it is j of, in descending pair order.
  tp.in_start.assign(N + 1, 0);
  for (std::uint32_t k : boundary) ++tp.in_start[pairs.j[k] + 1];
  for (std::size_t p = 0; p < N; ++p) tp.in_start[p + 1] += tp.in_start[p];
  const std::size_t nb = boundary.size();
  std::vector<std::uint32_t> pair_of(nb);  // entry e -> its pair
  {
    std::vector<std::uint32_t> fill(tp.in_start.begin() + 1, tp.in_start.end());
    for (std::uint32_t k : boundary) pair_of[--fill[pairs.j[k]]] = k;
  }
  // The slots grouped by writer (the range of the pair's i), entries in order within a group.
  std::vector<std::size_t> writer_of(nb);
  tp.slot_begin.assign(std::size_t(threads) + 1, 0);
  for (std::size_t e = 0; e < nb; ++e) {
    const std::uint32_t i = pairs.i[pair_of[e]];
    writer_of[e] = std::size_t(std::upper_bound(tp.particle_begin.begin(), tp.particle_begin.end(), i) -
                               tp.particle_begin.begin()) - 1;
    ++tp.slot_begin[writer_of[e] + 1];
  }
  for (int t = 0; t < threads; ++t) tp.slot_begin[std::size_t(t) + 1] += tp.slot_begin[std::size_t(t)];
  reserve_room(tp.slot, np);
  tp.slot.assign(np, 0);
  tp.in_slot.resize(nb);
  {
    std::vector<std::size_t> fill(tp.slot_begin.begin(), tp.slot_begin.end() - 1);
    for (std::size_t e = 0; e < nb; ++e) {
      const std::size_t w = writer_of[e];
      tp.in_slot[e] = std::uint32_t(fill[w]);
      tp.slot[pair_of[e]] = std::uint32_t(fill[w]++ - tp.slot_begin[w]);
    }
  }
  tp.received_F.assign(nb, Vec3::Zero());
  tp.received_T.assign(nb, Vec3::Zero());
  tp.slot_buffer.resize(std::size_t(threads));
  for (int t = 0; t < threads; ++t) {
    const std::size_t n = tp.slot_begin[std::size_t(t) + 1] - tp.slot_begin[std::size_t(t)];
    tp.slot_buffer[std::size_t(t)].F.assign(n, Vec3::Zero());
    tp.slot_buffer[std::size_t(t)].T.assign(n, Vec3::Zero());
  }
  // The particles that receive some, per owner in ascending order.
  tp.receivers.clear();
  tp.receiver_begin.assign(std::size_t(threads) + 1, 0);
  for (int t = 0; t < threads; ++t) {
    tp.receiver_begin[std::size_t(t)] = tp.receivers.size();
    for (std::uint32_t q = tp.particle_begin[std::size_t(t)]; q < tp.particle_begin[std::size_t(t) + 1]; ++q)
      if (tp.in_start[q] != tp.in_start[q + 1]) tp.receivers.push_back(q);
  }
  tp.receiver_begin[std::size_t(threads)] = tp.receivers.size();
  const std::size_t nr = tp.receivers.size();
  tp.ghost_x.assign(nr, Vec3::Zero());
  tp.ghost_v.assign(nr, Vec3::Zero());
  tp.ghost_w.assign(nr, Vec3::Zero());
  tp.ghost_r.resize(nr);
  tp.ghost_copy.resize(std::size_t(threads));
  for (int t = 0; t < threads; ++t) {  // (the last range reads no ghosts: none for it)
    const std::size_t n = t + 1 < threads ? nr : 0;
    ThreadPartition::GhostCopy& c = tp.ghost_copy[std::size_t(t)];
    c.x.assign(n, Vec3::Zero());
    c.v.assign(n, Vec3::Zero());
    c.w.assign(n, Vec3::Zero());
  }
  reserve_room(tp.ghost_of, np);
  tp.ghost_of.assign(np, 0);
  {
    std::vector<std::uint32_t> ghost(N, 0);
    for (std::size_t g = 0; g < nr; ++g) {
      ghost[tp.receivers[g]] = std::uint32_t(g);
      tp.ghost_r[g] = particles.r[tp.receivers[g]];
    }
    for (std::uint32_t k : boundary) tp.ghost_of[k] = ghost[pairs.j[k]];
  }
  tp.valid = true;
}

// One pair's kinematics, evaluator dispatch and result. Built inside the parallel region
// and copied by value into each phase function, with raw pointers: a local value whose
// address does not escape cannot be aliased by the kernel's stores, so the compiler keeps
// its constants and pointers in registers across the byte stores to `touching`.
template <bool Adh, bool Fric, bool Bond, bool Rot, bool Per>
struct PairKernel {
  static constexpr bool friction = Fric, bonds = Bond, periodic = Per;
  HertzMindlinContact<Adh, Fric> contact;
  IntactBridge<Rot> intact;
  BrokenBridge<Adh, Fric, Rot> broken;
  const Domain* domain;
  const Vec3* __restrict X;
  const Vec3* __restrict V;
  const Vec3* __restrict W;
  const double* __restrict Rad;
  const std::uint32_t* __restrict I;
  const std::uint32_t* __restrict J;
  const double* __restrict R_star;
  const double* __restrict m_star;
  const double* __restrict inv_R_star;
  const double* __restrict bridge_damping;
  std::uint8_t* __restrict touching;
  // boundary pairs' j: its ghost (ThreadPartition)
  const Vec3* __restrict GX;
  const Vec3* __restrict GV;
  const Vec3* __restrict GW;
  const double* __restrict GR;
  const std::uint32_t* __restrict ghost_of;
  PairHistory::View history;
  double h_dt;
  double strain_rate[3];   // periodic cells: the affine field's gradient (diagonal; plain
                           // doubles: the vectoriser takes no Vec3 member here)
  bool affine;             // strain_rate != 0

  // The pair's kinematics from its separation dx = x_j - x_i (d2 = |dx|^2), the
  // velocities and spins of its ends and R*, m*; with_affine: the cell's affine velocity is
  // on (`affine`; the batched loop passes it as a constant: it vectorises only without a
  // branch on a member). Shared by the scalar and the batched paths, so that both do the
  // same arithmetic in the same order (bitwise the same).
  [[gnu::always_inline]] PairKinematics kinematics(const Vec3& dx, double d2, double ri, double rj, double Rs,
                                                   double ms, const Vec3& Vi, const Vec3& Vj, const Vec3& Wi,
                                                   const Vec3& Wj, bool with_affine) const {
    PairKinematics g;
    g.d = std::sqrt(d2);
    g.n = dx * (1.0 / g.d);
    g.h = (ri + rj) - g.d;
    g.R_star = Rs;
    g.m_star = ms;
    g.dt = h_dt;
    g.arm_i = ri - 0.5 * g.h;  // a_i + a_j = d
    g.arm_j = rj - 0.5 * g.h;
    // Relative velocity of i's contact point with respect to j's.
    Vec3 vrel = Vi - Vj;
    // The cell's affine field u = D x moves i relative to j at D (x_i - x_j) = -D dx.
    if constexpr (Per)
      if (with_affine)
        for (int c = 0; c < 3; ++c) vrel[c] -= strain_rate[c] * dx[c];
    if constexpr (Rot) vrel += (g.arm_i * Wi + g.arm_j * Wj).cross(g.n);
    g.vn = vrel.dot(g.n);
    g.vt = vrel - g.vn * g.n;
    if constexpr (Rot) {
      g.spin_dt = 0.5 * (Wi + Wj).dot(g.n) * h_dt;
      if constexpr (Bond) g.wrel = Wi - Wj;
    }
    return g;
  }

  // A touching pair without a bridge (no moment, no break): force on i, torques on i and j.
  [[gnu::always_inline]] void contact_force(const PairKinematics& g, Vec3& spring, Vec3& Fi, Vec3& Ti, Vec3& Tj) const {
    const ContactForce r = contact(g, spring);
    if constexpr (Fric) {
      Fi = -r.N * g.n + r.T;
      if constexpr (Rot) {
        const Vec3 nxT = g.n.cross(r.T);
        Ti = g.arm_i * nxT;
        Tj = g.arm_j * nxT;
      }
    } else {
      Fi = -r.N * g.n;
      if constexpr (Rot) { Ti.setZero(); Tj.setZero(); }
    }
  }

  // Separation of i from a position xj, minimum image in periodic cells.
  [[gnu::always_inline]] Vec3 separation(std::uint32_t i, const Vec3& xj) const {
    return Per ? domain->separation(X[i], xj) : Vec3(xj - X[i]);
  }

  // Pair k = (i, j): its result (force on i, torques on i and j) and history; false if
  // not touching. boundary: j's data are its ghost's.
  [[gnu::always_inline]] bool operator()(std::size_t k, std::uint32_t i, std::uint32_t j, bool boundary, ThreadResults& my,
                                         Vec3& Fi, Vec3& Ti, Vec3& Tj) const {
    const std::uint32_t jj = boundary ? ghost_of[k] : j;
    const Vec3* const Xj = boundary ? GX : X;
    const Vec3* const Vj = boundary ? GV : V;
    const Vec3* const Wj = boundary ? GW : W;
    const double* const Rj = boundary ? GR : Rad;
    const Vec3 dx = separation(i, Xj[jj]);
    const double d2 = dx.squaredNorm();
    const double ri = Rad[i], rj = Rj[jj], rsum = ri + rj;
    BridgeState state = BridgeState::None;
    if constexpr (Bond) state = history.bridge[k];
    // Pairs not in contact leave their force slots stale: the sums skip them.
    if (state == BridgeState::None && d2 >= rsum * rsum) {
      if constexpr (Fric) history.tangential[k].setZero();
      touching[k] = 0;
      return false;
    }
    const Vec3 zero = Vec3::Zero();
    const PairKinematics g = kinematics(dx, d2, ri, rj, R_star[k], m_star[k], V[i], Vj[jj], Rot ? W[i] : zero,
                                        Rot ? Wj[jj] : zero, affine);
    // guard: Hertz overlap, or bridge compression from its reference distance
    my.worst.offer((state == BridgeState::None ? g.h : (Bond ? history.ref_distance[k] - g.d : g.h)) / std::min(ri, rj), k);
    if (!Bond || state == BridgeState::None) {
      contact_force(g, history.tangential[k], Fi, Ti, Tj);
      touching[k] = 1;
      return true;
    }
    if constexpr (Bond) {
      // One evaluator per bridge state; the result is built in place (no copy).
      const PairResult r = state == BridgeState::Intact ? intact(g, history, k, bridge_damping[k], inv_R_star[k])
                                                        : broken(g, history, k);
      if (!r.touching) {
        touching[k] = 0;
        return false;
      }
      if (r.broke != BreakMode::None) [[unlikely]] my.breaks.push_back({k, r.broke});
      touching[k] = 1;
      Fi = -r.N * g.n + r.T;
      if constexpr (Rot) {
        const Vec3 nxT = g.n.cross(r.T);
        Ti = g.arm_i * nxT + r.M;
        Tj = g.arm_j * nxT - r.M;
      }
    }
    return true;
  }
};

// The phases of a pass, each its own function so that each keeps the compiler's whole
// inlining budget (one big outlined region stopped inlining Eigen's small functions).
namespace {
// Particle i's state after the first kick and drift (velocity Verlet): v + dt/2 f/m,
// w + dt/2 t/I, x + dt v. The one expression of it: kick_drift applies it, and the
// receivers' ghosts are computed with it ahead of the kick (force_pass), the same bits.
struct KickedState {
  Vec3 x, v, w;
};
template <bool Rot>
[[gnu::always_inline]] inline KickedState kicked_state(const Particles& p, std::size_t i, double half, double dt) {
  KickedState k;
  k.v = p.v[i] + half * p.inv_m[i] * p.f[i];
  if constexpr (Rot) k.w = p.w[i] + half * p.inv_I[i] * p.t[i];
  k.x = p.x[i] + dt * k.v;
  return k;
}
// First kick and drift of particles [b, e): the largest squared displacement since the last
// neighbour build.
template <bool Rot>
[[gnu::flatten, gnu::noinline]] double kick_drift(Particles& p, const std::vector<Vec3>& x_at_build, std::size_t b,
                                                  std::size_t e, double dt) {
  const double half = 0.5 * dt;
  double max_d2 = 0.0;
  for (std::size_t i = b; i < e; ++i) {
    const KickedState k = kicked_state<Rot>(p, i, half, dt);
    p.v[i] = k.v;
    if constexpr (Rot) p.w[i] = k.w;
    p.x[i] = k.x;
    max_d2 = std::max(max_d2, (k.x - x_at_build[i]).squaredNorm());
  }
  return max_d2;
}

// Where pair results go.
struct PairSlots {
  Vec3* Fp;        // per particle: force and torque sums
  Vec3* Tp;
  Vec3* pair_F;    // per pair: force on i (every pair in contact: virial_stress()); null
                   // when not recorded (set_record_pair_forces)
  // Boundary pairs: their slots in the walking thread's buffer (ThreadPartition::slot,
  // slot_buffer). The force on i and minus the torque on j, +0 when not touching: j's owner
  // subtracts both, and x - (+0) is x bit for bit (-0 included), the same as skipping.
  const std::uint32_t* slot;
  Vec3* slot_F;
  Vec3* slot_T;
};

// A pair's result in the walk: all of it to i (RunSums); to j, or into the pair's slot when
// j belongs to a later range (a boundary pair, added by j's owner after this walk).
//
// The sums of the particle whose pairs (as i) are being walked stay in registers: the list
// is sorted by i, so they are one run, and they come before any pair where that particle
// is j (lower pair indices, later in the walk). Its sum is still its starting zero when the
// run begins, and adding the run in registers makes the same additions in the same order
// as adding each term to the array, bit for bit (+5 % on the agglomerate: the compiler
// must otherwise reload the sum after every store to j's).
template <bool Rot>
struct RunSums {
  static constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();
  const PairSlots& out;
  std::uint32_t i = kNone;
  Vec3 F = Vec3::Zero(), T = Vec3::Zero();
  [[gnu::always_inline]] void add(std::uint32_t q, const Vec3& Fi, const Vec3& Ti) {
    if (q != i) {
      end();
      i = q;
      F = out.Fp[q];
      if constexpr (Rot) T = out.Tp[q];
    }
    F += Fi;
    if constexpr (Rot) T += Ti;
  }
  [[gnu::always_inline]] void end() const {  // (at a new run and after the walk)
    if (i == kNone) return;
    out.Fp[i] = F;
    if constexpr (Rot) out.Tp[i] = T;
  }
};
template <bool Rot>
[[gnu::always_inline]] inline void add_pair_to_j(const PairSlots& out, std::size_t k, std::uint32_t j, bool boundary,
                                                 const Vec3& Fi, const Vec3& Tj) {
  if (out.pair_F) out.pair_F[k] = Fi;
  if (boundary) [[unlikely]] {
    const std::uint32_t e = out.slot[k];
    out.slot_F[e] = Fi;
    if constexpr (Rot) out.slot_T[e] = -Tj;
    return;
  }
  out.Fp[j] -= Fi;
  if constexpr (Rot) out.Tp[j] += Tj;
}
// A boundary pair not in contact: +0 in its slot.
[[gnu::always_inline]] inline void clear_slot(const PairSlots& out, std::size_t k) {
  const std::uint32_t e = out.slot[k];
  out.slot_F[e].setZero();
  out.slot_T[e].setZero();
}

// A chunk's staged entries, added in descending pair order: those at the front, [0, nf),
// and at the back, [end - nback, end), each in descending pair order from its start, merged.
// add(m, from_back).
template <class Add>
[[gnu::always_inline]] inline void merge_descending(const std::int64_t* pair, int nf, int end, int nback, const Add& add) {
  if (nback == 0) {
    for (int m = 0; m < nf; ++m) add(m, false);
    return;
  }
  int a = 0, b = end - 1;
  const int b_end = end - 1 - nback;
  while (a < nf || b > b_end) {
    if (b == b_end || (a < nf && pair[a] > pair[b])) add(a++, false);
    else add(b--, true);
  }
}

// The walk without bonds, batched: the owned pairs in chunks of kChunk, from the last
// down. In each chunk a scalar pass finds the pairs in contact (and clears the others); a
// loop over those contacts computes their forces, which the compiler vectorises (two
// contacts per SSE2 instruction: the same arithmetic as the scalar kernel,
// PairKernel::kinematics and contact_force, lane by lane, so bitwise the same results); a
// last scalar pass adds everything to the particles in descending pair order, as the
// scalar path does.
// The vectoriser needs: no `omp simd` (it privatises Eigen temporaries into arrays and
// gives up), gathers through double pointers (not through Vec3 references), 64-bit
// indices, and -fno-trapping-math (to if-convert the laws' branches).
template <bool Rot, bool Fric, bool Boundary, class Kernel>
[[gnu::always_inline]] inline void walk_batched(const Kernel& compute, std::size_t kb, std::size_t ke,
                                                const std::uint8_t* is_boundary, ThreadResults& my,
                                                const PairSlots& out) {
  constexpr std::size_t kChunk = 128;
  // The springs: the step's read from `spring`, the advanced ones written to `spring_out`
  // (PairHistory::tangential_next).
  const Vec3* __restrict const spring = compute.history.tangential;
  Vec3* __restrict const spring_out = compute.history.tangential_out;
  // Vec3 arrays as arrays of doubles (Vec3 is three contiguous doubles).
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  const double* __restrict const Vd = reinterpret_cast<const double*>(compute.V);
  const double* __restrict const Wd = reinterpret_cast<const double*>(compute.W);
  const double* __restrict const Sd = reinterpret_cast<const double*>(spring);
  const double* __restrict const GVd = reinterpret_cast<const double*>(compute.GV);
  const double* __restrict const GWd = reinterpret_cast<const double*>(compute.GW);
  // Per contact of the chunk: its pair and ends, separation, results (structure of
  // arrays). Contacts of pairs within the range from the front, [0, nc), and of boundary
  // pairs (j: its ghost) from the back, [kChunk - nb, kChunk), both in descending pair
  // order from their start.
  alignas(64) std::int64_t pair[kChunk], pi[kChunk], pj[kChunk];
  alignas(64) double dxs[3][kChunk], d2s[kChunk];
  alignas(64) double F[3][kChunk], Ti[3][kChunk], Tj[3][kChunk], S[3][kChunk], ratio[kChunk];
  // (a range with boundary pairs) the staged contacts' entries in descending pair order:
  // the two segments added in that order through it, without merge_descending's compare
  // per contact (a branch on the data; two threads -1.1M instructions in 200 steps of the
  // agglomerate, docs/BENCHMARKS.md)
  alignas(64) std::uint8_t order[Boundary ? kChunk : 1];
  RunSums<Rot> run{out};
  for (std::size_t k1 = ke; k1 > kb;) {
    const std::size_t k0 = k1 - std::min(kChunk, k1 - kb);
    int nc = 0, nb = 0, no = 0;
    // One pair staged, compiled once for the pairs within the range and once for the
    // boundary pairs, behind a branch: the selects of a single body (j's arrays or its
    // ghost's, front or back) cost every pair of a range with boundary pairs ~1.8 ns, 14 %
    // of its walk (docs/BENCHMARKS.md, issue 12 session 13).
    const auto stage = [&](std::size_t k, auto across) __attribute__((always_inline)) {
      constexpr bool boundary = decltype(across)::value;
      const std::uint32_t i = compute.I[k];
      const std::uint32_t j = boundary ? compute.ghost_of[k] : compute.J[k];
      const Vec3 dx = compute.separation(i, (boundary ? compute.GX : compute.X)[j]);
      const double d2 = dx.squaredNorm();
      const double rsum = compute.Rad[i] + (boundary ? compute.GR : compute.Rad)[j];
      if (d2 >= rsum * rsum) {
        if constexpr (Fric) spring_out[k].setZero();
        compute.touching[k] = 0;
        if constexpr (boundary) clear_slot(out, k);
        return;
      }
      compute.touching[k] = 1;
      const int m = boundary ? int(kChunk) - 1 - nb++ : nc++;
      if constexpr (Boundary) order[no++] = std::uint8_t(m);
      pair[m] = std::int64_t(k);
      pi[m] = i;
      pj[m] = j;
      for (int c = 0; c < 3; ++c) dxs[c][m] = dx[c];
      d2s[m] = d2;
    };
    for (std::size_t k = k1; k-- > k0;) {
      if (Boundary && is_boundary[k]) [[unlikely]] stage(k, std::true_type{});
      else stage(k, std::false_type{});
    }
    // The contacts' forces, in one loop version per affine switch; the data of j from the
    // particle arrays or (boundary pairs) the ghosts.
    auto contacts = [&](auto with_affine, int mb, int me, const double* __restrict Vd_j, const double* __restrict Wd_j,
                        const double* __restrict R_j) __attribute__((always_inline)) {  // (inlined into each entry point)
      for (int m = mb; m < me; ++m) {
        const std::int64_t k = pair[m], i = pi[m], j = pj[m];
        const double ri = compute.Rad[i], rj = R_j[j];
        const Vec3 dx(dxs[0][m], dxs[1][m], dxs[2][m]);
        const Vec3 vi(Vd[3 * i], Vd[3 * i + 1], Vd[3 * i + 2]);
        const Vec3 vj(Vd_j[3 * j], Vd_j[3 * j + 1], Vd_j[3 * j + 2]);
        Vec3 wi(0.0, 0.0, 0.0), wj(0.0, 0.0, 0.0), sp(0.0, 0.0, 0.0);
        if constexpr (Rot) {
          wi = Vec3(Wd[3 * i], Wd[3 * i + 1], Wd[3 * i + 2]);
          wj = Vec3(Wd_j[3 * j], Wd_j[3 * j + 1], Wd_j[3 * j + 2]);
        }
        if constexpr (Fric) sp = Vec3(Sd[3 * k], Sd[3 * k + 1], Sd[3 * k + 2]);
        const PairKinematics g = compute.kinematics(dx, d2s[m], ri, rj, compute.R_star[k], compute.m_star[k], vi, vj,
                                                    wi, wj, decltype(with_affine)::value);
        ratio[m] = g.h / std::min(ri, rj);
        Vec3 fi, ti, tj;
        compute.contact_force(g, sp, fi, ti, tj);
        for (int c = 0; c < 3; ++c) {
          F[c][m] = fi[c];
          if constexpr (Fric) S[c][m] = sp[c];
          if constexpr (Rot) { Ti[c][m] = ti[c]; Tj[c][m] = tj[c]; }
        }
      }
    };
    // (one version without a cell)
    const auto segment = [&](int mb, int me, const double* Vd_j, const double* Wd_j, const double* R_j)
        __attribute__((always_inline)) {
      if (Kernel::periodic && compute.affine) contacts(std::true_type{}, mb, me, Vd_j, Wd_j, R_j);
      else contacts(std::false_type{}, mb, me, Vd_j, Wd_j, R_j);
    };
    segment(0, nc, Vd, Wd, compute.Rad);
    if (Boundary && nb > 0) segment(int(kChunk) - nb, int(kChunk), GVd, GWd, compute.GR);
    // Added in descending pair order: the two segments merged.
    const auto add = [&](int m, bool boundary) __attribute__((always_inline)) {
      const std::size_t k = std::size_t(pair[m]);
      my.worst.offer(ratio[m], k);
      if constexpr (Fric) spring_out[k] = Vec3(S[0][m], S[1][m], S[2][m]);
      const Vec3 fi(F[0][m], F[1][m], F[2][m]);
      run.add(std::uint32_t(pi[m]), fi, Rot ? Vec3(Ti[0][m], Ti[1][m], Ti[2][m]) : Vec3::Zero());
      add_pair_to_j<Rot>(out, k, std::uint32_t(pj[m]), boundary, fi,
                         Rot ? Vec3(Tj[0][m], Tj[1][m], Tj[2][m]) : Vec3::Zero());
    };
    if (Boundary && nb > 0) {
      for (int t = 0; t < no; ++t) {
        const int m = order[t];
        add(m, m >= nc);
      }
    } else {
      for (int m = 0; m < nc; ++m) add(m, false);
    }
    k1 = k0;
  }
  run.end();
}

// The walk with bonds, batched: the owned pairs in chunks of kChunk, from the last down. In
// each chunk a scalar pass stages the intact bridges (their separation, ends and pair) and
// computes every other pair on the spot with the scalar kernel (contacts, broken bridges,
// pairs out of contact); the staged bridges then go through IntactBridgeLanes four at a
// time (bridge_lanes.hpp: the scalar arithmetic lane by lane, bitwise the same results);
// a last scalar pass adds everything to the particles in descending pair order, as the
// scalar path does. Bridges fill the chunk's arrays from the front, [0, nb), the other
// pairs in contact from the back, [kSlots - no, kSlots), both in descending pair order.
template <bool Rot, bool Boundary, class Kernel>
[[gnu::always_inline]] inline void walk_bonded_batched(const Kernel& compute, std::size_t kb, std::size_t ke,
                                                       const std::uint8_t* is_boundary, ThreadResults& my,
                                                       const PairSlots& out) {
  using lanes::V;
  using lanes::V3;
  constexpr int L = lanes::kLanes;
  constexpr std::size_t kChunk = 128;
  // The staging arrays hold a chunk and the last group's spare lanes: the bridges' end,
  // padded to whole groups, stays clear of the other pairs' end, which starts at kSlots - 1.
  constexpr int kSlots = int(kChunk) + L;
  const PairHistory::View& hist = compute.history;
  const lanes::IntactBridgeLanes<Rot> bridge_law{compute.intact.bridge, compute.intact.beta,
                                                 compute.intact.ct_over_cn, compute.h_dt};
  alignas(64) std::int64_t pair[kSlots], pi[kSlots];
  alignas(64) std::uint8_t bnd[kSlots];
  alignas(64) double dxs[3][kSlots], d2s[kSlots], ris[kSlots], rjs[kSlots];
  const Vec3 *vjs[kSlots], *wjs[kSlots];  // a bridge's j: its velocity and spin (its ghost's)
  alignas(64) double F[3][kSlots], Ti[3][kSlots], Tj[3][kSlots], ratio[kSlots];
  alignas(64) std::uint8_t mode[kSlots];
  RunSums<Rot> run{out};
  for (std::size_t k1 = ke; k1 > kb;) {
    const std::size_t k0 = k1 - std::min(kChunk, k1 - kb);
    int nb = 0, no = 0;
    // One pair staged or computed, compiled for the pairs within the range and for the
    // boundary pairs behind a branch (as in walk_batched).
    const auto stage = [&](std::size_t k, auto across) __attribute__((always_inline)) {
      constexpr bool boundary = decltype(across)::value;
      const std::uint32_t i = compute.I[k];
      if (hist.bridge[k] == BridgeState::Intact) {
        const std::uint32_t j = boundary ? compute.ghost_of[k] : compute.J[k];
        const Vec3 dx = compute.separation(i, (boundary ? compute.GX : compute.X)[j]);
        const int m = nb++;
        pair[m] = std::int64_t(k);
        pi[m] = i;
        bnd[m] = boundary;
        ris[m] = compute.Rad[i];
        rjs[m] = (boundary ? compute.GR : compute.Rad)[j];
        vjs[m] = &(boundary ? compute.GV : compute.V)[j];
        wjs[m] = &(boundary ? compute.GW : compute.W)[j];
        for (int c = 0; c < 3; ++c) dxs[c][m] = dx[c];
        d2s[m] = dx.squaredNorm();
        compute.touching[k] = 1;
        return;
      }
      Vec3 Fi, Tpi, Tpj;
      if (!compute(k, i, compute.J[k], boundary, my, Fi, Tpi, Tpj)) {
        if constexpr (boundary) clear_slot(out, k);
        return;
      }
      const int m = kSlots - 1 - no++;
      pair[m] = std::int64_t(k);
      pi[m] = i;
      bnd[m] = boundary;
      // (its guard ratio is offered and its break, if any, found by the scalar kernel)
      for (int c = 0; c < 3; ++c) {
        F[c][m] = Fi[c];
        if constexpr (Rot) { Ti[c][m] = Tpi[c]; Tj[c][m] = Tpj[c]; }
      }
    };
    for (std::size_t k = k1; k-- > k0;) {
      if (Boundary && is_boundary[k]) [[unlikely]] stage(k, std::true_type{});
      else stage(k, std::false_type{});
    }
    // The last group's spare lanes repeat the last bridge (their results are not used).
    for (int m = nb; m < ((nb + L - 1) / L) * L; ++m) {
      pair[m] = pair[nb - 1];
      pi[m] = pi[nb - 1];
      bnd[m] = bnd[nb - 1];
      ris[m] = ris[nb - 1];
      rjs[m] = rjs[nb - 1];
      vjs[m] = vjs[nb - 1];
      wjs[m] = wjs[nb - 1];
      for (int c = 0; c < 3; ++c) dxs[c][m] = dxs[c][nb - 1];
      d2s[m] = d2s[nb - 1];
    }
    const auto bridges = [&](auto with_affine) __attribute__((always_inline)) {
      for (int m0 = 0; m0 < nb; m0 += L) {
        // The lanes' pairs, their ends' data (j: its ghost for a boundary pair) and
        // histories, each field's four values gathered into one vector.
        const std::int64_t* const k = pair + m0;
        const Vec3* vi[L];
        const Vec3* wi[L];
        for (int l = 0; l < L; ++l) {
          vi[l] = &compute.V[pi[m0 + l]];
          wi[l] = &compute.W[pi[m0 + l]];
        }
        const Vec3* const* const vj = vjs + m0;
        const Vec3* const* const wj = wjs + m0;
        const auto gather = [](const auto& value) __attribute__((always_inline)) {
          return [&]<std::size_t... l>(std::index_sequence<l...>) __attribute__((always_inline)) {
            return V{value(int(l))...};
          }(std::make_index_sequence<lanes::kLanes>{});
        };
        const auto gather3 = [&](const auto& vec) __attribute__((always_inline)) {
          return V3{gather([&](int l) { return vec(l)[0]; }), gather([&](int l) { return vec(l)[1]; }),
                    gather([&](int l) { return vec(l)[2]; })};
        };
        lanes::BridgeIn in;
        in.dx = {*reinterpret_cast<const V*>(&dxs[0][m0]), *reinterpret_cast<const V*>(&dxs[1][m0]),
                 *reinterpret_cast<const V*>(&dxs[2][m0])};
        in.d2 = *reinterpret_cast<const V*>(&d2s[m0]);
        in.ri = *reinterpret_cast<const V*>(&ris[m0]);
        in.rj = *reinterpret_cast<const V*>(&rjs[m0]);
        in.vi = gather3([&](int l) -> const Vec3& { return *vi[l]; });
        in.vj = gather3([&](int l) -> const Vec3& { return *vj[l]; });
        V3 thT{};
        V tw{};
        if constexpr (Rot) {
          in.wi = gather3([&](int l) -> const Vec3& { return *wi[l]; });
          in.wj = gather3([&](int l) -> const Vec3& { return *wj[l]; });
          thT = gather3([&](int l) -> const Vec3& { return hist.bending[k[l]]; });
          tw = gather([&](int l) { return hist.twisting[k[l]]; });
        }
        in.R_star = gather([&](int l) { return compute.R_star[k[l]]; });
        in.inv_R = gather([&](int l) { return compute.inv_R_star[k[l]]; });
        in.c_n = gather([&](int l) { return compute.bridge_damping[k[l]]; });
        in.ref_distance = gather([&](int l) { return hist.ref_distance[k[l]]; });
        V3 uT = gather3([&](int l) -> const Vec3& { return hist.tangential[k[l]]; });
        const lanes::BridgeOut o =
            bridge_law.template operator()<decltype(with_affine)::value>(in, uT, thT, tw, compute.strain_rate);
        *reinterpret_cast<V*>(&F[0][m0]) = o.F.x;
        *reinterpret_cast<V*>(&F[1][m0]) = o.F.y;
        *reinterpret_cast<V*>(&F[2][m0]) = o.F.z;
        if constexpr (Rot) {
          *reinterpret_cast<V*>(&Ti[0][m0]) = o.Ti.x;
          *reinterpret_cast<V*>(&Ti[1][m0]) = o.Ti.y;
          *reinterpret_cast<V*>(&Ti[2][m0]) = o.Ti.z;
          *reinterpret_cast<V*>(&Tj[0][m0]) = o.Tj.x;
          *reinterpret_cast<V*>(&Tj[1][m0]) = o.Tj.y;
          *reinterpret_cast<V*>(&Tj[2][m0]) = o.Tj.z;
        }
        *reinterpret_cast<V*>(&ratio[m0]) = o.ratio;
        const int nl = std::min(L, nb - m0);
        for (int l = 0; l < nl; ++l) {
          hist.tangential[k[l]] = Vec3(uT.x[l], uT.y[l], uT.z[l]);
          if constexpr (Rot) {
            hist.bending[k[l]] = Vec3(thT.x[l], thT.y[l], thT.z[l]);
            hist.twisting[k[l]] = tw[l];
          }
          mode[m0 + l] = std::uint8_t(o.tensile[l] ? BreakMode::Tensile : o.shear[l] ? BreakMode::Shear : BreakMode::None);
        }
      }
    };
    if (Kernel::periodic && compute.affine) bridges(std::true_type{});
    else bridges(std::false_type{});
    // Added in descending pair order: the two ends merged.
    const auto add = [&](int m, bool from_back) __attribute__((always_inline)) {
      const std::size_t k = std::size_t(pair[m]);
      if (!from_back) {  // a bridge of the lanes
        my.worst.offer(ratio[m], k);
        if (mode[m] != std::uint8_t(BreakMode::None)) [[unlikely]] my.breaks.push_back({k, BreakMode(mode[m])});
      }
      const Vec3 fi(F[0][m], F[1][m], F[2][m]);
      run.add(std::uint32_t(pi[m]), fi, Rot ? Vec3(Ti[0][m], Ti[1][m], Ti[2][m]) : Vec3::Zero());
      add_pair_to_j<Rot>(out, k, compute.J[k], Boundary && bnd[m], fi,
                         Rot ? Vec3(Tj[0][m], Tj[1][m], Tj[2][m]) : Vec3::Zero());
    };
    merge_descending(pair, nb, kSlots, no, add);
    k1 = k0;
  }
  run.end();
}

// The walk: the owned particles' sums start at zero, then take the owned pairs in
// descending order (boundary pairs: i's share only). Inlined into one entry point per
// instruction set (walk_pairs below).
template <bool Rot, bool Lanes, class Kernel>
[[gnu::always_inline]] inline void walk_pairs_body(const Kernel& kernel, const ThreadPartition& tp, int tid,
                                                   ThreadResults& my, const PairSlots& out) {
  const Kernel compute = kernel;  // a local copy: see PairKernel
  const std::size_t pb = tp.particle_begin[std::size_t(tid)], pe = tp.particle_begin[std::size_t(tid) + 1];
  for (std::size_t q = pb; q < pe; ++q) {
    out.Fp[q].setZero();
    if constexpr (Rot) out.Tp[q].setZero();
  }
  const std::uint8_t* const is_boundary = tp.is_boundary.data();
  const std::size_t kb = tp.pair_begin[std::size_t(tid)], ke = tp.pair_begin[std::size_t(tid) + 1];
  if constexpr (!Kernel::bonds) {
    // (the last range has no boundary pairs: a loop without their tests)
    if (tid + 1 < tp.threads) walk_batched<Rot, Kernel::friction, true>(compute, kb, ke, is_boundary, my, out);
    else walk_batched<Rot, Kernel::friction, false>(compute, kb, ke, is_boundary, my, out);
    return;
  }
  // AVX2: the intact bridges four per instruction (walk_bonded_batched). The baseline code
  // keeps the scalar loop: the four lanes on two SSE2 halves ran 6 % slower than it
  // (docs/BENCHMARKS.md, issue 12 session 11). Both give the same bits.
  if constexpr (Lanes) {
    if (tid + 1 < tp.threads) walk_bonded_batched<Rot, true>(compute, kb, ke, is_boundary, my, out);
    else walk_bonded_batched<Rot, false>(compute, kb, ke, is_boundary, my, out);
    return;
  }
  const auto bonded = [&](auto with_boundary) __attribute__((always_inline)) {
    RunSums<Rot> run{out};
    for (std::size_t k = ke; k-- > kb;) {
      const std::uint32_t i = compute.I[k], j = compute.J[k];
      Vec3 Fi, Ti, Tj;
      const bool boundary = decltype(with_boundary)::value && is_boundary[k];
      if (!compute(k, i, j, boundary, my, Fi, Ti, Tj)) {
        if (boundary) [[unlikely]] clear_slot(out, k);
        continue;
      }
      run.add(i, Fi, Ti);
      add_pair_to_j<Rot>(out, k, j, boundary, Fi, Tj);
    }
    run.end();
  };
  if (tid + 1 < tp.threads) bonded(std::true_type{});
  else bonded(std::false_type{});
}

// The walk compiled twice: for the baseline x86-64 (SSE2) and for AVX2, chosen at run
// time by kernel_isa() (isa.hpp). With AVX2 the batched contact loop takes four contacts
// per instruction instead of two (+40-45 % on the agglomerate), and the intact bridges go
// four at a time through IntactBridgeLanes (+55 % on the aggregate).
// `flatten` inlines the whole walk, Eigen's small functions included, into each entry
// point, so the AVX2 one is AVX2 code throughout and no function compiled for AVX2 is ever
// called from the baseline one. Both do the same IEEE operations in the same order: four
// lanes instead of two change no lane's arithmetic, and the AVX2 target has no fused
// multiply-add ("fma" is not in the target; -ffp-contract=off besides), so both give
// bitwise the same results (test Determinism.SameBitsWithEveryInstructionSet).
// Each entry point starts a page (aligned(4096)): the walk's speed depended on where in a
// page the linker put it. An unused function added elsewhere in this file moved it by 192
// bytes and its one-thread walk from 266 to 281 us per step on the shared agglomerate
// (byte-identical code, both starts at a cache line's start; docs/BENCHMARKS.md, issue 12
// session 13). Page-aligned it runs at 266-268 us with or without that function: edits
// elsewhere no longer move it.
template <bool Rot, class Kernel>
[[gnu::flatten, gnu::noinline, gnu::aligned(4096)]] void walk_pairs_generic(const Kernel& kernel, const ThreadPartition& tp, int tid,
                                                        ThreadResults& my, const PairSlots& out) {
  walk_pairs_body<Rot, false>(kernel, tp, tid, my, out);
}
#if POWDEM_HAVE_AVX2_KERNELS
template <bool Rot, class Kernel>
[[gnu::flatten, gnu::noinline, gnu::aligned(4096), gnu::target("avx2")]] void walk_pairs_avx2(const Kernel& kernel,
                                                                          const ThreadPartition& tp, int tid,
                                                                          ThreadResults& my, const PairSlots& out) {
  walk_pairs_body<Rot, true>(kernel, tp, tid, my, out);
}
#endif
template <bool Rot, class Kernel>
inline void walk_pairs(KernelIsa isa, const Kernel& kernel, const ThreadPartition& tp, int tid, ThreadResults& my,
                       const PairSlots& out) {
#if POWDEM_HAVE_AVX2_KERNELS
  if (isa == KernelIsa::Avx2) return walk_pairs_avx2<Rot>(kernel, tp, tid, my, out);
#endif
  walk_pairs_generic<Rot>(kernel, tp, tid, my, out);
}

// Once the earlier ranges' walks are done: the boundary contributions an owned particle q
// receives, the last of its pair terms (descending pair order).
template <bool Rot>
[[gnu::always_inline]] inline void add_received(const ThreadPartition& tp, std::size_t q, Vec3& F, Vec3& T) {
  for (std::uint32_t e = tp.in_start[q]; e < tp.in_start[q + 1]; ++e) {
    const std::uint32_t s = tp.in_slot[e];
    F -= tp.received_F[s];
    if constexpr (Rot) T -= tp.received_T[s];
  }
}

// Phase 3, per owned particle: platen contacts (rigid, one deformable body, R* = R),
// second kick, guards.
struct ParticleFinish {
  Particles& p;
  const std::vector<Platen>& platens;
  std::vector<PlatenContacts>& contacts;
  const std::vector<std::uint8_t>& frozen;
  const Domain& domain;
  const HertzDMT& normal;
  const Mindlin& mindlin;
  bool friction;
  double beta, h_dt, half;
  bool kick, check_domain, freeze;
  bool next_bound;  // v_next_max2 wanted (steps on more than one thread: Impl::drift_bound_d2)
  double esc2;  // (escape_speed_limit x wave speed)^2 = limit^2 E V / m

  // A platen's plane and contact arrays, copied into locals per pass.
  struct Plane {
    Vec3 point, normal, velocity;
    std::uint8_t* touching;
    Vec3 *tangential, *force, *torque;
  };

  // Particle q touching platen s at overlap h: its contact force and torque, added to F, T.
  // Out of line, so that the particle loop (most particles touch no platen) stays small.
  template <bool Rot>
  [[gnu::noinline]] void platen_contact(const Plane& pl, std::size_t s, std::size_t q, double h, Vec3& F, Vec3& T,
                                        ThreadResults& my) const {
    const double rq = p.r[q];
    pl.touching[q] = 1;
    my.platen_touching[s].push_back(std::uint32_t(q));
    my.platen_worst[s] = std::max(my.platen_worst[s], h / rq);
    const Vec3 n = -pl.normal;  // from the particle towards the platen
    const double arm = rq - h;
    Vec3 vrel = p.v[q] - pl.velocity;
    if constexpr (Rot) vrel += arm * p.w[q].cross(n);
    const double vn = vrel.dot(n);
    const Vec3 vt = vrel - vn * n;
    const NormalResult nr = normal.force<true>(h, rq);
    double Nf = nr.N;
    if (beta > 0.0) Nf += damping_coefficient(beta, p.m[q], nr.k) * vn;
    Vec3 Tc = Vec3::Zero();
    if (friction) {
      rotate_history(pl.tangential[q], n, Rot ? p.w[q].dot(n) * h_dt : 0.0);
      mindlin(pl.tangential[q], vt, h_dt, nr.a, nr.N_rep);
      Tc = pl.tangential[q];
      if (beta > 0.0) Tc -= damping_coefficient(beta, p.m[q], mindlin.stiffness(nr.a)) * vt;
    }
    pl.force[q] = -Nf * n + Tc;
    pl.torque[q] = Rot ? Vec3(arm * n.cross(Tc)) : Vec3::Zero();
    F += pl.force[q];
    T += pl.torque[q];
  }

  // The owned particles [pb, pe): first those that receive no boundary contribution, then
  // (after `wait_walks`: the earlier ranges' walks are done and their slots written) those
  // that do, tp.receivers[rb, re).
  template <bool Rot, class Wait>
  [[gnu::flatten, gnu::noinline]] void run(const ThreadPartition& tp, std::size_t pb,
                                           std::size_t pe, std::size_t rb, std::size_t re, ThreadResults& my,
                                           const Wait& wait_walks, PhaseClock& clock) const {
    // Raw pointers and the platens' planes in locals: the byte stores to the touching flags
    // would otherwise make the compiler reload every vector's data pointer per particle.
    Vec3* __restrict const X = p.x.data();
    Vec3* __restrict const Vv = p.v.data();
    Vec3* __restrict const Wv = p.w.data();
    Vec3* __restrict const Fv = p.f.data();
    Vec3* __restrict const Tv = p.t.data();
    const double* __restrict const Rv = p.r.data();
    const double* __restrict const Mv = p.m.data();
    const double* __restrict const inv_m = p.inv_m.data();
    const double* __restrict const inv_I = p.inv_I.data();
    const std::uint8_t* __restrict const frz = frozen.data();
    const std::size_t nplat = platens.size();
    Plane pls[ThreadResults::kMaxPlatens];
    for (std::size_t s = 0; s < nplat; ++s)
      pls[s] = {platens[s].point, platens[s].normal, platens[s].velocity, contacts[s].touching.data(),
                contacts[s].tangential.data(), contacts[s].force.data(), contacts[s].torque.data()};
    double v_next_max2 = my.v_next_max2;
    auto one = [&](std::size_t q) {
      Vec3 F = Fv[q];
      Vec3 T = Vec3::Zero();
      if constexpr (Rot) T = Tv[q];
      add_received<Rot>(tp, q, F, T);
      const Vec3 xq = X[q];
      const double rq = Rv[q];
      for (std::size_t s = 0; s < nplat; ++s) {
        const Plane& pl = pls[s];
        const double gap = (xq - pl.point).dot(pl.normal);
        const double h = rq - gap;
        if (h < 0.0) {
          if (pl.touching[q]) [[unlikely]] {
            pl.tangential[q].setZero(); pl.force[q].setZero(); pl.torque[q].setZero(); pl.touching[q] = 0;
          }
          continue;
        }
        platen_contact<Rot>(pl, s, q, h, F, T, my);
      }
      Fv[q] = F;
      if (kick) {
        const Vec3 dv = half * inv_m[q] * F;
        Vv[q] += dv;
        if (next_bound) v_next_max2 = std::max(v_next_max2, (Vv[q] + dv).squaredNorm());  // (the next kick's velocity)
      }
      if constexpr (Rot) {
        Tv[q] = T;
        if (kick) Wv[q] += half * inv_I[q] * T;
      }
      const double probe = xq.sum() + Vv[q].sum() + Wv[q].sum();
      if (!std::isfinite(probe)) [[unlikely]] {
        my.first_bad = std::min(my.first_bad, q);
      } else if (check_domain && !frz[q] && !domain.inside(xq)) [[unlikely]] {
        const double r3 = rq * rq * rq;
        if (freeze && Vv[q].squaredNorm() * Mv[q] < esc2 * r3) ++my.leaving;
        else my.first_bad = std::min(my.first_bad, q);
      }
    };
    const std::uint32_t* const in_start = tp.in_start.data();
    for (std::size_t q = pb; q < pe; ++q)
      if (in_start[q] == in_start[q + 1]) one(q);
    clock.lap(PassPhase::Particles);
    wait_walks();
    clock.lap(PassPhase::WaitWalks);
    for (std::size_t r = rb; r < re; ++r) one(tp.receivers[r]);
    my.v_next_max2 = v_next_max2;
    // The platen totals are summed in particle order (force_pass): with receivers finished
    // last, the lists need sorting; without (one thread, the first range) they are in order.
    if (rb < re)
      for (std::size_t s = 0; s < nplat; ++s) std::sort(my.platen_touching[s].begin(), my.platen_touching[s].end());
    clock.lap(PassPhase::Receivers);
  }
};
}  // namespace

template <bool Adh, bool Fric, bool Bond, bool Rot, bool Per>
bool System::Impl::force_pass(PassMode mode, int nth, StepLoop* loop) {
  const bool stepping = mode == PassMode::Step;
  if (loop && !stepping) throw std::logic_error("engine: a loop of passes that are not steps");
  if (!stepping && (!partition.valid || partition.threads != nth)) partition_threads(nth);
  SpinBarrier barrier(nth);
  const ContactModel& c = model;
  Particles& p = particles;
  const std::size_t n_platens = platens.size();
  const bool timing = time_phases;
  std::vector<PhaseSlot> phase(timing ? std::size_t(nth) : 0);
  std::vector<ThreadResults>& results = pass_scratch.results;
  std::vector<double>& drift_max = pass_scratch.drift_max;

  // The plan of a pass, made by begin_pass() before its threads start: by the calling thread
  // before the region, or in a loop of steps (StepLoop) by thread 0 between two steps while
  // the others wait at the barrier, which publishes it.
  DoneFlag* walked = nullptr;
  DoneFlag* kicked = nullptr;
  DoneFlag* drifted = nullptr;
  double rebuild_limit = 0.0;
  bool stale_partition = false, free_kick = false, speculate = false, rebuilt = false;
  // With bonds, each two-thread step bounds the next one's drifts (drift_bound_d2): the
  // finish takes the largest velocity the next kick gives, the end of the pass the bound.
  const bool bound_next = Bond && stepping && nth > 1;
  std::exception_ptr error;
  double h_dt = 0.0, pass_start = 0.0;
  KernelIsa isa = KernelIsa::Generic;
  std::optional<ParticleFinish> finish;
  const auto begin_pass = [&] {
    if (platens.size() > ThreadResults::kMaxPlatens) throw std::logic_error("too many platens");
    if (loop) history_dt = dt;
    pass_scratch.start(nth);
    walked = pass_scratch.walked.get();
    kicked = pass_scratch.kicked.get();
    drifted = pass_scratch.drifted.get();
    rebuild_limit = rebuild_d2();
    // Contacts change as the sample deforms: the cost-balanced partition is redone now and then.
    stale_partition = nth > 1 && step_count - partition.made_at_step >= ThreadPartition::kMaxAge;
    // A step whose threads do not meet after the kick: each waits only for the later
    // ranges' kicks, whose ghosts its walk reads (`kicked`); the last waits for none. Not in
    // a step that repartitions (known before it starts).
    // - Without bonds (`speculate`): each thread walks before it knows whether the step must
    //   rebuild the list; the walk writes its springs apart (PairHistory::tangential_next), so
    //   the step's histories stay as they were. After its walk each reads the other ranges'
    //   drifts (`drifted`: set after each kick, long done by then) and, in the rare step that
    //   must rebuild, all meet, rebuild from those histories and walk again: the same
    //   results as with the barrier.
    // - With bonds (their fields advance in place): only in a step that cannot rebuild, which
    //   a bound tells: that of the last step's drifts and of the velocities this kick gives,
    //   Impl::drift_bound_d2, below the limit with a margin far above rounding.
    const bool bounded = drift_bound_valid;
    drift_bound_valid = false;  // (set again at the end of a step that completes)
    const bool may_skip = stepping && nth > 1 && partition.valid && partition.threads == nth && !stale_partition;
    constexpr bool speculative = !Bond;
    free_kick = may_skip && (speculative || (bounded && drift_bound_d2 < rebuild_limit * (1.0 - 1e-3)));
    speculate = speculative && free_kick;
    if constexpr (!Bond && Fric) history.size_springs_out();
    rebuilt = false;
    error = nullptr;
    h_dt = history_dt;
    isa = kernel_isa();
    finish.emplace(ParticleFinish{p, platens, platen_contacts, frozen, domain, c.platen_normal, c.platen_tangential,
                                  physics.friction && c.platen_friction, c.damping, h_dt, 0.5 * dt,
                                  stepping, guards.check_domain, guards.freeze_escaped, bound_next,
                                  guards.escape_speed_limit * guards.escape_speed_limit * material.E * 4.0 / 3.0 * dem::pi});
    if (timing) {
      for (PhaseSlot& ps : phase) ps = PhaseSlot{};
      pass_start = PhaseClock::now();
    }
    if (stepping) {  // (nothing in the kicks reads these)
      for (auto& pl : platens) pl.point += dt * pl.velocity;
      ++step_count;
      time += dt;
    }
  };

  // One thread's share of the pass. On one thread it is called directly: an OpenMP region
  // of one thread still ends in libgomp's team barrier, a futex call per step (~2 % of a
  // 500-particle replica's step).
  // A range's ghosts (ThreadPartition): its receivers' positions, velocities and spins,
  // streamed by their owner, state(q) giving receiver q's (then a fence: a barrier or the
  // kicked flag, both release stores, follow every call).
  const auto stream_ghosts = [&](const int tid, const auto& state) {
    ThreadPartition& tp = partition;
    for (std::size_t g = tp.receiver_begin[std::size_t(tid)]; g < tp.receiver_begin[std::size_t(tid) + 1]; ++g) {
      const KickedState k = state(tp.receivers[g]);
      stream_store(tp.ghost_x[g], k.x);
      stream_store(tp.ghost_v[g], k.v);
      if constexpr (Rot) stream_store(tp.ghost_w[g], k.w);
    }
    stream_fence();
  };
  // Once they are those the walk reads: after the kick (or a rebuild).
  const auto write_ghosts = [&](const int tid) {
    stream_ghosts(tid, [&](const std::uint32_t q) { return KickedState{p.x[q], p.v[q], Rot ? p.w[q] : Vec3()}; });
  };
  // Before the kick, in a step whose threads do not meet after it (free_kick): the state
  // each receiver will have after the first kick (kicked_state, as kick_drift computes it:
  // the same bits), so that the earlier ranges' walks can start as soon as their own kicks
  // end rather than after this whole kick. kick_drift then does the receivers again, with
  // the rest.
  const auto write_kicked_ghosts = [&](const int tid) {
    stream_ghosts(tid, [&](const std::uint32_t q) { return kicked_state<Rot>(p, q, 0.5 * dt, dt); });
  };
  // A rebuild of the neighbour list (if `rebuild`) and a new partition, every thread
  // taking part (thread 0 the serial parts), then the ghosts of the new partition.
  const auto rebuild_and_partition = [&](const int tid, const bool rebuild) {
    if (rebuild) {
      if (tid == 0) {
        rebuilt = true;
        try { build_begin(nth); } catch (...) { error = std::current_exception(); }
      }
      barrier.wait();
      if (!error) build_candidates(tid, nth);
      barrier.wait();
    }
    if (tid == 0 && !error) {
      try {
        if (rebuild) {
          build_end();
          if constexpr (!Bond && Fric) history.size_springs_out();
        }
        if (nth > 1) prepare_partition_work(nth);
      } catch (...) { error = std::current_exception(); }
    }
    if (nth > 1) {  // (the cut's work estimated by every thread, for the particles it owned)
      barrier.wait();
      if (!error) estimate_partition_work(tid, nth);
      barrier.wait();
    }
    if (tid == 0 && !error) {
      try {
        partition_threads(nth, nth > 1);
      } catch (...) { error = std::current_exception(); }
    }
    barrier.wait();
    if (!error && nth > 1) {
      write_ghosts(tid);
      barrier.wait();
    }
  };
  // A thread's walk of its pairs (with the copy of the ghosts it reads), its boundary
  // slots streamed to their readers (ThreadPartition) at the end.
  const auto walk = [&](const int tid, ThreadResults& my) {
    ThreadPartition& tp = partition;
    ThreadPartition::GhostCopy& ghosts = tp.ghost_copy[std::size_t(tid)];
    if (tid + 1 < nth) {
      const std::size_t g0 = tp.receiver_begin[std::size_t(tid) + 1], n = tp.receivers.size() - g0;
      std::copy_n(tp.ghost_x.begin() + std::ptrdiff_t(g0), n, ghosts.x.begin() + std::ptrdiff_t(g0));
      std::copy_n(tp.ghost_v.begin() + std::ptrdiff_t(g0), n, ghosts.v.begin() + std::ptrdiff_t(g0));
      if constexpr (Rot) std::copy_n(tp.ghost_w.begin() + std::ptrdiff_t(g0), n, ghosts.w.begin() + std::ptrdiff_t(g0));
    }
    const PairKernel<Adh, Fric, Bond, Rot, Per> compute{
        {c.pair_normal, c.pair_tangential, 2.0 * c.damping, c.tangential_damping_ratio},
        {c.bridge, c.damping, c.bridge_tangential_damping_ratio},
        {c.bridge, c.pair_normal, c.pair_tangential, c.damping},
        &domain, p.x.data(), p.v.data(), p.w.data(), p.r.data(),
        pairs.i.data(), pairs.j.data(), pairs.R_star.data(), pairs.m_star.data(), pairs.inv_R_star.data(),
        Bond ? pairs.bridge_damping.data() : nullptr, pairs.touching.data(), ghosts.x.data(), ghosts.v.data(),
        ghosts.w.data(), tp.ghost_r.data(), tp.ghost_of.data(), history.view(), h_dt,
        {strain_rate[0], strain_rate[1], strain_rate[2]}, strain_rate != Vec3::Zero()};
    ThreadPartition::SlotBuffer& own_slots = tp.slot_buffer[std::size_t(tid)];
    const PairSlots slots{p.f.data(), p.t.data(), record_pair_forces ? pairs.force_on_i.data() : nullptr, tp.slot.data(),
                          own_slots.F.data(), own_slots.T.data()};
    walk_pairs<Rot>(isa, compute, tp, tid, my, slots);
    if (tid + 1 < nth) {  // the slots to their readers (ThreadPartition)
      const std::size_t s0 = tp.slot_begin[std::size_t(tid)], n = own_slots.F.size();
      stream_copy(tp.received_F.data() + s0, own_slots.F.data(), n);
      if constexpr (Rot) stream_copy(tp.received_T.data() + s0, own_slots.T.data(), n);
      stream_fence();  // (before the done flag, a release store)
    }
  };
  const auto share = [&](const int tid) {
    PhaseClock clock{timing ? &phase[std::size_t(tid)].seconds : nullptr, pass_start};
    clock.lap(PassPhase::Fork);
    flush_denormals();
    ThreadResults& my = results[std::size_t(tid)];
    // This thread's busy time in an ordinary step (ThreadPartition::busy): the pass less its
    // waits at the barrier and for the earlier walks; not in steps that rebuild or
    // repartition.
    bool measure = stepping && nth > 1;
    const double t_start = measure ? PhaseClock::now() : 0.0;
    double t_kicked = 0.0, waited = 0.0;
    if (!stepping && nth > 1) {
      write_ghosts(tid);
      clock.lap(PassPhase::Kick);
      barrier.wait();
    }
    if (stepping) {
      const std::size_t N = p.size();
      // Read before the barrier: thread 0 may change the partition after it.
      const bool repartition = !partition.valid || partition.threads != nth || stale_partition;
      // The particles of the last force pass, if it had as many threads (their data stays on
      // this core).
      const auto [b, e] = partition.last_range(tid, nth, N);
      if (free_kick && tid > 0) {  // (the first range's ghosts: none; nobody waits for its flag)
        write_kicked_ghosts(tid);
        kicked[std::size_t(tid)].set();
      }
      drift_max[std::size_t(tid)] = kick_drift<Rot>(p, x_at_build, b, e, dt);
      if (speculate) drifted[std::size_t(tid)].set();
      // (after a new partition, and after a rebuild, they are written again below)
      if (!repartition && !free_kick) write_ghosts(tid);
      clock.lap(PassPhase::Kick);
      if (measure) t_kicked = PhaseClock::now();
      if (free_kick) {
        for (int u = tid + 1; u < nth; ++u) kicked[std::size_t(u)].wait();
      } else {
        barrier.wait();
        clock.lap(PassPhase::Barrier);
        // A rebuild when some particle moved more than half the skin (less under cell strain:
        // rebuild_d2) relative to the cell map since the last one:
        // every thread reads the same maxima, so all take the same branch.
        const bool rebuild = *std::max_element(drift_max.begin(), drift_max.end()) > rebuild_limit;
        if (rebuild || repartition) {
          measure = false;
          rebuild_and_partition(tid, rebuild);
          clock.lap(PassPhase::Rebuild);
        }
      }
    }
    clock.lap(PassPhase::Barrier);
    const double t_resumed = measure ? PhaseClock::now() : 0.0;
    if (!error) {
      walk(tid, my);
      if (speculate) {
        // The other ranges' drifts: the same maxima on every thread, the same branch.
        for (int u = 0; u < nth; ++u)
          if (u != tid) drifted[std::size_t(u)].wait();
        if (*std::max_element(drift_max.begin(), drift_max.end()) > rebuild_limit) [[unlikely]] {
          measure = false;
          clock.lap(PassPhase::Walk);
          barrier.wait();  // (every walk done: the rebuild rewrites what they read)
          rebuild_and_partition(tid, true);
          clock.lap(PassPhase::Rebuild);
          if (!error) {
            my.reset();
            walk(tid, my);
          }
        }
      }
    }
    if (!error) {
      ThreadPartition& tp = partition;
      if (nth > 1) walked[std::size_t(tid)].set();  // (on one thread nobody waits)
      clock.lap(PassPhase::Walk);
      // Particles that receive boundary contributions wait for the walks of the earlier
      // ranges (they send them: no later range does).
      const auto wait_walks = [&] {
        const double w0 = measure ? PhaseClock::now() : 0.0;
        for (int u = 0; u < tid; ++u) walked[std::size_t(u)].wait();
        if (measure) waited += PhaseClock::now() - w0;
      };
      finish->run<Rot>(tp, tp.particle_begin[std::size_t(tid)], tp.particle_begin[std::size_t(tid) + 1],
                      tp.receiver_begin[std::size_t(tid)], tp.receiver_begin[std::size_t(tid) + 1], my, wait_walks,
                      clock);
      if (measure) {
        ThreadBusy& b = tp.busy[std::size_t(tid)];
        b.seconds += (t_kicked - t_start) + (PhaseClock::now() - t_resumed) - waited;
        ++b.passes;
      }
    }
    if (timing) phase[std::size_t(tid)].end = clock.t;
  };
  // After the threads' shares: phase times, then (serial, in a fixed order) guards,
  // breaks (in pair order), platen totals, escapes. Returns whether the pass rebuilt.
  const auto conclude = [&]() -> bool {
    if (timing) {
      const double end = PhaseClock::now();
      if (phase_sums.seconds.size() < std::size_t(nth)) phase_sums.seconds.resize(std::size_t(nth), {});
      for (int t = 0; t < nth; ++t) {
        PhaseSlot& ps = phase[std::size_t(t)];
        ps.seconds[std::size_t(PassPhase::Join)] += end - ps.end;
        for (int k = 0; k < kPassPhases; ++k) phase_sums.seconds[std::size_t(t)][std::size_t(k)] += ps.seconds[std::size_t(k)];
      }
      ++phase_sums.passes;
    }
    if (error) std::rethrow_exception(error);
    if constexpr (!Bond && Fric) history.swap_springs();  // (the walk's springs: the history now)
    pair_forces_current = record_pair_forces;

    // Serial, in a fixed order: guards, breaks (in pair order), platen totals, escapes.
    Worst w;
    for (const auto& r : results) w.offer(r.worst.ratio, r.worst.pair);
    max_overlap = w.ratio;
    if (w.ratio > guards.max_overlap) {
      std::ostringstream os;
      os << "step " << step_count << ": overlap " << w.ratio << " of the smaller radius between particles "
         << pairs.i[w.pair] << " and " << pairs.j[w.pair] << " exceeds the guard " << guards.max_overlap
         << " (time step too large, loading too fast, or particles squeezed beyond the Hertz range)";
      throw NumericalError(os.str());
    }
    if constexpr (Bond) {
      std::vector<PendingBreak> all;
      for (const auto& r : results) all.insert(all.end(), r.breaks.begin(), r.breaks.end());
      std::sort(all.begin(), all.end(), [](const PendingBreak& a, const PendingBreak& b) { return a.pair < b.pair; });
      for (const auto& b : all) {
        const std::size_t k = b.pair;
        const std::uint32_t i = pairs.i[k], j = pairs.j[k];
        const Vec3 dx = Per ? domain.separation(p.x[i], p.x[j]) : Vec3(p.x[j] - p.x[i]);
        const double d = std::sqrt(dx.squaredNorm());
        breaks.push_back({i, j, step_count, b.mode, p.x[i] + dx * (p.r[i] / (p.r[i] + p.r[j]))});
        history.break_bridge(k, d);
      }
    }
    for (std::size_t s = 0; s < platens.size(); ++s) {
      double worst = 0.0;
      for (const auto& r : results) worst = std::max(worst, r.platen_worst[s]);
      if (worst > guards.max_overlap) {
        std::ostringstream os;
        os << "step " << step_count << ": overlap " << worst << " of the radius between a particle and platen " << s
           << " exceeds the guard " << guards.max_overlap;
        throw NumericalError(os.str());
      }
      const PlatenContacts& pc = platen_contacts[s];
      Vec3 total = Vec3::Zero();
      int cnt = 0;
      // In particle order (threads own ascending ranges): deterministic sum, and serial work
      // proportional to the contacts rather than to N.
      for (const auto& r : results)
        for (const std::uint32_t q : r.platen_touching[s]) { total -= pc.force[q]; ++cnt; }
      platens[s].force = total;
      platens[s].contacts = cnt;
    }
    std::size_t first_bad = std::numeric_limits<std::size_t>::max();
    int leaving = 0;
    for (const auto& r : results) { first_bad = std::min(first_bad, r.first_bad); leaving += r.leaving; }
    finish_particles(first_bad, leaving);
    if (bound_next) {
      // The bound for the next step (Impl::drift_bound_d2): |x' - x_b| <= |x - x_b| + dt |v'|,
      // from this kick's drifts (0 after a rebuild: x_at_build is x) and the next kick's
      // velocities (frozen particles stay put).
      const double d2 = rebuilt ? 0.0 : *std::max_element(drift_max.begin(), drift_max.end());
      if (free_kick && d2 > rebuild_limit)
        throw std::logic_error("engine: step " + std::to_string(step_count) +
                               " should have rebuilt the neighbour list: its drift bound was wrong");
      double v2 = 0.0;
      for (const auto& r : results) v2 = std::max(v2, r.v_next_max2);
      const double bound = std::sqrt(d2) + dt * std::sqrt(v2);
      drift_bound_d2 = bound * bound;
      drift_bound_valid = std::isfinite(drift_bound_d2);
    }
    return rebuilt;
  };

  begin_pass();
  if (!loop) {  // one pass (System::step, System::evaluate)
    if (nth == 1) {
      share(0);
    } else {
#pragma omp parallel num_threads(nth)
      share(omp_get_thread_num());
    }
    return conclude();
  }
  // A loop of steps (System::run_while): one parallel region for all of them. Between two
  // steps thread 0 concludes the one, runs the caller's after_each, and plans the next,
  // while the others wait at the barrier: two of our barriers instead of the region's fork
  // and join (~5.5 us of a two-thread ~170 us step on 5000 particles; two threads +2-4 % on
  // 5000 particles, +16 % on 500, docs/BENCHMARKS.md issue 12 session 20). The loop leaves
  // the region when after_each says stop, or when the next step needs what a region cannot
  // change under its threads (StepLoop::next). (Returns false: run_while reads no rebuild.)
  const auto between = [&]() -> bool {
    const bool r = conclude();
    return loop->next(*this, nth, r) && platens.size() == n_platens && time_phases == timing && (begin_pass(), true);
  };
  if (nth == 1) {  // (no region: see share)
    do share(0);
    while (between());
    return false;
  }
  std::exception_ptr loop_error;
  bool more = true;
#pragma omp parallel num_threads(nth)
  {
    const int tid = omp_get_thread_num();
    for (;;) {
      share(tid);
      barrier.wait();  // (every share done: thread 0 reads their results)
      if (tid == 0) {
        try {
          more = between();
        } catch (...) {
          loop_error = std::current_exception();
          more = false;
        }
      }
      barrier.wait();  // (the next step's plan, or the end, published)
      if (!more) break;
    }
  }
  if (loop_error) std::rethrow_exception(loop_error);
  return false;
}

namespace {
template <int Bits>
bool dispatch(System::Impl& s, int bits, PassMode mode, int threads, StepLoop* loop) {
  if constexpr (Bits >= 0) {
    if (bits == Bits)
      return s.force_pass<bool(Bits & 1), bool(Bits & 2), bool(Bits & 4), bool(Bits & 8), bool(Bits & 16)>(mode, threads,
                                                                                                             loop);
    return dispatch<Bits - 1>(s, bits, mode, threads, loop);
  }
  return false;
}
}  // namespace

bool System::Impl::pass(PassMode mode, int threads, StepLoop* loop) {
  const int bits = int(physics.adhesion) | int(physics.friction) << 1 | int(physics.bonds) << 2 |
                   int(physics.rotation) << 3 | int(domain.any_periodic()) << 4;
  return dispatch<31>(*this, bits, mode, threads, loop);
}

}  // namespace powdem::dem
