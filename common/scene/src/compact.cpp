// Closed-die compaction stage (docs/COMPACTION.md, "Compaction stage").
#include "powdem/scene/compact.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include "powdem/analysis/rumpf.hpp"
#include "powdem/scene/crush.hpp"  // Cancelled

namespace powdem::scene {

using dem::Vec3;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// Reference densities of the result (the paper's compaction range).
constexpr double kReferenceDensities[] = {0.5, 0.55, 0.6};

}  // namespace

dem::System make_compact_system(const CompactSpec& spec, const VolumeElement& ve, CompactSetup& setup) {
  const Numerics& num = spec.numerics;
  const bool aggregate = spec.bond_state == BondState::Aggregate;
  const dem::Physics ph{spec.material.gamma > 0.0, spec.material.mu > 0.0, aggregate, num.rotations || aggregate};
  auto parts = dem::Particles::spheres(ve.x, ve.r, spec.material.density, num.mass_scaling);
  dem::Domain dom;
  dom.lo = Vec3::Zero();
  dom.hi = ve.box;
  dom.periodic = {true, true, true};
  dem::Guards guards;
  guards.max_overlap = num.max_overlap;
  dem::System sys(std::move(parts), dom, engine_material(spec.material, num.damping), ph,
                  num.skin * ve.mean_diameter, guards);
  // After the packing stage every pair of two different samples has a positive gap, so a
  // bridge on every overlapping pair is a bridge inside a sample: exactly the pairs each
  // sample would get alone (the crushing scene's rule), none between samples.
  if (aggregate) setup.bonds = sys.bond_touching_pairs(0.0);
  setup.contact_time = sys.contact_time(dem::PlatenContact::Excluded);  // a periodic cell, no platens
  setup.time_step = num.dt_safety * setup.contact_time;
  sys.set_time_step(setup.time_step);
  return sys;
}

