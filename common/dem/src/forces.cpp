// Force pass: one compiled kernel per physics combination (Physics flags become template
// parameters, so a disabled law is not in the loop at all). The kernel owns the loop, the
// kinematics and the memory; the laws of each bridge state are the evaluators of
// pair_evaluators.hpp.
//
// Deterministic sums without a gather pass: every particle sums its pair contributions in
// pair order (the list is sorted by (i, j)), then its platen contacts. Thread t owns the
// particles [b_t, b_t+1) and the pairs whose i is one of them (a contiguous range of the
// list, in order). A pair whose j lies beyond the owner's range (a boundary pair) is
// computed first, by any thread, into its slots; after one barrier each thread starts its
// particles' sums with the boundary contributions they receive (all from earlier ranges,
// so earlier in pair order), then walks its own pairs in order, scattering to i and j.
// Every particle thus adds the same terms in the same order for any thread count: bitwise
// identical results with 1 or N threads. Then, still per owned particle: platen contacts,
// second kick and guards.
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <omp.h>
#include "impl.hpp"
#include "pair_evaluators.hpp"

namespace powdem::dem {

namespace {
struct Worst {
  double ratio = 0.0;
  std::size_t pair = std::numeric_limits<std::size_t>::max();
  void offer(double ov, std::size_t k) {  // the largest ratio; ties: the lowest pair
    if (ov > ratio || (ov == ratio && k < pair)) { ratio = ov; pair = k; }
  }
};
struct PendingBreak {
  std::size_t pair;
  BreakMode mode;
};
// Per-thread results of a force pass, merged serially in a fixed order afterwards.
struct ThreadResults {
  Worst worst;
  std::vector<PendingBreak> breaks;
  double platen_worst[8] = {};
  std::size_t first_bad = std::numeric_limits<std::size_t>::max();
  int leaving = 0;
};
}  // namespace

void System::Impl::partition_threads(int threads) {
  ThreadPartition& tp = partition;
  const std::size_t N = particles.size(), np = pairs.size();
  tp.threads = threads;
  tp.particle_begin.assign(std::size_t(threads) + 1, 0);
  tp.pair_begin.assign(std::size_t(threads) + 1, 0);
  // Balance pairs owned (by i) plus one unit per particle (kick, platens).
  const double total = double(np) + double(N);
  std::size_t k = 0;
  double work = 0.0;
  int t = 1;
  for (std::size_t p = 0; p < N && t < threads; ++p) {
    const std::size_t k0 = k;
    while (k < np && pairs.i[k] == p) ++k;
    work += double(k - k0) + 1.0;
    while (t < threads && work >= total * t / threads) {
      tp.particle_begin[std::size_t(t)] = std::uint32_t(p + 1);
      tp.pair_begin[std::size_t(t)] = k;
      ++t;
    }
  }
  for (; t < threads; ++t) {
    tp.particle_begin[std::size_t(t)] = std::uint32_t(N);
    tp.pair_begin[std::size_t(t)] = np;
  }
  tp.particle_begin[std::size_t(threads)] = std::uint32_t(N);
  tp.pair_begin[std::size_t(threads)] = np;

  tp.boundary.clear();
  tp.is_boundary.assign(np, 0);
  for (int u = 0; u < threads; ++u) {
    const std::uint32_t end = tp.particle_begin[std::size_t(u) + 1];
    for (std::size_t q = tp.pair_begin[std::size_t(u)]; q < tp.pair_begin[std::size_t(u) + 1]; ++q)
      if (pairs.j[q] >= end) { tp.boundary.push_back(std::uint32_t(q)); tp.is_boundary[q] = 1; }
  }
  // Per particle, the boundary pairs it is j of, in pair order.
  tp.in_start.assign(N + 1, 0);
  for (std::uint32_t q : tp.boundary) ++tp.in_start[pairs.j[q] + 1];
  for (std::size_t p = 0; p < N; ++p) tp.in_start[p + 1] += tp.in_start[p];
  tp.in_pair.resize(tp.boundary.size());
  std::vector<std::uint32_t> fill(tp.in_start.begin(), tp.in_start.end() - 1);
  for (std::uint32_t q : tp.boundary) tp.in_pair[fill[pairs.j[q]]++] = q;
  tp.valid = true;
}

// One pair's kinematics, evaluator dispatch and result. Built inside the parallel region
// (a thread-local value holding raw pointers), so that the compiler keeps the pointers in
// registers across the byte stores to `touching`.
template <bool Adh, bool Fric, bool Bond, bool Rot, bool Per>
struct PairKernel {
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
  PairHistory* history;
  double h_dt;

