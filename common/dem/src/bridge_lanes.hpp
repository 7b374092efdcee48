#pragma once
// The intact solid bridge (IntactBridge of pair_evaluators.hpp, Eq. 4-7) on four bridges
// at once, one per lane of GCC's generic vectors (issue 12: the scalar bridge cost ~580
// instructions per bridge, 2.3x a contact of the vectorised contact loop).
//
// Each lane does the IEEE operations of the scalar path (PairKernel::kinematics,
// IntactBridge, rotate_history, SolidBridge::check_squared, PairKernel's force and
// torques) in the same order, so the results are bitwise those of the scalar code:
// Eigen's 3-vector sums (dot, squaredNorm) add a0 b0 + (a1 b1 + a2 b2) (EIGEN_DONT_VECTORIZE,
// its unrolled reduction halves the range), its cross product is (a1 b2 - a2 b1, a2 b0 -
// a0 b2, a0 b1 - a1 b0), and its branches are lane selects here. No fused multiply-add
// (-ffp-contract=off). The lanes run in the AVX2 code; the baseline code keeps the scalar
// bridge loop, and both give the same bits (test Determinism.SameBitsWithEveryInstructionSet).
#include <cmath>
#include <cstdint>
#include <limits>
#include "powdem/dem/contact_laws.hpp"

// (Everything here is inlined: no vector crosses a function boundary, so the ABI of passing
// a 32-byte vector without AVX, which GCC warns of, never applies. GCC gives the warning
// at the end of the including file, so it is off for the rest of it: forces.cpp only.)
#pragma GCC diagnostic ignored "-Wpsabi"

namespace powdem::dem::lanes {

constexpr int kLanes = 4;
using V = double __attribute__((vector_size(8 * kLanes)));
using M = std::int64_t __attribute__((vector_size(8 * kLanes)));  // a comparison: -1 true, 0 false

struct V3 {
  V x, y, z;
};

[[gnu::always_inline]] inline V splat(double s) { return V{} + s; }
[[gnu::always_inline]] inline V select(M m, V a, V b) { return m ? a : b; }
// Eigen's order (see above).
[[gnu::always_inline]] inline V dot(const V3& a, const V3& b) { return a.x * b.x + (a.y * b.y + a.z * b.z); }
[[gnu::always_inline]] inline V squared_norm(const V3& a) { return a.x * a.x + (a.y * a.y + a.z * a.z); }
[[gnu::always_inline]] inline V3 cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
[[gnu::always_inline]] inline V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
[[gnu::always_inline]] inline V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
[[gnu::always_inline]] inline V3 operator*(V s, const V3& a) { return {s * a.x, s * a.y, s * a.z}; }
[[gnu::always_inline]] inline V3 operator*(const V3& a, V s) { return {a.x * s, a.y * s, a.z * s}; }
[[gnu::always_inline]] inline V3 select(M m, const V3& a, const V3& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}
[[gnu::always_inline]] inline V vsqrt(V a) {  // (vectorised by the compiler: sqrtpd / vsqrtpd)
  V r;
  for (int l = 0; l < kLanes; ++l) r[l] = std::sqrt(a[l]);
  return r;
}
[[gnu::always_inline]] inline V vabs(V a) {  // clears the sign bit, as std::abs
  return V(M(a) & (M{} + std::numeric_limits<std::int64_t>::max()));
}

// rotate_history (contact_laws.hpp), lane by lane.
[[gnu::always_inline]] inline void rotate_history(V3& s, const V3& n, V spin_dt) {
  const V len2 = squared_norm(s);
  V3 t = s - dot(s, n) * n;
  t = t + spin_dt * cross(n, t);
  const V l2 = squared_norm(t);
  const V3 r = select(l2 > 0.0, t * vsqrt(len2 / l2), V3{V{}, V{}, V{}});
  s = select(len2 == 0.0, s, r);
}

// What the lanes of one group bring in and take out.
struct BridgeIn {
  V3 dx;          // x_j - x_i
  V d2;           // |dx|^2
  V ri, rj;
  V3 vi, vj, wi, wj;
  V R_star, inv_R, c_n;  // R*, 1 / R*, the bridge damping coefficient
  V ref_distance;
};
struct BridgeOut {
  V3 F, Ti, Tj;   // force on i, torques on i and j
  V ratio;        // the guard: compression from the reference distance / min(r_i, r_j)
  M tensile, shear;  // the break check of Eq. 7 (tensile first)
};

// The intact bridge of IntactBridge<Rot> and PairKernel<..., Bond = true, Rot, ...>.
// Affine: a periodic cell's affine velocity field is on (PairKernel::affine), its strain
// rate in sr (diagonal).
template <bool Rot>
struct IntactBridgeLanes {
  SolidBridge bridge;
  double beta, ct_over_cn, dt;

