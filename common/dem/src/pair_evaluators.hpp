#pragma once
// Per-bond-state pair evaluators: small value types, built once per force pass from the
// ContactModel, each with one call taking the pair's kinematics and its own history and
// returning a PairResult. The kernel template (forces.cpp) owns the loop and memory,
// computes the kinematics, picks the evaluator from the bridge state and writes the result
// to the pair's slots. A new law touches its evaluator here and one dispatch line there.
// Compile-time switches (Adh, Fric, Rot) remove what a scene does not enable.
#include <cstddef>
#include "pair_history.hpp"
#include "powdem/dem/contact_laws.hpp"

namespace powdem::dem {

// Geometry and relative motion of a pair (i, j), i < j.
struct PairKinematics {
  Vec3 n;                  // unit normal from i to j
  double d = 0.0;          // centre distance
  double h = 0.0;          // overlap R_i + R_j - d
  double R_star = 0.0;     // R_i R_j / (R_i + R_j)
  double m_star = 0.0;     // reduced mass
  double vn = 0.0;         // normal relative velocity, > 0 approaching
  Vec3 vt;                 // tangential velocity of i's contact point relative to j's
  Vec3 wrel;               // w_i - w_j (rotations and bonds on)
  double spin_dt = 0.0;    // mean spin of the pair about n times dt (rotations on)
  double dt = 0.0;         // time over which the history advances
  double arm_i = 0.0;      // lever arms from the centres to the contact point (a_i + a_j = d)
  double arm_j = 0.0;
};

// What a touching pair without a bridge exerts: normal force N (compression positive) and
// tangential force T on i, i.e. F_i = -N n + T (no contact moment).
struct ContactForce {
  double N = 0.0;
  Vec3 T;                  // set only with friction
};

// What a bridge pair exerts: N and T as above, contact moment M on i (on j: -M);
// touching false when the pair is not in contact (its force slots are left stale); broke:
// a bridge failed this step.
struct PairResult {
  double N = 0.0;
  Vec3 T = Vec3::Zero();
  Vec3 M = Vec3::Zero();
  bool touching = true;
  BreakMode broke = BreakMode::None;
};

// A touching pair without a bridge: Hertz + DMT normal law (Eq. 1-2), Mindlin tangential
// spring with the Coulomb limit on the repulsive part (Eq. 3), viscous damping. The laws
// are held by value: the kernel's stores through force pointers cannot alias them, so
// their constants stay in registers.
template <bool Adh, bool Fric>
struct HertzMindlinContact {
  HertzDMT normal;
  Mindlin tangential;
  double two_beta;         // 2 beta of c = 2 beta sqrt(m* k); 0: no damping
  double ct_over_cn;       // sqrt(k_t / k_n)

  [[gnu::always_inline]] ContactForce operator()(const PairKinematics& g, Vec3& spring) const {
    ContactForce r;
    const NormalResult nr = normal.force<Adh>(g.h, g.R_star);
    // c_n = damping_coefficient(beta, m*, k_n), with 2 beta folded
    const double c_n = two_beta > 0.0 ? two_beta * std::sqrt(g.m_star * nr.k) : 0.0;
    r.N = nr.N + c_n * g.vn;
    if constexpr (Fric) {
      rotate_history(spring, g.n, g.spin_dt);
      tangential(spring, g.vt, g.dt, nr.a, nr.N_rep);
      r.T = spring - (c_n * ct_over_cn) * g.vt;
    }
    return r;
  }
};

// An intact solid bridge (Eq. 4-6): forces and moments from the displacements and
// rotations accumulated since formation (u_N exact from the reference distance), the
// fracture check of Eq. 7; a bridge that fails carries nothing from this step on.
template <bool Rot>
struct IntactBridge {
  SolidBridge bridge;
  double beta;
  double ct_over_cn;       // sqrt(k_T / k_N)

  // c_n: the pair's bridge damping coefficient; inv_R: 1 / R*.
  [[gnu::always_inline]] PairResult operator()(const PairKinematics& g, const PairHistory::View& hist, std::size_t k,
                                               double c_n, double inv_R) const {
    PairResult r;
    const double R = g.R_star;
    const double kN = bridge.k_N(R), kT = bridge.k_T(R);
    const double uN = hist.ref_distance[k] - g.d;  // compression positive
    r.N = kN * uN;
    Vec3& uT = hist.tangential[k];
    rotate_history(uT, g.n, g.spin_dt);
    uT += g.vt * g.dt;
    r.T = -kT * uT;
    double MN = 0.0;
    Vec3 MT = Vec3::Zero();
    if constexpr (Rot) {
      const double wn = g.wrel.dot(g.n);
      hist.twisting[k] += wn * g.dt;
      Vec3& thT = hist.bending[k];
      rotate_history(thT, g.n, g.spin_dt);
      thT += (g.wrel - wn * g.n) * g.dt;
      MN = -bridge.k_twist(R) * hist.twisting[k];
      MT = -bridge.k_bend(R) * thT;
      r.M = MN * g.n + MT;
    }
    r.broke = bridge.check_squared(r.N, r.T.squaredNorm(), MN, MT.squaredNorm(), inv_R);
    if (r.broke != BreakMode::None) [[unlikely]] {
      r.N = 0.0; r.T.setZero(); r.M.setZero();
    } else if (beta > 0.0) {
      r.N += c_n * g.vn;
      r.T -= (c_n * ct_over_cn) * g.vt;
    }
    return r;
  }
};

// A broken bridge (Eq. 8): in contact only back at the break distance; bonded normal
// stiffness plus adhesion in compression, Mindlin on the fracture surface (contact radius
// a_b, Coulomb limit on the repulsive part), bending moment but no twisting moment. Its
// state goes Broken -> Resumed on contact and back (history cleared) on separation.
template <bool Adh, bool Fric, bool Rot>
struct BrokenBridge {
  SolidBridge bridge;
  HertzDMT normal;     // for the pull-off force
  Mindlin tangential;
  double beta;

  [[gnu::always_inline]] PairResult operator()(const PairKinematics& g, const PairHistory::View& hist, std::size_t k) const {
    PairResult r;
    if (g.d > hist.ref_distance[k]) {
      if (hist.bridge[k] == BridgeState::Resumed) hist.separate(k);
      r.touching = false;
      return r;
    }
    hist.bridge[k] = BridgeState::Resumed;
    const double R = g.R_star;
    const double kN = bridge.k_N(R);
    const double N_rep = kN * (hist.ref_distance[k] - g.d);
    r.N = N_rep;
    if constexpr (Adh) r.N -= normal.pull_off(R);
    if (beta > 0.0) r.N += damping_coefficient(beta, g.m_star, kN) * g.vn;
    if constexpr (Fric) {
      const double ab = bridge.radius(R);
      Vec3& spring = hist.tangential[k];
      rotate_history(spring, g.n, g.spin_dt);
      tangential(spring, g.vt, g.dt, ab, N_rep);
      r.T = spring;
      if (beta > 0.0) r.T -= damping_coefficient(beta, g.m_star, tangential.stiffness(ab)) * g.vt;
    }
    if constexpr (Rot) {
      Vec3& thT = hist.bending[k];
      rotate_history(thT, g.n, g.spin_dt);
      thT += (g.wrel - g.wrel.dot(g.n) * g.n) * g.dt;
      r.M = -bridge.k_bend(R) * thT;
    }
    return r;
  }
};

}  // namespace powdem::dem
