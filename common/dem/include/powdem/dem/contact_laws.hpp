#pragma once
// Contact laws of docs/MODEL.md as small value types, each with one pure function:
// geometry and its own history in, an explicit result out (no shared scratch area).
// Compression positive for normal forces; SI units; equation numbers are the paper's
// (Balakrishnan et al., Acta Mater. 58 (2010) 802).
#include <cmath>
#include <cstdint>
#include "powdem/dem/types.hpp"

namespace powdem::dem {

// Result of a normal law: total force N, its repulsive part N_rep (what the Coulomb limit
// of Eq. 3 uses), the contact radius a (for Mindlin) and the incremental stiffness dN/dh.
struct NormalResult {
  double N = 0.0;
  double N_rep = 0.0;
  double a = 0.0;
  double k = 0.0;
};

// Hertz + DMT, Eq. (1)-(2): a^2 = R* h, N_rep = (4/3) E* a^3 / R* = (4/3) E* sqrt(R*) h^1.5,
// N_DMT = -2 pi w R*. E* is the contact modulus: E/(2(1-nu^2)) between two identical
// spheres, E/(1-nu^2) against a rigid platen. Adhesion acts while h >= 0; without it
// (Adhesion = false, a compile-time switch of the kernel) the pull-off is not computed.
struct HertzDMT {
  double E_star = 0.0;  // contact modulus, Pa
  double w = 0.0;       // work of adhesion 2 gamma, J/m^2
  // The law's factors, folded once (the same products the equations write, in the same
  // order, so the results are bit for bit those of the unfolded expressions):
  double c_rep = 0.0;   // (4/3) E*: N_rep = c_rep a h
  double c_k = 0.0;     // 2 E*: dN_rep/dh = c_k a
  double c_pull = 0.0;  // 2 pi w: |N_DMT| = c_pull R*

  HertzDMT() = default;
  HertzDMT(double E_star_, double w_)
      : E_star(E_star_), w(w_), c_rep((4.0 / 3.0) * E_star_), c_k(2.0 * E_star_), c_pull(2.0 * pi * w_) {}

  template <bool Adhesion>
  [[gnu::always_inline]] NormalResult force(double h, double R_star) const {
    NormalResult out;
    const double a = std::sqrt(R_star * h);
    out.a = a;
    out.N_rep = c_rep * a * h;  // = (4/3) E* sqrt(R*) h^1.5
    out.k = stiffness(a);
    out.N = out.N_rep;
    if constexpr (Adhesion) out.N -= pull_off(R_star);
    return out;
  }
  double stiffness(double a) const { return c_k * a; }  // dN_rep/dh = 2 E* a
  double pull_off(double R_star) const { return c_pull * R_star; }  // |N_DMT| = 2 pi w R*
  // Elastic (Hertz) energy stored at overlap h: integral of N_rep dh.
  double energy(double h, double R_star) const {
    return (8.0 / 15.0) * E_star * std::sqrt(R_star) * h * h * std::sqrt(h);
  }
};

// Rotate a history vector lying in the old tangent plane into the plane normal to n,
// keeping its length, then turn it with the pair's mean spin about n over dt. This keeps
// the tangential spring objective: a rigidly rotating pair develops no spurious force.
[[gnu::always_inline]] inline void rotate_history(Vec3& s, const Vec3& n, double spin_dt) {
  const double len2 = s.squaredNorm();
  if (len2 == 0.0) return;
  Vec3 t = s - s.dot(n) * n;       // into the new tangent plane ...
  t += spin_dt * n.cross(t);       // ... turned with the pair's spin about n
  const double l2 = t.squaredNorm();
  s = l2 > 0.0 ? Vec3(t * std::sqrt(len2 / l2)) : Vec3::Zero();  // same length
}

// Hertz-Mindlin tangential law in sticking, Eq. (3): incremental stiffness k_t = 8 G* a,
// G* = E/(4(2-nu)(1+nu)) for two identical spheres (E/(2(2-nu)(1+nu)) against a rigid
// platen). History: the elastic tangential force on the first body, already rotated into
// the current tangent plane. Coulomb limit |T| <= mu N_rep on the repulsive part only, so
// a contact at equilibrium (N = 0) still carries friction (the "shifted Coulomb cone").
struct Mindlin {
  double G_star = 0.0;
  double mu = 0.0;
  double c_kt = 0.0;  // 8 G*: k_t = c_kt a (folded once, as HertzDMT's factors)

  Mindlin() = default;
  Mindlin(double G_star_, double mu_) : G_star(G_star_), mu(mu_), c_kt(8.0 * G_star_) {}

