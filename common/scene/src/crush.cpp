#include "powdem/scene/crush.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include "powdem/analysis/rumpf.hpp"
#include "powdem/scene/crush_summary.hpp"
#include "powdem/scene/curve_recorder.hpp"
#include "powdem/scene/loading.hpp"
#include "scene_bytes.hpp"

namespace powdem::scene {

using dem::Vec3;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

dem::System make_crush_system(const CrushSpec& spec, const Sample& s, CrushSetup& setup) {
  const Numerics& num = spec.numerics;
  const bool aggregate = spec.bond_state == BondState::Aggregate;
  const std::size_t N = s.x.size();
  setup.sample_radius = equivalent_radius(s);
  setup.sample_radius_max = sample_radius(s);
  const double d_mean = mean_diameter(s);
  // Only the physics the spec enables is compiled into the inner loop.
  const dem::Physics ph{spec.material.gamma > 0.0, spec.material.mu > 0.0, aggregate, num.rotations || aggregate};
  auto parts = dem::Particles::spheres(s.x, s.r, spec.material.density, num.mass_scaling);
  const dem::Domain dom = open_box(s);
  dem::Guards guards;
  guards.max_overlap = num.max_overlap;
  // Fragments thrown out of the +-4 R_s box after fracture are frozen where they left
  // (they can no longer touch the sample or the platens); a fast escape is a blow-up.
  guards.freeze_escaped = true;
  dem::System sys(std::move(parts), dom, engine_material(spec.material, num.damping), ph, num.skin * d_mean, guards);
  sys.set_record_pair_forces(false);  // a crush never asks for the virial stress
  double z_lo = 0.0, z_hi = 0.0;
  for (std::size_t i = 0; i < N; ++i) {
    z_lo = std::min(z_lo, s.x[i].z() - s.r[i]);
    z_hi = std::max(z_hi, s.x[i].z() + s.r[i]);
  }
  setup.sample_height = z_hi - z_lo;
  dem::Platen bottom, top;
  bottom.point = Vec3(0, 0, z_lo);
  bottom.normal = Vec3::UnitZ();
  top.point = Vec3(0, 0, z_hi);
  top.normal = -Vec3::UnitZ();
  sys.add_platen(bottom);
  sys.add_platen(top);
  if (aggregate) setup.bonds = sys.bond_touching_pairs(0.0);
  setup.contact_time = sys.contact_time(dem::PlatenContact::Included);
  setup.time_step = num.dt_safety * setup.contact_time;
  sys.set_time_step(setup.time_step);
  return sys;
}

namespace {

// Eq. 11 with the D and Z of the prepared sample: N_c = |N_DMT| for agglomerates, the bridge's
// tensile strength for aggregates; 0 without either (no strength scale known).
double rumpf_estimate(const CrushSpec& spec, double D, double Z, double d) {
  if (spec.bond_state == BondState::Aggregate)
    return analysis::rumpf_aggregate_strength(D, Z, spec.material.sigma_b, spec.material.bond_radius, d);
  if (spec.material.gamma > 0.0) return analysis::rumpf_agglomerate_strength(D, Z, spec.material.gamma, d);
  return 0.0;
}

// The crush curve's own columns from the interval means of the axial platen forces (top
// pushed up, bottom down): the mean of the two as a stress on `area`, and the net force on
// the sample relative to that load.
CurvePoint crush_point(const CurveRecorder::Point& p, double area) {
  CurvePoint pt;
  static_cast<CurveState&>(pt) = p.state;
  const double top = p.mean[0], bottom = p.mean[1];
  pt.stress = 0.5 * (top - bottom) / area;
  pt.force_imbalance = top - bottom > 0.0 ? std::abs(top + bottom) / (top - bottom) : 0.0;
  return pt;
}

}  // namespace

namespace {

constexpr char kCrushMagic[9] = "PDMCRUSH";
constexpr std::uint32_t kCrushVersion = 1;
static_assert(sizeof(CurvePoint) == 64, "CurvePoint is saved as bytes in checkpoints: no padding");

// What the loading loop carries from step to step besides the System (all of it goes into a
// checkpoint): the quantities of the prepared sample measured before loading, the loading
// controller, the curve recorder's open interval, the strength watch, the next curve point
// and snapshot, the curve so far and the wall time already spent.
struct CrushLoop {
  double coordination = 0.0, rumpf = 0.0, base_rate = 0.0;
  LoadingController load;
  CurveRecorder recorder{2};  // channels: axial force on the top platen, on the bottom one
  StrengthWatch watch;
  double next_point = 0.0;
  std::uint64_t next_snapshot = 0;
  std::vector<CurvePoint> curve;
  double wall_before = 0.0, prep_seconds = 0.0;  // of the run before the checkpoint
};

std::vector<std::uint8_t> save_crush(const Preparation& prep, const CrushLoop& L, const dem::System& sys,
                                     double wall_now) {
  dem::ByteWriter w;
  w.header(kCrushMagic, kCrushVersion);
  detail::save_preparation(w, prep);
  w.put(L.coordination);
  w.put(L.rumpf);
  w.put(L.base_rate);
  L.load.save(w);
  L.recorder.save(w);
  L.watch.save(w);
  w.put(L.next_point);
  w.put(L.next_snapshot);
  w.put_vector(L.curve);
  w.put(wall_now);
  w.put(L.prep_seconds);
  w.put_bytes(sys.save_state());
  return w.finish();
}

// The scene: `resume` holds a checkpoint's reader positioned after the preparation, or is
// null for a run from the start.
CrushResult run_crush(const CrushSpec& spec, const Preparation& prepared, const CrushObserver& observer,
                      dem::ByteReader* resume, double prep_seconds) {
  const auto t0 = Clock::now();
  const Numerics& num = spec.numerics;
  const CrushNumerics& cnum = spec.crush.numerics;
  const Sample& s = prepared.sample;
  const bool aggregate = spec.bond_state == BondState::Aggregate;
  CrushResult out;
  out.preparation = prepared;
  out.relative_density = internal_density(s);
  out.sample_radius = equivalent_radius(s);
  out.sample_radius_max = sample_radius(s);
  const double d_mean = mean_diameter(s);

  CrushSetup setup;
  dem::System sys = make_crush_system(spec, s, setup);
  out.sample_height = setup.sample_height;
  out.bonds = setup.bonds;
  out.contact_time = setup.contact_time;
  out.time_step = setup.time_step;
  const double rho = spec.material.density * num.mass_scaling;
  const double d_strain = spec.crush.strain_max / std::max(1, num.curve_points);
  std::vector<double> snaps = spec.crush.snapshot_strains;
  std::sort(snaps.begin(), snaps.end());

  CrushLoop L;
  if (!resume) {
    sys.evaluate();
    L.coordination = mean_coordination(sys);
    L.rumpf = rumpf_estimate(spec, out.relative_density, L.coordination, d_mean);
    // Loading (docs/CRUSHING.md): the axial strain rate per contact time, or at a target
    // inertial number from the Rumpf estimate, split equally between the two platens.
    L.base_rate = base_strain_rate({cnum.loading_rate, cnum.inertial_number, out.contact_time, d_mean, rho, L.rumpf});
    L.load = LoadingController(L.base_rate, cnum.adaptive_boost, cnum.energy_ratio_target, out.sample_height,
                               out.time_step);
    L.next_point = d_strain;
  } else {
    dem::ByteReader& r = *resume;
    r.get(L.coordination);
    r.get(L.rumpf);
    r.get(L.base_rate);
    L.load.restore(r);
    L.recorder.restore(r);
    L.watch.restore(r);
    r.get(L.next_point);
    r.get(L.next_snapshot);
    r.get_vector(L.curve);
    r.get(L.wall_before);
    r.get(L.prep_seconds);
    sys.restore_state(r.get_bytes());
    r.expect_end();
  }
  out.coordination = L.coordination;
  out.rumpf = L.rumpf;
  out.loading_rate_used = L.base_rate * out.contact_time;
  out.curve = std::move(L.curve);
  out.prep_seconds = resume ? L.prep_seconds : prep_seconds;
  LoadingController& load = L.load;
  CurveRecorder& recorder = L.recorder;
  // The stress normalisation: the cross-section of the sphere of the sample's solid volume at
  // its internal density (docs/CRUSHING.md, "Stress and strain"), not the enclosing sphere.
  const double area = dem::pi * out.sample_radius * out.sample_radius;
  const long long check_every = 100;
  const bool checkpoints = observer.want_checkpoint && observer.checkpoint;

  try {
    // The steps in one System::run_while (one parallel region for all of them): the
    // platens' speeds are set before each step, the curve and the rest after it.
    double speed = 0.0;
    bool in_step = false;  // a step under way: its strain counts if a guard fires in it
    const auto before_step = [&] {
      speed = load.closing_speed();
      const double v = 0.5 * speed;
      sys.set_platen_velocity(0, Vec3(0, 0, v));
      sys.set_platen_velocity(1, Vec3(0, 0, -v));
      in_step = true;
    };
    const auto after_step = [&]() -> bool {
      in_step = false;
      const double forces[2] = {sys.platens()[1].force.z(), sys.platens()[0].force.z()};
      recorder.sample(sys, forces);
      load.advance(speed);
      const double strain = load.strain();
      if (sys.step_count() % check_every == 0) {
        if (load.adaptive()) load.adapt(sys.energies());
        if (observer.progress && !observer.progress({strain, spec.crush.strain_max, sys.step_count()}))
          throw Cancelled("replica cancelled at strain " + std::to_string(strain));
      }
      for (; L.next_snapshot < snaps.size() && strain >= snaps[L.next_snapshot]; ++L.next_snapshot)
        if (observer.snapshot) observer.snapshot(snaps[L.next_snapshot], sys);
      bool stop = false;
      if (strain >= L.next_point) {
        out.curve.push_back(crush_point(recorder.close(sys, strain), area));
        L.next_point += d_strain;
        stop = L.watch.certain_after(strain, out.curve.back().stress) && cnum.stop_at_strength;
      }
      if (!stop && checkpoints && observer.want_checkpoint()) {
        L.curve = out.curve;
        L.prep_seconds = out.prep_seconds;
        observer.checkpoint(save_crush(prepared, L, sys, L.wall_before + seconds_since(t0)),
                            {strain, spec.crush.strain_max, sys.step_count()});
        L.curve.clear();
      }
      if (stop || !(load.strain() < spec.crush.strain_max)) return false;
      before_step();
      return true;
    };
    if (load.strain() < spec.crush.strain_max) {
      before_step();
      try {
        sys.run_while(after_step);
      } catch (const dem::NumericalError&) {
        if (in_step) load.advance(speed);  // the strain of the step at which the guard fired
        throw;
      }
    }
  } catch (const dem::NumericalError& e) {
    // A guard after the strength is established ends the run with what it has
    // (docs/CRUSHING.md, "Numerical guards after the strength"); before, or a blow-up to a
    // non-finite state, it fails the run as it always did.
    const dem::GuardKind kind = dem::guard_kind(e);
    if (kind == dem::GuardKind::NonFinite) throw;
    // Established: the strength watch of stop_at_strength has been certain at a recorded
    // point (the stress fell below 3/4 of the maximum so far, 0.02 strain after it).
    if (!L.watch.certain()) throw;
    const long long step = dem::guard_step(e);
    out.stopped_by = StoppedBy{dem::guard_name(kind), e.what(), step >= 0 ? step : sys.step_count(), load.strain()};
  }
  out.steps = sys.step_count();
  out.strain_reached = load.strain();
  out.max_overlap = recorder.max_overlap();

  out.fragments = final_fragments(sys, aggregate);
  summarise_crush(out, {aggregate, cnum.imbalance_max, L.base_rate, d_mean, rho});
  out.escaped = sys.escaped().size();
  if (observer.snapshot) observer.snapshot(out.strain_reached, sys);
  out.wall_seconds = L.wall_before + seconds_since(t0);
  out.particle_steps_per_second = out.wall_seconds > 0 ? double(s.x.size()) * out.steps / out.wall_seconds : 0.0;
  out.platen_speed = 0.5 * L.base_rate * out.sample_height;
  return out;
}

}  // namespace

CrushResult crush(const CrushSpec& spec, const Preparation& prepared, const CrushObserver& observer) {
  return run_crush(spec, prepared, observer, nullptr, 0.0);
}

CrushResult crush_resume(const CrushSpec& spec, std::span<const std::uint8_t> checkpoint, const CrushObserver& observer) {
  dem::ByteReader r(checkpoint, "crushing checkpoint");
  r.header(kCrushMagic, kCrushVersion);
  Preparation prep;
  detail::restore_preparation(r, prep);
  if (prep.sample.x.size() != std::size_t(spec.particles) && spec.sample.sample_file.empty())
    r.fail("holds a sample of " + std::to_string(prep.sample.x.size()) + " particles, the spec asks for " +
           std::to_string(spec.particles));
  return run_crush(spec, prep, observer, &r, 0.0);
}

CrushResult crush_particles(const CrushSpec& spec, const Sample& sample, const CrushObserver& observer, bool prepare) {
  const auto t0 = Clock::now();
  Preparation prep;
  if (spec.bond_state == BondState::Aggregate) {
    if (prepare) prep = prepare_aggregate(sample, spec.material);
    else prep.sample = sample;
  } else {
    prep = prepare_agglomerate(sample, spec.material, spec.numerics, prepare);
  }
  const double prep_s = seconds_since(t0);
  CrushResult r = run_crush(spec, prep, observer, nullptr, prep_s);
  r.prep_seconds = prep_s;
  return r;
}

CrushResult crush_replica(const CrushSpec& spec, const Packing& packing, const CrushObserver& observer) {
  return crush_particles(spec, cut_sample(packing, spec.particles, spec.seed, spec.diameter), observer);
}

}  // namespace powdem::scene
