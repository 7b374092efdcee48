// Closed-die compaction stage (docs/COMPACTION.md, "Compaction stage").
#include "powdem/scene/compact.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include "powdem/analysis/rumpf.hpp"
#include "powdem/scene/crush.hpp"  // Cancelled
#include "powdem/scene/crush_summary.hpp"
#include "powdem/scene/loading.hpp"
#include "scene_bytes.hpp"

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

namespace {

constexpr char kCompactMagic[9] = "PDMCMPCT";
constexpr std::uint32_t kCompactVersion = 1;
static_assert(sizeof(CompactPoint) == 96, "CompactPoint is saved as bytes in checkpoints: no padding");

// What the compaction loop carries from step to step besides the System (all of it goes
// into a checkpoint, with the volume element and the packing record).
struct CompactLoop {
  double Lz = 0.0, density = 0.0, next_point = 0.0;
  std::uint64_t next_snapshot = 0;
  std::vector<CompactPoint> curve;
  double wall_before = 0.0, compact_before = 0.0;  // seconds spent before the checkpoint
};

std::vector<std::uint8_t> save_compact(const VolumeElement& ve, const PackStats& pack, const CompactLoop& L,
                                       const std::vector<CompactPoint>& curve, const CurveRecorder& recorder,
                                       const dem::System& sys, double wall, double compact_seconds) {
  dem::ByteWriter w;
  w.header(kCompactMagic, kCompactVersion);
  detail::save_volume_element(w, ve);
  detail::save_pack_stats(w, pack);
  w.put(L.Lz);
  w.put(L.density);
  w.put(L.next_point);
  w.put(L.next_snapshot);
  w.put_vector(curve);
  recorder.save(w);
  w.put(wall);
  w.put(compact_seconds);
  w.put_bytes(sys.save_state());
  return w.finish();
}

// The compaction stage; `resume`: a checkpoint's reader positioned after the volume element
// and the packing record, or null. wall_before: seconds the replica spent before the stage.
CompactResult run_compaction(const CompactSpec& spec, const VolumeElement& ve, const PackStats& pack,
                             const CompactObserver& observer, dem::ByteReader* resume, double wall_before) {
  const auto t0 = Clock::now();
  const Numerics& num = spec.numerics;
  const CompactNumerics& cn = spec.compact.numerics;
  const bool aggregate = spec.bond_state == BondState::Aggregate;
  const double d_mean = ve.mean_diameter;
  CompactResult out;
  out.packing = pack;
  out.pack_seconds = pack.seconds;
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
  // contact time (loading.hpp, as the crushing scene).
  const double rho_s = spec.material.density * num.mass_scaling;
  const double rate =
      base_strain_rate({cn.loading_rate, cn.inertial_number, out.contact_time, d_mean, rho_s, out.rumpf});
  out.strain_rate = rate;
  out.loading_rate_used = rate * out.contact_time;
  const double shrink = std::exp(-rate * out.time_step);
  if (!(shrink < 1.0) || !(shrink > 0.0))
    throw std::invalid_argument("compaction: loading rate " + std::to_string(rate) + " 1/s gives no strain per step");
  // set_box maps the positions each step (the cell's affine motion); the particle velocities
  // are relative to that field, so the engine adds its gradient to every pair's relative
  // velocity (System::set_strain_rate): a sample carried by the cell sees no spurious
  // tangential increment, damping or bridge shear (docs/COMPACTION.md).
  sys.set_strain_rate(dem::Vec3(0.0, 0.0, -rate));

  const double Lx = ve.box.x(), Ly = ve.box.y(), Lz0 = ve.box.z(), A = Lx * Ly;
  const int npts = std::max(1, num.curve_points);
  const double d_rho = (rho_f - rho0) / npts;
  std::vector<double> snaps = spec.compact.snapshot_densities;
  std::sort(snaps.begin(), snaps.end());
  CompactLoop L;
  L.Lz = Lz0;
  L.density = rho0;
  L.next_point = rho0 + d_rho;
  while (L.next_snapshot < snaps.size() && snaps[L.next_snapshot] < rho0) ++L.next_snapshot;
  L.wall_before = wall_before;

  // The curve recorder (curve_recorder.hpp) averages the channels over each interval:
  // channel 0 the axial virial stress, 1 the lateral one, 2.. the axial force below each
  // imbalance plane; sampled every stress_every steps, the overlap watched every step.
  const int planes = std::max(2, cn.imbalance_planes);
  const int every = std::max(1, cn.stress_every);
  CurveRecorder recorder(2 + std::size_t(planes));
  if (resume) {
    dem::ByteReader& r = *resume;
    r.get(L.Lz);
    r.get(L.density);
    r.get(L.next_point);
    r.get(L.next_snapshot);
    r.get_vector(out.curve);
    recorder.restore(r);
    r.get(L.wall_before);
    r.get(L.compact_before);
    sys.restore_state(r.get_bytes());
    r.expect_end();
  }
  double& Lz = L.Lz;
  double& density = L.density;
  double& next_point = L.next_point;
  auto& next_snapshot = L.next_snapshot;
  std::vector<double> G, channels(2 + std::size_t(planes));
  auto sample_stress = [&] {
    const Eigen::Matrix3d s = sys.virial_stress(A * Lz);
    channels[0] = s(2, 2);
    channels[1] = 0.5 * (s(0, 0) + s(1, 1));
    axial_force_profile(sys.particles().x, sys.particles().f, Lz, planes, G);
    std::copy(G.begin(), G.end(), channels.begin() + 2);
    recorder.add(channels);
  };
  auto record = [&](double rho) {
    if (recorder.samples() == 0) sample_stress();
    const CurveRecorder::Point p = recorder.close(sys, 1.0 - Lz / Lz0);
    CompactPoint pt;
    static_cast<CurveState&>(pt) = p.state;
    pt.relative_density = rho;
    pt.stress_axial = p.mean[0];
    pt.stress_lateral = p.mean[1];
    const auto [gmin, gmax] = std::minmax_element(p.mean.begin() + 2, p.mean.end());
    const double spread = (*gmax - *gmin) / A;  // max - min of the plane stresses
    pt.force_imbalance = pt.stress_axial > 0.0 ? spread / (2.0 * pt.stress_axial) : 0.0;
    std::size_t between = 0;
    for (const auto& pv : sys.interacting_pairs())
      if (pv.touching && ve.sample[pv.a] != ve.sample[pv.b]) ++between;
    pt.coordination_between = ve.size() ? 2.0 * double(between) / double(ve.size()) : 0.0;
    // The voxel count is ~800 per particle at density 0.33: per point about the cost of a
    // few steps of the cell, negligible against the hundreds of steps between points.
    pt.heterogeneity = local_density(sys.particles().x, ve.r, Vec3(Lx, Ly, Lz), cn.subcells, cn.voxel * d_mean).cv;
    out.curve.push_back(pt);
  };

  const auto t_compact = Clock::now();
  const long long check_every = 100;
  const bool checkpoints = observer.want_checkpoint && observer.checkpoint;
  auto write_checkpoint = [&] {
    observer.checkpoint(save_compact(ve, pack, L, out.curve, recorder, sys, L.wall_before + seconds_since(t0),
                                     L.compact_before + seconds_since(t_compact)),
                        {CompactStage::Compact, density, rho_f, rho0, sys.step_count()});
  };
  // The packed volume element is what is long to redo (docs/COMPACTION.md, "Checkpoints").
  if (checkpoints && !resume) write_checkpoint();
  try {
  // The steps in one System::run_while (one parallel region for all of them): the cell
  // shrinks before each step, the curve and the rest after it.
  const auto before_step = [&] {
    Lz *= shrink;
    sys.set_box(Vec3::Zero(), Vec3(Lx, Ly, Lz));
  };
  const auto after_step = [&]() -> bool {
    recorder.watch(sys);
    if (sys.step_count() % every == 0) sample_stress();
    density = rho0 * Lz0 / Lz;
    if (sys.step_count() % check_every == 0 && observer.progress &&
        !observer.progress({CompactStage::Compact, density, rho_f, rho0, sys.step_count()}))
      throw Cancelled("replica cancelled at relative density " + std::to_string(density));
    while (next_snapshot < snaps.size() && density >= snaps[next_snapshot]) {
      if (observer.snapshot) observer.snapshot(snaps[next_snapshot], sys, ve);
      ++next_snapshot;
    }
    if (density >= next_point || density >= rho_f) {
      record(density);
      next_point += d_rho;
      if (density >= rho_f) return false;
      if (spec.compact.final_pressure > 0.0 && out.curve.back().stress_axial >= spec.compact.final_pressure) {
        out.reached_pressure = true;
        return false;
      }
    }
    if (checkpoints && observer.want_checkpoint()) write_checkpoint();
    before_step();
    return true;
  };
  before_step();
  sys.run_while(after_step);
  } catch (const dem::NumericalError& e) {
    // A guard after some curve ends the compaction there with its curve (the densities
    // reached were reached quasi-statically; docs/COMPACTION.md, "Numerical guards"); a
    // blow-up to a non-finite state, or a guard before kMinCurveForGuardStop points, fails it.
    const dem::GuardKind kind = dem::guard_kind(e);
    if (kind == dem::GuardKind::NonFinite || out.curve.size() < kMinCurveForGuardStop) throw;
    const long long step = dem::guard_step(e);
    out.stopped_by = StoppedBy{dem::guard_name(kind), e.what(), step >= 0 ? step : sys.step_count(), 1.0 - Lz / Lz0};
    density = rho0 * Lz0 / Lz;
    out.stopped_density = density;
  }
  out.steps = sys.step_count();
  out.max_overlap = recorder.max_overlap();
  out.rebuilds = sys.rebuild_count();
  out.compact_seconds = L.compact_before + seconds_since(t_compact);
  // With a guard stop: the state of the last curve point (its stresses are the final ones).
  out.final_density = out.stopped_by ? out.curve.back().relative_density : density;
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

  // Quasi-static summary (crush_summary.hpp) over the loaded part of the curve: from the
  // first point whose axial stress is at least 0.1 of the maximum, the points at or above
  // that floor (where the compact carries almost nothing the ratios say nothing). The
  // criterion is the mean energy ratio (docs/COMPACTION.md, "Quasi-static check").
  double s_max = 0.0;
  std::vector<double> strain, stress, imbalance, energy_ratio;
  for (const auto& p : out.curve) {
    s_max = std::max(s_max, p.stress_axial);
    out.breaks_tensile += p.breaks_tensile;
    out.breaks_shear += p.breaks_shear;
    strain.push_back(p.strain);
    stress.push_back(p.stress_axial);
    imbalance.push_back(p.force_imbalance);
    energy_ratio.push_back(p.energy_ratio);
  }
  if (s_max > 0.0) {
    analysis::LoadingBranchInput lb;
    lb.strain = strain;
    lb.stress = stress;
    lb.force_imbalance = imbalance;
    lb.energy_ratio = energy_ratio;
    lb.stress_floor = 0.1 * s_max;
    const auto first = std::find_if(out.curve.begin(), out.curve.end(),
                                    [&](const CompactPoint& p) { return p.stress_axial >= lb.stress_floor; });
    lb.strain_from = first->strain;
    lb.strain_to = out.curve.back().strain;
    const QuasiStaticEvidence q = quasi_static_evidence(lb);
    out.mean_force_imbalance = q.mean_force_imbalance;
    out.max_force_imbalance = q.max_force_imbalance;
    out.mean_energy_ratio = q.mean_energy_ratio;
    out.max_energy_ratio = q.max_energy_ratio;
  }
  out.quasi_static = out.mean_energy_ratio <= cn.energy_ratio_max;
  if (out.final_stress_axial > 0.0) out.inertial_number = rate * inertial_time(d_mean, rho_s, out.final_stress_axial);
  if (observer.snapshot) observer.snapshot(density, sys, ve);
  out.wall_seconds = L.wall_before + seconds_since(t0);
  out.particle_steps_per_second =
      out.compact_seconds > 0.0 ? double(out.particles) * double(out.steps) / out.compact_seconds : 0.0;
  return out;
}

}  // namespace