  // v_t: tangential relative velocity of body 1's contact point w.r.t. body 2's.
  // Returns true if the contact slides.
  [[gnu::always_inline]] bool operator()(Vec3& T, const Vec3& v_t, double dt, double a, double N_rep) const {
    T -= c_kt * a * dt * v_t;
    const double limit = mu * (N_rep > 0.0 ? N_rep : 0.0);
    const double T2 = T.squaredNorm();
    if (T2 > limit * limit) {
      T *= (T2 > 0.0 ? limit / std::sqrt(T2) : 0.0);
      return true;
    }
    return false;
  }
  double stiffness(double a) const { return c_kt * a; }
};

// The state machine of a pair's solid bridge (MODEL.md, Eq. 4-8): no bridge, intact,
// broken (apart), broken and back in contact (resumed). Not the job's bond state
// (scene::BondState: agglomerate or aggregate).
enum class BridgeState : std::uint8_t { None = 0, Intact = 1, Broken = 2, Resumed = 3 };
enum class BreakMode : std::uint8_t { None = 0, Tensile = 1, Shear = 2 };

// Solid bridge of Jefferson et al. (2002), Eq. (4)-(6), radius a_b = 2 R* a*. The PDF lost
// the exponents of Eq. (6); the moments carry a*^3, as dimensional analysis and the beam
// stresses of Eq. (7) require.
struct SolidBridge {
  double E, nu, f_N, f_T, a_star, sigma_b;
  // Material factors of Eq. 4-7, computed once (the kernel multiplies by R* powers only).
  double cN, cT, c_twist, c_bend, inv_area, inv_bend, inv_twist;

  SolidBridge(double E_, double nu_, double fN, double fT, double a, double sb)
      : E(E_), nu(nu_), f_N(fN), f_T(fT), a_star(a), sigma_b(sb) {
    const double a3 = a * a * a;
    cN = 2.0 * E / (1.0 - nu * nu) * f_N * a;
    cT = 4.0 * E / ((2.0 - nu) * (1.0 + nu)) * f_T * a;
    c_twist = 8.0 * E / ((2.0 - nu) * (1.0 + nu)) * f_T * a3;
    c_bend = 2.0 * E / (1.0 - nu * nu) * f_N * a3;
    inv_area = 1.0 / (4.0 * pi * a * a);   // 1 / (pi a_b^2) times R*^2
    inv_bend = 1.0 / (2.0 * pi * a3);      // bending section modulus, times R*^3
    inv_twist = 1.0 / (4.0 * pi * a3);     // torsion, times R*^3
  }

  double k_N(double R) const { return cN * R; }                  // Eq. 4: 2 E R*/(1-nu^2) f_N a*
  double k_T(double R) const { return cT * R; }                  // Eq. 5: 4 E R*/((2-nu)(1+nu)) f_T a*
  double k_twist(double R) const { return c_twist * R * R * R; }  // Eq. 6, M_N: 8 E R*^3/((2-nu)(1+nu)) f_T a*^3
  double k_bend(double R) const { return c_bend * R * R * R; }    // Eq. 6, M_T: 2 E R*^3/(1-nu^2) f_N a*^3
  double radius(double R) const { return 2.0 * R * a_star; }

  // Beam-theory peak stresses at the bridge periphery, Eq. (7), tension positive:
  //   sigma_N = -N_b / (4 pi a*^2 R*^2) + |M_T| / (2 pi a*^3 R*^3)
  //   sigma_T = |T_b| / (4 pi a*^2 R*^2) + |M_N| / (4 pi a*^3 R*^3)
  // Tensile mode is checked first (a bridge failing both ways is recorded as tensile).
  // Compared on squared magnitudes (T2 = |T_b|^2, MT2 = |M_T|^2): no square root.
  // inv_R = 1 / R*.
  [[gnu::always_inline]] BreakMode check_squared(double N_b, double T2, double M_N, double MT2, double inv_R) const {
    const double iR2 = inv_R * inv_R, iR3 = iR2 * inv_R;
    // sigma_N > sigma_b  <=>  |M_T| inv_bend iR3 > sigma_b + N_b inv_area iR2
    const double rhs_N = sigma_b + N_b * inv_area * iR2;
    if (rhs_N < 0.0 || MT2 * (inv_bend * iR3) * (inv_bend * iR3) > rhs_N * rhs_N) return BreakMode::Tensile;
    const double rhs_T = sigma_b - std::abs(M_N) * inv_twist * iR3;
    if (rhs_T < 0.0 || T2 * (inv_area * iR2) * (inv_area * iR2) > rhs_T * rhs_T) return BreakMode::Shear;
    return BreakMode::None;
  }
};

// Linear viscous contact damping, c = 2 beta sqrt(m* k): acts on relative velocities only,
// so it conserves momentum, leaves rigid motions and static equilibria untouched and its
// force vanishes with the loading rate (no bias of a quasi-static strength).
inline double damping_coefficient(double beta, double m_star, double k) {
  return 2.0 * beta * std::sqrt(m_star * k);
}

}  // namespace powdem::dem
