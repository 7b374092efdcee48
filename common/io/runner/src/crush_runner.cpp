// The crushing test's runner (test "crush"): JSON spec -> scene::CrushSpec -> packing
// (cached) or sample file -> crushing scene -> result (common core + "crush" block), curve
// CSV, snapshots.
#include <algorithm>
#include "powdem/io/curve_csv.hpp"
#include "powdem/io/scene_spec.hpp"
#include "powdem/io/test_types.hpp"
#include "powdem/scene/crush.hpp"
#include "replica_core.hpp"

namespace powdem::io {

using nlohmann::json;

namespace {

detail::CoreResult core_of(const scene::CrushSpec& spec, const scene::CrushResult& r) {
  detail::CoreResult c;
  c.steps = r.steps;
  c.wall_seconds = r.wall_seconds;
  c.particle_steps_per_second = r.particle_steps_per_second;
  c.quasi_static = {r.quasi_static, r.mean_force_imbalance, r.max_force_imbalance, r.max_energy_ratio,
                    r.inertial_number, spec.crush.numerics.imbalance_max, {}, {}};
  c.max_overlap = r.max_overlap;
  c.escaped = static_cast<long long>(r.escaped);
  const auto& p = r.preparation;
  c.numerics_used = {{"time_step", r.time_step}, {"contact_time", r.contact_time},
                     {"sample_radius", r.sample_radius}, {"sample_radius_max", r.sample_radius_max},
                     {"sample_height", r.sample_height},
                     {"prep_seconds", r.prep_seconds}, {"shrink", p.shrink},
                     {"relax_steps", p.relax_steps}, {"relaxed", p.relaxed},
                     {"relax_energy_ratio", p.relax_ratio}, {"mean_a_star", p.mean_a_star},
                     {"overlaps_limited", p.overlaps_limited}, {"initial_max_overlap", p.initial_max_overlap}};
  return c;
}

// The "crush" block of the result (schemas/result.schema.json, definitions/crush).
json crush_block(const scene::CrushResult& r) {
  json j;
  j["strength"] = r.strength;
  j["strain_at_strength"] = r.strain_at_strength;
  j["behaviour"] = std::string(analysis::to_string(r.behaviour));
  j["fragments"] = r.fragments.count_significant;
  j["relative_density"] = r.relative_density;
  j["coordination"] = r.coordination;
  j["strain_reached"] = r.strain_reached;
  j["max_stress"] = r.max_stress;
  j["strain_at_max"] = r.strain_at_max;
  j["first_drop"] = r.first_drop;
  if (r.rumpf > 0) { j["rumpf"] = r.rumpf; j["rumpf_ratio"] = r.strength / r.rumpf; }
  std::vector<std::size_t> sizes(r.fragments.sizes.begin(), r.fragments.sizes.begin() + std::min<std::size_t>(10, r.fragments.sizes.size()));
  j["fragment_sizes"] = sizes;
  j["fragments_all"] = r.fragments.count_all;
  j["breaks"] = {{"tensile", r.breaks_tensile}, {"shear", r.breaks_shear}, {"bonds", r.bonds}};
  const auto& b = r.behaviour_details;
  j["behaviour_evidence"] = {{"retained_fraction", b.retained_fraction}, {"final_retained_fraction", b.final_retained_fraction},
                             {"significant_fragments", b.significant_fragments}, {"largest_fraction", b.largest_fraction},
                             {"by_stress_drop", b.by_stress_drop}, {"by_fragments", b.by_fragments}};
  j["numerics_used"] = {{"platen_speed", r.platen_speed}, {"loading_rate", r.loading_rate_used}};
  return j;
}

// Columns of curve.csv (docs/FORMATS.md).
std::string curve_csv(const scene::CrushResult& r) {
  CurveTable t;
  constexpr int K = 9;
  std::vector<double> c[K];
  for (const auto& p : r.curve) {
    c[0].push_back(p.strain); c[1].push_back(p.stress); c[2].push_back(p.breaks_tensile); c[3].push_back(p.breaks_shear);
    c[4].push_back(p.coordination); c[5].push_back(p.energy_ratio); c[6].push_back(p.force_imbalance);
    c[7].push_back(p.max_overlap); c[8].push_back(double(p.step));
  }
  const char* names[K] = {"strain", "stress", "breaks_tensile", "breaks_shear", "coordination",
                          "energy_ratio", "force_imbalance", "max_overlap", "step"};
  for (int k = 0; k < K; ++k) t.add_column(names[k], c[k]);
  return format_curve_csv(t);
}

}  // namespace

nlohmann::json crush_default_spec() { return crush_spec_to_json(scene::CrushSpec{}); }

ReplicaOutput run_crush(const json& spec_json, const ReplicaOptions& options, const ProgressFn& progress,
                        const SceneCheckpoints& checkpoints) {
  const scene::CrushSpec spec = parse_crush_spec(spec_json);  // throws SpecError naming the field
  scene::CrushObserver obs;
  if (progress)
    obs.progress = [&](const scene::CrushProgress& p) { return progress({p.strain, p.strain_max, p.steps}); };
  // The sections through the loading axis (plane x = centroid, coloured by coordination) at
  // the end (here) and at the start (below, from the prepared sample) go into the result
  // (crush.sections) whether or not files are written; files (VTK, section PNG) for the
  // strains the spec asks for and the end. Observers only read the state.
  const auto& snaps = spec.crush.snapshot_strains;
  json final_section;
  obs.snapshot = [&](double strain, const dem::System& sys) {
    const bool final = strain >= spec.crush.strain_max || std::find(snaps.begin(), snaps.end(), strain) == snaps.end();
    if (final) final_section = detail::section_of(sys, "final", strain);
    if (!options.out_dir.empty())
      detail::write_snapshot(options.out_dir, final ? "final" : detail::strain_tag(strain), sys);
  };
  if (checkpoints.due) {
    obs.want_checkpoint = checkpoints.due;
    obs.checkpoint = [&](std::vector<std::uint8_t> bytes, const scene::CrushProgress& p) {
      checkpoints.write(std::move(bytes), p.steps, p.strain, p.strain_max);
    };
  }
  scene::CrushResult r;
  detail::SampleSource src;
  detail::guarded([&] {
    src = detail::sample_source(spec);
    if (!checkpoints.resume.empty()) r = scene::crush_resume(spec, checkpoints.resume, obs);  // holds the prepared sample
    else
      r = src.sample ? scene::crush_particles(spec, *src.sample, obs, /*prepare=*/false)  // as exported: already prepared
                     : scene::crush_replica(spec, *src.packing, obs);
  });
  ReplicaOutput out;
  out.result = detail::result_core("crush", spec, core_of(spec, r), src.packing ? &*src.packing : nullptr,
                                   crush_spec_to_json(spec));
  out.result["crush"] = crush_block(r);
  if (r.stopped_by) out.result["stopped_by"] = detail::stopped_by_json(*r.stopped_by);
  {
    // The start: the crushing System of the prepared sample (as the run builds it, bridges
    // included), its contacts evaluated at rest. Built again here rather than observed at
    // the first step, so that a resumed run (which never sees strain 0) stores the same.
    json sections = json::array();
    if (!r.preparation.sample.x.empty()) {
      try {
        scene::CrushSetup setup;
        dem::System sys0 = scene::make_crush_system(spec, r.preparation.sample, setup);
        sys0.evaluate();
        sections.push_back(detail::section_of(sys0, "initial", 0.0));
      } catch (const std::exception&) {
        // The run went through this very state: a picture is not worth failing a result
        // for; the result then has the final section only.
      }
    }
    if (!final_section.is_null()) sections.push_back(std::move(final_section));
    out.result["crush"]["sections"] = std::move(sections);
  }
  out.curve_csv = curve_csv(r);
  detail::write_outputs(options, out, src.packing ? &r.preparation.sample : nullptr);
  return out;
}

}  // namespace powdem::io