  // Pair k: its result (force on i, torques on i and j) and history; false if not touching.
  [[gnu::always_inline]] bool operator()(std::size_t k, ThreadResults& my, Vec3& Fi, Vec3& Ti, Vec3& Tj) const {
    const std::uint32_t i = I[k], j = J[k];
    const Vec3 dx = Per ? domain->separation(X[i], X[j]) : Vec3(X[j] - X[i]);
    const double d2 = dx.squaredNorm();
    const double ri = Rad[i], rj = Rad[j], rsum = ri + rj;
    BridgeState state = BridgeState::None;
    if constexpr (Bond) state = history->bridge[k];
    // Pairs not in contact leave their force slots stale: the sums skip them.
    if (state == BridgeState::None && d2 >= rsum * rsum) {
      if constexpr (Fric) history->tangential[k].setZero();
      touching[k] = 0;
      return false;
    }
    PairKinematics g;
    g.d = std::sqrt(d2);
    g.n = dx * (1.0 / g.d);
    g.h = rsum - g.d;
    g.R_star = R_star[k];
    g.m_star = m_star[k];
    g.dt = h_dt;
    const double arm_i = ri - 0.5 * g.h, arm_j = rj - 0.5 * g.h;  // a_i + a_j = d
    // guard: Hertz overlap, or bridge compression from its reference distance
    my.worst.offer((state == BridgeState::None ? g.h : (Bond ? history->ref_distance[k] - g.d : g.h)) / std::min(ri, rj), k);
    // Relative velocity of i's contact point with respect to j's.
    Vec3 vrel = V[i] - V[j];
    if constexpr (Rot) vrel += (arm_i * W[i] + arm_j * W[j]).cross(g.n);
    g.vn = vrel.dot(g.n);
    g.vt = vrel - g.vn * g.n;
    if constexpr (Rot) {
      g.spin_dt = 0.5 * (W[i] + W[j]).dot(g.n) * h_dt;
      g.wrel = W[i] - W[j];
    }
    // One evaluator per bridge state; the result is built in place (no copy).
    const PairResult r =
        !Bond || state == BridgeState::None ? contact(g, history->tangential[k])
        : state == BridgeState::Intact      ? intact(g, *history, k, bridge_damping[k], inv_R_star[k])
                                            : broken(g, *history, k);
    if (!r.touching) {
      touching[k] = 0;
      return false;
    }
    if constexpr (Bond)
      if (r.broke != BreakMode::None) my.breaks.push_back({k, r.broke});
    touching[k] = 1;
    Fi = -r.N * g.n + r.T;
    if constexpr (Rot) {
      const Vec3 nxT = g.n.cross(r.T);
      Ti = arm_i * nxT + r.M;
      Tj = arm_j * nxT - r.M;
    }
    return true;
  }
};

template <bool Adh, bool Fric, bool Bond, bool Rot, bool Per>
void System::Impl::force_pass(bool kick) {
  const int nth = omp_get_max_threads();
  if (!partition.valid || partition.threads != nth) partition_threads(nth);
  const ThreadPartition& tp = partition;

  const ContactModel& c = model;
  const PairKernel<Adh, Fric, Bond, Rot, Per> kernel_proto{
      {c.pair_normal, c.pair_tangential, c.damping, c.tangential_damping_ratio},
      {c.bridge, c.damping, c.bridge_tangential_damping_ratio},
      {c.bridge, c.pair_normal, c.pair_tangential, c.damping},
      &domain, particles.x.data(), particles.v.data(), particles.w.data(), particles.r.data(),
      pairs.i.data(), pairs.j.data(), pairs.R_star.data(), pairs.m_star.data(), pairs.inv_R_star.data(),
      Bond ? pairs.bridge_damping.data() : nullptr, pairs.touching.data(), &history, history_dt};
  const double h_dt = history_dt;
  std::vector<ThreadResults> results(static_cast<std::size_t>(nth));

  Particles& p = particles;
  Vec3* const Fp = p.f.data();
  Vec3* const Tp = p.t.data();
  Vec3* const pair_F = pairs.force_on_i.data();
  Vec3* const pair_Ti = pairs.torque_on_i.data();
  Vec3* const pair_Tj = pairs.torque_on_j.data();
  const std::uint8_t* const touch = pairs.touching.data();

  // Platens: rigid, one deformable body, R* = R.
  const HertzDMT& plat_normal = c.platen_normal;
  const Mindlin& plat_mindlin = c.platen_tangential;
  const bool plat_fric = physics.friction && c.platen_friction;
  const double beta = c.damping;
  const std::size_t nplat = platens.size();
  if (nplat > std::size(ThreadResults{}.platen_worst)) throw std::logic_error("too many platens");
  const double half = 0.5 * dt;
  const bool check_dom = guards.check_domain;
  const bool freeze = guards.freeze_escaped;
  // (escape_speed_limit x wave speed)^2 = limit^2 E V / m: compared per particle.
  const double esc2 = guards.escape_speed_limit * guards.escape_speed_limit * material.E * 4.0 / 3.0 * dem::pi;

#pragma omp parallel num_threads(nth)
  {
    flush_denormals();
    const int tid = omp_get_thread_num();
    ThreadResults& my = results[std::size_t(tid)];
    const PairKernel<Adh, Fric, Bond, Rot, Per> compute = kernel_proto;
    // Phase 1: boundary pairs, shared evenly, into their slots.
    if (!tp.boundary.empty()) {
#pragma omp for schedule(static)
      for (std::size_t b = 0; b < tp.boundary.size(); ++b) {
        const std::size_t k = tp.boundary[b];
        compute(k, my, pair_F[k], pair_Ti[k], pair_Tj[k]);
      }
    }
    // Phase 2: own particles' sums in pair order.
    const std::size_t pb = tp.particle_begin[std::size_t(tid)], pe = tp.particle_begin[std::size_t(tid) + 1];
    for (std::size_t q = pb; q < pe; ++q) {
      Vec3 F = Vec3::Zero(), T = Vec3::Zero();
      for (std::uint32_t e = tp.in_start[q]; e < tp.in_start[q + 1]; ++e) {
        const std::uint32_t k = tp.in_pair[e];
        if (!touch[k]) continue;
        F -= pair_F[k];
        if constexpr (Rot) T += pair_Tj[k];
      }
      Fp[q] = F;
      if constexpr (Rot) Tp[q] = T;
    }
    const std::uint8_t* const is_boundary = tp.is_boundary.data();
    const std::size_t kb = tp.pair_begin[std::size_t(tid)], ke = tp.pair_begin[std::size_t(tid) + 1];
    for (std::size_t k = kb; k < ke; ++k) {
      const std::uint32_t i = compute.I[k], j = compute.J[k];
      if (is_boundary[k]) {
        if (!touch[k]) continue;
        Fp[i] += pair_F[k];
        if constexpr (Rot) Tp[i] += pair_Ti[k];
        continue;
      }
      Vec3 Fi, Ti, Tj;
      if (!compute(k, my, Fi, Ti, Tj)) continue;
      pair_F[k] = Fi;  // for virial_stress()
      Fp[i] += Fi;
      Fp[j] -= Fi;
      if constexpr (Rot) {
        Tp[i] += Ti;
        Tp[j] += Tj;
      }
    }
    // Phase 3, per own particle: platen contacts, second kick, guards.
    for (std::size_t q = pb; q < pe; ++q) {
      Vec3 F = Fp[q];
      Vec3 T = Vec3::Zero();
      if constexpr (Rot) T = Tp[q];
      for (std::size_t s = 0; s < nplat; ++s) {
        const Platen& pl = platens[s];
        PlatenContacts& pc = platen_contacts[s];
        const double gap = (p.x[q] - pl.point).dot(pl.normal);
        const double h = p.r[q] - gap;
        if (h < 0.0) {
          if (pc.touching[q]) { pc.tangential[q].setZero(); pc.force[q].setZero(); pc.torque[q].setZero(); pc.touching[q] = 0; }
          continue;
        }
        pc.touching[q] = 1;
        my.platen_worst[s] = std::max(my.platen_worst[s], h / p.r[q]);
        const Vec3 n = -pl.normal;  // from the particle towards the platen
        const double arm = p.r[q] - h;
        Vec3 vrel = p.v[q] - pl.velocity;
        if constexpr (Rot) vrel += arm * p.w[q].cross(n);
        const double vn = vrel.dot(n);
        const Vec3 vt = vrel - vn * n;
        const NormalResult nr = plat_normal.force<true>(h, p.r[q]);
        double Nf = nr.N;
        if (beta > 0.0) Nf += damping_coefficient(beta, p.m[q], nr.k) * vn;
        Vec3 Tc = Vec3::Zero();
        if (plat_fric) {
          rotate_history(pc.tangential[q], n, Rot ? p.w[q].dot(n) * h_dt : 0.0);
          plat_mindlin(pc.tangential[q], vt, h_dt, nr.a, nr.N_rep);
          Tc = pc.tangential[q];
          if (beta > 0.0) Tc -= damping_coefficient(beta, p.m[q], plat_mindlin.stiffness(nr.a)) * vt;
        }
        pc.force[q] = -Nf * n + Tc;
        pc.torque[q] = Rot ? Vec3(arm * n.cross(Tc)) : Vec3::Zero();
        F += pc.force[q];
        T += pc.torque[q];
      }
      Fp[q] = F;
      if (kick) p.v[q] += half * p.inv_m[q] * F;
      if constexpr (Rot) {
        Tp[q] = T;
        if (kick) p.w[q] += half * p.inv_I[q] * T;
      }
      const double probe = p.x[q].sum() + p.v[q].sum() + p.w[q].sum();
      if (!std::isfinite(probe)) {
        my.first_bad = std::min(my.first_bad, q);
      } else if (check_dom && !frozen[q] && !domain.inside(p.x[q])) {
        const double r3 = p.r[q] * p.r[q] * p.r[q];
        if (freeze && p.v[q].squaredNorm() * p.m[q] < esc2 * r3) ++my.leaving;
        else my.first_bad = std::min(my.first_bad, q);
      }
    }
  }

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
  for (std::size_t s = 0; s < nplat; ++s) {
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
    for (std::size_t q = 0; q < p.size(); ++q)  // fixed order: deterministic sum
      if (pc.touching[q]) { total -= pc.force[q]; ++cnt; }
    platens[s].force = total;
    platens[s].contacts = cnt;
  }
  std::size_t first_bad = std::numeric_limits<std::size_t>::max();
  int leaving = 0;
  for (const auto& r : results) { first_bad = std::min(first_bad, r.first_bad); leaving += r.leaving; }
  finish_particles(first_bad, leaving);
}

namespace {
template <int Bits>
void dispatch(System::Impl& s, int bits, bool kick) {
  if constexpr (Bits >= 0) {
    if (bits == Bits) {
      s.force_pass<bool(Bits & 1), bool(Bits & 2), bool(Bits & 4), bool(Bits & 8), bool(Bits & 16)>(kick);
      return;
    }
    dispatch<Bits - 1>(s, bits, kick);
  }
}
}  // namespace

void System::Impl::forces(bool kick) {
  const int bits = int(physics.adhesion) | int(physics.friction) << 1 | int(physics.bonds) << 2 |
                   int(physics.rotation) << 3 | int(domain.any_periodic()) << 4;
  dispatch<31>(*this, bits, kick);
}

}  // namespace powdem::dem