CompactResult compact_volume_element(const CompactSpec& spec, const VolumeElement& ve, const CompactObserver& observer) {
  return run_compaction(spec, ve, PackStats{}, observer, nullptr, 0.0);
}

CompactResult compact(const CompactSpec& spec, const Packing& packing, const CompactObserver& observer) {
  const auto t0 = Clock::now();
  if (observer.progress && !observer.progress({CompactStage::Prepare, 0.0, spec.compact.packing_density, 0.0, 0}))
    throw Cancelled("replica cancelled before the preparation");
  VolumeElement ve = make_volume_element(spec, packing);
  PackProgress pp;
  if (observer.progress)
    pp = [&](double density, long long steps) {
      return observer.progress({CompactStage::Pack, density, spec.compact.packing_density, spec.compact.numerics.initial_density, steps});
    };
  const PackStats pack = pack_volume_element(ve, spec, pp);
  return run_compaction(spec, ve, pack, observer, nullptr, seconds_since(t0));
}

CompactResult compact_resume(const CompactSpec& spec, std::span<const std::uint8_t> checkpoint,
                             const CompactObserver& observer) {
  dem::ByteReader r(checkpoint, "compaction checkpoint");
  r.header(kCompactMagic, kCompactVersion);
  VolumeElement ve;
  PackStats pack;
  detail::restore_volume_element(r, ve);
  detail::restore_pack_stats(r, pack);
  if (ve.samples() != std::size_t(spec.compact.samples))
    r.fail("holds " + std::to_string(ve.samples()) + " samples, the spec asks for " +
           std::to_string(spec.compact.samples));
  return run_compaction(spec, ve, pack, observer, &r, 0.0);
}

}  // namespace powdem::scene
