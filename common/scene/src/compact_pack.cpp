// The packing stage of the volume element (docs/COMPACTION.md, "Packing stage"): rigid
// samples, frictionless non-adhesive Hertz contacts between samples only, the cell shrinking
// affinely (sample centres mapped with it, samples rigid) to the tap density.
//
// Why rigid samples: the paper packs "with no friction, no adhesion and no breakage". Switching
// adhesion off inside an agglomerate would let its contacts, relaxed to the DMT equilibrium
// N = 0 at an overlap h_e, push the particles apart (the agglomerate would fall apart), and the
// engine has one material per system, not per pair. Moving each sample as a rigid body keeps
// every sample exactly as prepared (no internal force, no bridge stress, no breakage by
// construction) while the samples see only repulsive frictionless contacts with each other.
// The contact law is the engine's (dem::HertzDMT without adhesion, dem::damping_coefficient).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <Eigen/Eigenvalues>
#include "powdem/dem/contact_laws.hpp"
#include "powdem/scene/compact_cell.hpp"
#include "powdem/scene/crush.hpp"  // Cancelled
#include "powdem/scene/geometry.hpp"

namespace powdem::scene {

using dem::Vec3;
using Mat3 = Eigen::Matrix3d;

namespace {

// Velocity drag of the samples while packing: time constant in sample contact times. The
// packing stage is a preparation (only its end state matters); the drag keeps the gas of
// samples from heating up under the shrinking cell.
constexpr double kDragTime = 20.0;
// Verlet skin of the inter-sample pair list, in mean diameters.
constexpr double kSkin = 0.3;

Vec3 min_image(Vec3 d, double L) {
  for (int a = 0; a < 3; ++a) d[a] -= L * std::round(d[a] / L);
  return d;
}

double wrap(double v, double L) {
  v -= L * std::floor(v / L);
  return v >= L ? 0.0 : v;
}

struct Rigid {
  std::vector<double> M;
  std::vector<Mat3> I_body_inv;
  std::vector<Vec3> V, Lm, W;   // velocity, angular momentum, angular velocity (cell frame)
  std::vector<Mat3> R;          // rotation matrices of the orientations
};

struct Pair {
  std::uint32_t a, b;
};

}  // namespace

PackStats pack_volume_element(VolumeElement& ve, const CompactSpec& spec, const PackProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t n = ve.samples(), N = ve.size();
  const CompactNumerics& cn = spec.compact.numerics;
  PackStats st;
  st.target = spec.compact.packing_density;
  if (n == 0) return st;
  const double E = spec.material.E, nu = spec.material.nu, rho = spec.material.density;
  const dem::HertzDMT hertz{E / (2.0 * (1.0 - nu * nu)), 0.0};
  const double d_mean = ve.mean_diameter;

  // Rigid bodies: mass, inertia about the centre of mass (spheres' own 2/5 m r^2 included).
  Rigid rb;
  rb.M.assign(n, 0.0);
  rb.I_body_inv.resize(n);
  rb.V.assign(n, Vec3::Zero());
  rb.Lm.assign(n, Vec3::Zero());
  rb.W.assign(n, Vec3::Zero());
  rb.R.resize(n);
  double inv_m_eff = 0.0;  // largest 1/M + R_b^2 / I_min of one sample
  for (std::size_t k = 0; k < n; ++k) {
    Mat3 I = Mat3::Zero();
    for (std::uint32_t i = ve.first[k]; i < ve.first[k + 1]; ++i) {
      const double m = rho * 4.0 / 3.0 * dem::pi * ve.r[i] * ve.r[i] * ve.r[i];
      const Vec3& q = ve.body[i];
      rb.M[k] += m;
      I += m * ((q.squaredNorm() + 0.4 * ve.r[i] * ve.r[i]) * Mat3::Identity() - q * q.transpose());
    }
    rb.I_body_inv[k] = I.inverse();
    const double I_min = Eigen::SelfAdjointEigenSolver<Mat3>(I).eigenvalues().minCoeff();
    const double Rb = ve.bounding_radius[k];
    inv_m_eff = std::max(inv_m_eff, 1.0 / rb.M[k] + Rb * Rb / I_min);
    rb.R[k] = ve.orientation[k].toRotationMatrix();
  }
  // Contact time of two samples through one Hertz contact at 0.05 R (as the engine's t_c):
  // effective mass 1 / (2 max(1/M + R_b^2/I_min)), the worst lever arm on both bodies.
  const double R_pair = 0.25 * d_mean, h_ref = 0.05 * 0.5 * d_mean;
  const double k_ref = 2.0 * hertz.E_star * std::sqrt(R_pair * h_ref);
  const double m_eff = 1.0 / (2.0 * inv_m_eff);
  const double t_cc = std::sqrt(m_eff / k_ref);
  const double dt = spec.numerics.dt_safety * t_cc;
  st.time_step = dt;
  const double drag = std::exp(-dt / (kDragTime * t_cc));
  const double ds = cn.pack_rate * dt / t_cc;  // logarithmic strain per step
  const double beta = cn.pack_damping;

  double L = ve.box.x();
  const double L_target = std::cbrt(ve.solid_volume / st.target);
  std::vector<Vec3> X = ve.centre;
  std::vector<Vec3> rq(N), x(N), x_ref;
  std::vector<double> r_ = ve.r;
  double r_max = *std::max_element(ve.r.begin(), ve.r.end());
  const double skin = kSkin * d_mean;
  double L_ref = L;
  std::vector<Pair> pairs;
  auto positions = [&] {
    for (std::size_t k = 0; k < n; ++k)
      for (std::uint32_t i = ve.first[k]; i < ve.first[k + 1]; ++i) {
        rq[i] = rb.R[k] * ve.body[i];
        x[i] = X[k] + rq[i];
      }
  };
  auto build = [&] {
    std::vector<Vec3> xw(x);
    for (auto& p : xw)
      for (int a = 0; a < 3; ++a) p[a] = wrap(p[a], L);
    pairs.clear();
    for (const auto& gp : near_pairs(xw, r_, skin, L))
      if (ve.sample[gp.a] != ve.sample[gp.b]) pairs.push_back({gp.a, gp.b});
    x_ref = x;
    L_ref = L;
    ++st.rebuilds;
  };
  // The pair list stays valid while no pair that was farther than r_a + r_b + skin can
  // touch: 2 max|non-affine displacement| + (affine contraction of r_a + r_b + skin) < skin.
  auto list_valid = [&] {
    const double s = L / L_ref;
    double u2 = 0.0;
    for (std::size_t i = 0; i < N; ++i) u2 = std::max(u2, min_image(x[i] - s * x_ref[i], L).squaredNorm());
    return 2.0 * std::sqrt(u2) + (1.0 - s) * (2.0 * r_max + skin) < skin;
  };

  std::vector<Vec3> F(n), T(n);
  Mat3 virial = Mat3::Zero();
  double worst = 0.0, elastic = 0.0;
  auto forces = [&] {
    std::fill(F.begin(), F.end(), Vec3::Zero());
    std::fill(T.begin(), T.end(), Vec3::Zero());
    virial.setZero();
    worst = elastic = 0.0;
    for (const Pair& p : pairs) {
      const Vec3 d = min_image(x[p.b] - x[p.a], L);
      const double rs = ve.r[p.a] + ve.r[p.b], d2 = d.squaredNorm();
      if (d2 >= rs * rs) continue;
      const double dist = std::sqrt(d2), h = rs - dist;
      const Vec3 nrm = d / dist;
      const std::uint32_t ka = ve.sample[p.a], kb = ve.sample[p.b];
      const double Rs = ve.r[p.a] * ve.r[p.b] / rs;
      const dem::NormalResult nr = hertz.force<false>(h, Rs);
      const Vec3 va = rb.V[ka] + rb.W[ka].cross(rq[p.a]), vb = rb.V[kb] + rb.W[kb].cross(rq[p.b]);
      const double vn = (va - vb).dot(nrm);  // > 0: approaching
      const double m_pair = rb.M[ka] * rb.M[kb] / (rb.M[ka] + rb.M[kb]);
      const double Nf = std::max(0.0, nr.N + dem::damping_coefficient(beta, m_pair, nr.k) * vn);
      const Vec3 Fa = -Nf * nrm;
      F[ka] += Fa;
      F[kb] -= Fa;
      T[ka] += rq[p.a].cross(Fa);
      T[kb] -= rq[p.b].cross(Fa);
      virial -= d * Fa.transpose();
      worst = std::max(worst, h / d_mean);
      elastic += hertz.energy(h, Rs);
    }
    st.max_overlap = std::max(st.max_overlap, worst);
  };
  auto advance = [&](double shrink) {
    for (std::size_t k = 0; k < n; ++k) {
      rb.V[k] = drag * (rb.V[k] + dt / rb.M[k] * F[k]);
      rb.Lm[k] = drag * (rb.Lm[k] + dt * T[k]);
      rb.W[k] = rb.R[k] * rb.I_body_inv[k] * rb.R[k].transpose() * rb.Lm[k];
      X[k] += dt * rb.V[k];
      const double angle = rb.W[k].norm() * dt;
      if (angle > 0.0) {
        Eigen::Quaterniond dq(Eigen::AngleAxisd(angle, rb.W[k].normalized()));
        ve.orientation[k] = (dq * ve.orientation[k]).normalized();
        rb.R[k] = ve.orientation[k].toRotationMatrix();
      }
      X[k] *= shrink;
      for (int a = 0; a < 3; ++a) X[k][a] = wrap(X[k][a], L * shrink);
    }
    L *= shrink;
    positions();
    if (!list_valid()) build();
    ++st.steps;
  };

  positions();
  build();
  // Shrink, then hold.
  const long long check_every = 200;
  // Slow packing: the cell shrinks only while the deepest inter-sample overlap is below
  // pack_overlap; otherwise it waits for the samples to make room (rearrange). Jammed: no room
  // made for pack_stall_steps steps in a row.
  auto kinetic = [&] {
    double k = 0.0;
    for (std::size_t q = 0; q < n; ++q) k += 0.5 * rb.M[q] * rb.V[q].squaredNorm() + 0.5 * rb.W[q].dot(rb.Lm[q]);
    return k;
  };
  long long stalled = 0;
  while (L > L_target * (1.0 + 1e-12)) {  // (x * (y / x) may round above y)
    forces();
    if (worst > 0.1)
      throw std::runtime_error("packing stage: inter-sample overlap of " + std::to_string(worst) +
                               " diameters at density " + std::to_string(ve.solid_volume / (L * L * L)) +
                               " (a blow-up: lower compact.numerics.pack_rate)");
    double shrink = 1.0;
    if (worst <= cn.pack_overlap) {
      shrink = std::max(std::exp(-ds), L_target / L);
      stalled = 0;
    } else if (++stalled >= cn.pack_stall_steps) {
      st.jammed = true;
      break;
    }
    advance(shrink);
    if (progress && st.steps % check_every == 0 && !progress(ve.solid_volume / (L * L * L), st.steps))
      throw Cancelled("cancelled in the packing stage");
  }
  for (int s = 0; s < cn.pack_relax_steps; ++s) {
    forces();
    advance(1.0);
    if (progress && st.steps % check_every == 0 && !progress(ve.solid_volume / (L * L * L), st.steps))
      throw Cancelled("cancelled in the packing stage");
  }
  forces();
  st.pressure = virial.trace() / 3.0 / (L * L * L);
  st.kinetic_energy = kinetic();

  // Open the inter-sample overlaps left after the relaxation (below pack_overlap): the cell
  // and the sample centres are expanded by the least factor 1 + delta that gives every such
  // pair a positive gap (a pair's separation d grows by delta D, D the separation of its two
  // sample centres, of that image). The samples keep their shapes; afterwards the compaction
  // system can bond the overlapping pairs of each sample and no pair of two. Translations of
  // single samples were tried first: where samples are wedged in a chain across the periodic
  // cell they only move the overlap along (2 d of displacement for an 8-sample cell).
  double expansion = 1.0;
  for (int it = 0; it < 100; ++it) {
    std::vector<Vec3> xw(x);
    for (auto& p : xw)
      for (int a = 0; a < 3; ++a) p[a] = wrap(p[a], L);
    double delta = 0.0;
    bool any = false;
    for (const auto& gp : near_pairs(xw, r_, 0.0, L)) {
      if (ve.sample[gp.a] == ve.sample[gp.b]) continue;
      any = true;
      const Vec3 d = min_image(x[gp.b] - x[gp.a], L);
      const double Dn = (d + rq[gp.a] - rq[gp.b]).dot(d.normalized());
      if (!(Dn > 0.0)) throw std::runtime_error("packing stage: an inter-sample overlap that expansion does not open");
      delta = std::max(delta, 1.1 * (-gp.gap) / Dn + 1e-9);
    }
    if (!any) break;
    if (it == 99) throw std::runtime_error("packing stage: inter-sample overlaps left after 100 expansions");
    for (std::size_t k = 0; k < n; ++k)
      for (int a = 0; a < 3; ++a) X[k][a] = wrap(X[k][a] * (1.0 + delta), L * (1.0 + delta));
    L *= 1.0 + delta;
    expansion *= 1.0 + delta;
    positions();
  }
  st.opening = expansion - 1.0;

  ve.centre = X;
  ve.box = Vec3::Constant(L);
  ve.place();
  st.density = ve.density();
  st.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return st;
}

}  // namespace powdem::scene