CompactResult compact_volume_element(const CompactSpec& spec, const VolumeElement& ve, const CompactObserver& observer) {
  const auto t0 = Clock::now();
  const Numerics& num = spec.numerics;
  const CompactNumerics& cn = spec.compact.numerics;
  const bool aggregate = spec.bond_state == BondState::Aggregate;
  const double d_mean = ve.mean_diameter;
  CompactResult out;
  out.samples = ve.samples();
  out.particles = ve.size();
  out.internal_density = ve.internal_density;
  out.coordination = ve.coordination;
  out.mean_a_star = ve.mean_a_star;
  out.initial_density = ve.density();
  out.prep_seconds = ve.prep_seconds;
  const double rho0 = out.initial_density, rho_f = spec.compact.final_density;
  if (!(rho_f > rho0))
    throw std::invalid_argument("compact.final_density " + std::to_string(rho_f) +
                                " is not above the packed density " + std::to_string(rho0));
  if (aggregate) {
    out.rumpf = analysis::rumpf_aggregate_strength(ve.internal_density, ve.coordination, spec.material.sigma_b,
                                                   spec.material.bond_radius, d_mean);
  } else if (spec.material.gamma > 0.0) {
    out.rumpf = analysis::rumpf_agglomerate_strength(ve.internal_density, ve.coordination, spec.material.gamma, d_mean);
  }
  out.heterogeneity_start = local_density(ve.x, ve.r, ve.box, cn.subcells, cn.voxel * d_mean);

  CompactSetup setup;
  dem::System sys = make_compact_system(spec, ve, setup);
  out.bonds = setup.bonds;
  out.contact_time = setup.contact_time;
  out.time_step = setup.time_step;

  // Loading: constant logarithmic strain rate along z, x and y fixed. By inertial number
  // against the samples' Rumpf strength (the stress scale at which they break up), else per
  // contact time.
  const double rho_s = spec.material.density * num.mass_scaling;
  double rate = cn.loading_rate / out.contact_time;
  if (cn.inertial_number > 0.0 && out.rumpf > 0.0) rate = cn.inertial_number / (d_mean * std::sqrt(rho_s / out.rumpf));
  out.strain_rate = rate;
  out.loading_rate_used = rate * out.contact_time;
  const double shrink = std::exp(-rate * out.time_step);
  if (!(shrink < 1.0) || !(shrink > 0.0))
    throw std::invalid_argument("compaction: loading rate " + std::to_string(rate) + " 1/s gives no strain per step");
  // set_box maps the positions; the contact histories advance with the particle velocities
  // only and so miss the affine relative displacement of every pair. Once the engine can add
  // the cell's velocity gradient to the pair kinematics (docs/COMPACTION.md, "Known
  // limitation"), it is set here: sys.set_strain_rate(Vec3(0, 0, -rate)).

  const double Lx = ve.box.x(), Ly = ve.box.y(), Lz0 = ve.box.z(), A = Lx * Ly;
  double Lz = Lz0;
  const int npts = std::max(1, num.curve_points);
  const double d_rho = (rho_f - rho0) / npts;
  double next_point = rho0 + d_rho;
  std::vector<double> snaps = spec.compact.snapshot_densities;
  std::sort(snaps.begin(), snaps.end());
  std::size_t next_snapshot = 0;
  while (next_snapshot < snaps.size() && snaps[next_snapshot] < rho0) ++next_snapshot;

  // Interval accumulators: virial stress samples, axial force profiles, largest overlap.
  const int planes = std::max(2, cn.imbalance_planes);
  const int every = std::max(1, cn.stress_every);
  double sum_zz = 0.0, sum_lat = 0.0, interval_overlap = 0.0;
  int samples = 0;
  std::vector<double> G, G_sum(std::size_t(planes), 0.0);
  std::size_t breaks_seen = 0;
  auto sample_stress = [&] {
    const Eigen::Matrix3d s = sys.virial_stress(A * Lz);
    sum_zz += s(2, 2);
    sum_lat += 0.5 * (s(0, 0) + s(1, 1));
    axial_force_profile(sys.particles().x, sys.particles().f, Lz, planes, G);
    for (int m = 0; m < planes; ++m) G_sum[std::size_t(m)] += G[std::size_t(m)];
    ++samples;
  };
  auto record = [&](double density) {
    if (samples == 0) sample_stress();
    CompactPoint pt;
    pt.relative_density = density;
    pt.strain = 1.0 - Lz / Lz0;
    pt.stress_axial = sum_zz / samples;
    pt.stress_lateral = sum_lat / samples;
    const auto [gmin, gmax] = std::minmax_element(G_sum.begin(), G_sum.end());
    const double spread = (*gmax - *gmin) / samples / A;  // max - min of the plane stresses
    pt.force_imbalance = pt.stress_axial > 0.0 ? spread / (2.0 * pt.stress_axial) : 0.0;
    pt.max_overlap = interval_overlap;
    out.max_overlap = std::max(out.max_overlap, interval_overlap);
    sum_zz = sum_lat = interval_overlap = 0.0;
    std::fill(G_sum.begin(), G_sum.end(), 0.0);
    samples = 0;
    const auto& log = sys.break_log();
    for (; breaks_seen < log.size(); ++breaks_seen)
      (log[breaks_seen].mode == dem::BreakMode::Tensile ? pt.breaks_tensile : pt.breaks_shear)++;
    const auto z = sys.coordination();
    double zs = 0.0;
    for (int v : z) zs += v;
    pt.coordination = z.empty() ? 0.0 : zs / double(z.size());
    std::size_t between = 0;
    for (const auto& pv : sys.interacting_pairs())
      if (pv.touching && ve.sample[pv.a] != ve.sample[pv.b]) ++between;
    pt.coordination_between = z.empty() ? 0.0 : 2.0 * double(between) / double(z.size());
    const auto e = sys.energies();
    pt.energy_ratio = e.elastic > 0.0 ? e.kinetic / e.elastic : 0.0;
    pt.step = sys.step_count();
    out.curve.push_back(pt);
  };

  const auto t_compact = Clock::now();
  double density = rho0;
  const long long check_every = 100;
  while (true) {
    Lz *= shrink;
    sys.set_box(Vec3::Zero(), Vec3(Lx, Ly, Lz));
    sys.step();
    interval_overlap = std::max(interval_overlap, sys.max_overlap_ratio());
    if (sys.step_count() % every == 0) sample_stress();
    density = rho0 * Lz0 / Lz;
    if (sys.step_count() % check_every == 0 && observer.progress &&
        !observer.progress({CompactStage::Compact, density, rho_f, sys.step_count()}))
      throw Cancelled("replica cancelled at relative density " + std::to_string(density));
    while (next_snapshot < snaps.size() && density >= snaps[next_snapshot]) {
      if (observer.snapshot) observer.snapshot(snaps[next_snapshot], sys, ve);
      ++next_snapshot;
    }
    if (density >= next_point || density >= rho_f) {
      record(density);
      next_point += d_rho;
      if (density >= rho_f) break;
      if (spec.compact.final_pressure > 0.0 && out.curve.back().stress_axial >= spec.compact.final_pressure) {
        out.reached_pressure = true;
        break;
      }
    }
  }
  out.steps = sys.step_count();
  out.rebuilds = sys.rebuild_count();
  out.compact_seconds = seconds_since(t_compact);
  out.final_density = density;
  out.final_stress_axial = out.curve.back().stress_axial;
  out.final_stress_lateral = out.curve.back().stress_lateral;
  out.lateral_ratio = out.final_stress_axial > 0.0 ? out.final_stress_lateral / out.final_stress_axial : 0.0;

  std::vector<Vec3> x_end = sys.particles().x;
  out.heterogeneity_end = local_density(x_end, ve.r, Vec3(Lx, Ly, Lz), cn.subcells, cn.voxel * d_mean);

  for (double ref : kReferenceDensities) {
    const auto& c = out.curve;
    for (std::size_t k = 0; k < c.size(); ++k) {
      if (c[k].relative_density < ref) continue;
      DensityStress ds{ref, c[k].stress_axial, c[k].stress_lateral};
      if (k > 0) {
        const double w = (ref - c[k - 1].relative_density) / (c[k].relative_density - c[k - 1].relative_density);
        ds.stress_axial = c[k - 1].stress_axial + w * (c[k].stress_axial - c[k - 1].stress_axial);
        ds.stress_lateral = c[k - 1].stress_lateral + w * (c[k].stress_lateral - c[k - 1].stress_lateral);
      }
      out.stress_at.push_back(ds);
      break;
    }
  }

  // Quasi-static summary over the loaded part of the curve (axial stress >= 0.1 of its
  // maximum): where the compact carries almost nothing the ratios say nothing.
  double s_max = 0.0;
  for (const auto& p : out.curve) {
    s_max = std::max(s_max, p.stress_axial);
    out.breaks_tensile += p.breaks_tensile;
    out.breaks_shear += p.breaks_shear;
  }
  double imb_sum = 0.0, e_sum = 0.0;
  int imb_n = 0;
  for (const auto& p : out.curve) {
    if (!(p.stress_axial >= 0.1 * s_max) || s_max <= 0.0) continue;
    imb_sum += p.force_imbalance;
    e_sum += p.energy_ratio;
    ++imb_n;
    out.max_force_imbalance = std::max(out.max_force_imbalance, p.force_imbalance);
    out.max_energy_ratio = std::max(out.max_energy_ratio, p.energy_ratio);
  }
  out.mean_force_imbalance = imb_n ? imb_sum / imb_n : 0.0;
  out.mean_energy_ratio = imb_n ? e_sum / imb_n : 0.0;
  out.quasi_static = out.mean_energy_ratio <= cn.energy_ratio_max;
  if (out.final_stress_axial > 0.0) out.inertial_number = rate * d_mean * std::sqrt(rho_s / out.final_stress_axial);
  if (observer.snapshot) observer.snapshot(density, sys, ve);
  out.wall_seconds = seconds_since(t0);
  out.particle_steps_per_second =
      out.compact_seconds > 0.0 ? double(out.particles) * double(out.steps) / out.compact_seconds : 0.0;
  return out;
}

CompactResult compact(const CompactSpec& spec, const Packing& packing, const CompactObserver& observer) {
  const auto t0 = Clock::now();
  if (observer.progress && !observer.progress({CompactStage::Prepare, 0.0, spec.compact.packing_density, 0}))
    throw Cancelled("replica cancelled before the preparation");
  VolumeElement ve = make_volume_element(spec, packing);
  PackProgress pp;
  if (observer.progress)
    pp = [&](double density, long long steps) {
      return observer.progress({CompactStage::Pack, density, spec.compact.packing_density, steps});
    };
  const PackStats pack = pack_volume_element(ve, spec, pp);
  CompactResult r = compact_volume_element(spec, ve, observer);
  r.packing = pack;
  r.pack_seconds = pack.seconds;
  r.wall_seconds = seconds_since(t0);
  return r;
}

}  // namespace powdem::scene