  // uT, thT, tw: the pair's history (tangential displacement, bending and twisting
  // rotations), updated in place.
  template <bool Affine>
  [[gnu::always_inline]] BridgeOut operator()(const BridgeIn& in, V3& uT, V3& thT, V& tw, const double* sr) const {
    BridgeOut o;
    // PairKernel::kinematics
    const V d = vsqrt(in.d2);
    const V inv_d = 1.0 / d;
    const V3 n = in.dx * inv_d;
    const V h = (in.ri + in.rj) - d;
    const V arm_i = in.ri - 0.5 * h, arm_j = in.rj - 0.5 * h;
    V3 vrel = in.vi - in.vj;
    if constexpr (Affine) {
      vrel.x = vrel.x - sr[0] * in.dx.x;
      vrel.y = vrel.y - sr[1] * in.dx.y;
      vrel.z = vrel.z - sr[2] * in.dx.z;
    }
    V spin_dt{};
    V3 wrel{};
    if constexpr (Rot) {
      vrel = vrel + cross(arm_i * in.wi + arm_j * in.wj, n);
      spin_dt = (0.5 * dot(in.wi + in.wj, n)) * dt;
      wrel = in.wi - in.wj;
    }
    const V vn = dot(vrel, n);
    const V3 vt = vrel - vn * n;
    // the guard (PairKernel::operator()): std::min(ri, rj) is (rj < ri ? rj : ri)
    o.ratio = (in.ref_distance - d) / select(in.rj < in.ri, in.rj, in.ri);
    // IntactBridge
    const V R = in.R_star;
    const V kN = bridge.cN * R, kT = bridge.cT * R;
    V N = kN * (in.ref_distance - d);
    rotate_history(uT, n, spin_dt);
    uT = uT + vt * splat(dt);
    V3 T = (-kT) * uT;
    V MN{};
    V3 MT{}, Mo{};
    if constexpr (Rot) {
      const V wn = dot(wrel, n);
      tw = tw + wn * dt;
      rotate_history(thT, n, spin_dt);
      thT = thT + (wrel - wn * n) * splat(dt);
      MN = -(((bridge.c_twist * R) * R) * R) * tw;
      MT = (-(((bridge.c_bend * R) * R) * R)) * thT;
      Mo = MN * n + MT;
    }
    // SolidBridge::check_squared(N, |T|^2, M_N, |M_T|^2, 1/R*)
    const V iR2 = in.inv_R * in.inv_R, iR3 = iR2 * in.inv_R;
    const V rhs_N = bridge.sigma_b + (N * bridge.inv_area) * iR2;
    const V bend = bridge.inv_bend * iR3;
    o.tensile = (rhs_N < 0.0) | ((squared_norm(MT) * bend) * bend > rhs_N * rhs_N);
    const V rhs_T = bridge.sigma_b - (vabs(MN) * bridge.inv_twist) * iR3;
    const V area = bridge.inv_area * iR2;
    o.shear = ~o.tensile & ((rhs_T < 0.0) | ((squared_norm(T) * area) * area > rhs_T * rhs_T));
    const M broke = o.tensile | o.shear;
    if (beta > 0.0) {
      N = N + in.c_n * vn;
      T = T - (in.c_n * ct_over_cn) * vt;
    }
    const V3 zero{V{}, V{}, V{}};
    N = select(broke, V{}, N);
    T = select(broke, zero, T);
    // PairKernel::operator(): F_i = -N n + T, torques arm x (n x T) -/+ M
    o.F = (-N) * n + T;
    if constexpr (Rot) {
      Mo = select(broke, zero, Mo);
      const V3 nxT = cross(n, T);
      o.Ti = arm_i * nxT + Mo;
      o.Tj = arm_j * nxT - Mo;
    }
    return o;
  }
};

}  // namespace powdem::dem::lanes
