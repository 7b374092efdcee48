#pragma once
// The crushing test (MODEL.md, Section "Crushing test"): two rigid platens touching the
// sample's poles approach at a constant (or energy-adaptive) speed to strain_max.
// Stress = platen force / (pi R^2), R the radius of the sphere of the sample's solid volume at
// its internal density (equivalent_radius, docs/CRUSHING.md); strain = approach / initial
// height.
// crush() composes the loading controller (loading.hpp), the curve recorder
// (curve_recorder.hpp) and the summary of the curve (crush_summary.hpp).
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>
#include "powdem/analysis/behaviour.hpp"
#include "powdem/analysis/fragments.hpp"
#include "powdem/analysis/strength.hpp"
#include "powdem/dem/system.hpp"
#include "powdem/scene/crush_spec.hpp"
#include "powdem/scene/curve_recorder.hpp"
#include "powdem/scene/sample.hpp"

namespace powdem::scene {

// One point of the crushing curve: the columns every loading curve shares (strain = platen
// approach / H0, breaks by mode since the previous point, coordination, energy ratio, the
// interval's largest overlap, step; curve_recorder.hpp) and the crush scene's own.
struct CurvePoint : CurveState {
  // Pa, compression positive: mean of both platens, averaged over the steps of the interval
  // since the previous point (as a load cell does; instantaneous values carry the contact
  // vibrations).
  double stress = 0.0;
  // |F_top + F_bottom| / (F_top - F_bottom) of the axial platen forces averaged over the
  // interval: the net force on the sample relative to the load it carries (0 when static).
  double force_imbalance = 0.0;
};

struct CrushProgress {
  double strain = 0.0, strain_max = 0.0;
  long long steps = 0;
};

struct CrushObserver {
  // Return false to cancel (the run then throws Cancelled).
  std::function<bool(const CrushProgress&)> progress;
  // Called once at each of spec.snapshot_strains (and at the end if asked) with the state.
  std::function<void(double strain, const dem::System&)> snapshot;
  // Checkpoints (docs/FORMATS.md, "Checkpoints"): polled after every step of the loading
  // loop; when it returns true, `checkpoint` gets the scene's whole state as bytes, from
  // which crush_resume() continues bit for bit, and where the run is. Writing one changes
  // nothing in the run.
  std::function<bool()> want_checkpoint;
  std::function<void(std::vector<std::uint8_t>, const CrushProgress&)> checkpoint;
};

struct Cancelled : std::runtime_error { using std::runtime_error::runtime_error; };

struct CrushResult {
  std::vector<CurvePoint> curve;
  double strength = 0.0, strain_at_strength = 0.0;
  double max_stress = 0.0, strain_at_max = 0.0;
  bool first_drop = false;                 // strength from the first clear drop (plastic)
  analysis::Behaviour behaviour = analysis::Behaviour::agglomerate;
  analysis::BehaviourResult behaviour_details;
  analysis::FragmentStats fragments;
  double relative_density = 0.0;           // internal, before crushing
  double coordination = 0.0;               // mean Z before crushing
  // Eq. 11, D Z N_c / (pi (2R)^2): agglomerates N_c = |N_DMT|, aggregates sigma_b pi a_b^2.
  double rumpf = 0.0;
  double loading_rate_used = 0.0;          // strain rate x t_c actually applied
  // Quasi-static: mean_force_imbalance <= numerics.imbalance_max (docs/CRUSHING.md).
  bool quasi_static = true;
  double max_energy_ratio = 0.0;           // up to the strength (from strain 0.01)
  // Curve force_imbalance from strain 0.01 up to the strength, where stress >= 0.1 strength.
  double mean_force_imbalance = 0.0, max_force_imbalance = 0.0;
  double inertial_number = 0.0;            // strain rate x d sqrt(rho / strength), scaled mass
  double max_overlap = 0.0;                // largest overlap / smaller radius of the run
  std::size_t escaped = 0;                 // particles that left the box (frozen, docs/CRUSHING.md)
  long long steps = 0;
  double strain_reached = 0.0;
  double wall_seconds = 0.0, prep_seconds = 0.0;
  double particle_steps_per_second = 0.0;
  double time_step = 0.0, contact_time = 0.0, platen_speed = 0.0;
  // m: the radius of the stress normalisation pi R^2, R = (3 V_solid / (4 pi D))^(1/3)
  // (equivalent_radius), and the radius of the enclosing sphere about the centroid (largest
  // |x| + r, sample_radius(); the normalisation until issue 9: one protruding particle set it).
  double sample_radius = 0.0, sample_radius_max = 0.0;
  double sample_height = 0.0;
  std::size_t bonds = 0;
  int breaks_tensile = 0, breaks_shear = 0;
  Preparation preparation;
  // Set when a numerical guard fired after the strength was established (docs/CRUSHING.md):
  // the run ended there with the curve so far. A guard before that throws dem::NumericalError.
  std::optional<StoppedBy> stopped_by;
};

// The crushing set-up of a prepared sample: the System with only the physics the spec
// enables, two platens touching the poles (0: bottom, 1: top), bridges on every touching
// pair for aggregates, and the time step. Used by crush() and by the benchmarks.
struct CrushSetup {
  double sample_radius = 0.0, sample_radius_max = 0.0;  // as in CrushResult
  double sample_height = 0.0;
  double contact_time = 0.0, time_step = 0.0;
  std::size_t bonds = 0;
};
dem::System make_crush_system(const CrushSpec& spec, const Sample& prepared, CrushSetup& setup);

// Crushes a prepared sample (positions in metres, as from prepare_agglomerate/aggregate).
CrushResult crush(const CrushSpec& spec, const Preparation& prepared, const CrushObserver& observer = {});

// Continues a crushing run from the bytes a CrushObserver::checkpoint received (the prepared
// sample is in them: nothing is cut or prepared again). `spec` must be the spec of the run
// that wrote them (the runner checks a hash of it); the engine refuses bytes of another
// sample or physics. Throws dem::CheckpointError for bytes it cannot use.
CrushResult crush_resume(const CrushSpec& spec, std::span<const std::uint8_t> checkpoint,
                         const CrushObserver& observer = {});

// The whole replica: cut a sample from `packing` with the spec's seed, prepare it as the
// spec's bond state, crush it.
CrushResult crush_replica(const CrushSpec& spec, const Packing& packing, const CrushObserver& observer = {});
// The same from given particles (metres). prepare = true treats them as a raw cut from a
// packing (approach to h_e or sintering); false takes them as already prepared (e.g. the
// sample-initial.xyzr a run exported, or a sample from another code): agglomerates only
// relax to rest, aggregates get bridges on the pairs that touch.
CrushResult crush_particles(const CrushSpec& spec, const Sample& sample, const CrushObserver& observer = {},
                            bool prepare = true);

}  // namespace powdem::scene
