// The closed-die compaction's runner (test "compact", docs/COMPACTION.md): JSON spec ->
// scene::CompactSpec -> packing (cached) -> volume element, packing stage, compaction ->
// result (common core + "compact" block), curve CSV, snapshots.
#include <algorithm>
#include <cmath>
#include "powdem/io/curve_csv.hpp"
#include "powdem/io/scene_spec.hpp"
#include "powdem/io/test_types.hpp"
#include "powdem/scene/compact.hpp"
#include "replica_core.hpp"

namespace powdem::io {

using nlohmann::json;

namespace {

detail::CoreResult core_of(const scene::CompactSpec& spec, const scene::CompactResult& r) {
  detail::CoreResult c;
  c.steps = r.steps;
  c.wall_seconds = r.wall_seconds;
  c.particle_steps_per_second = r.particle_steps_per_second;
  auto& q = c.quasi_static;
  q.ok = r.quasi_static;
  q.force_imbalance_mean = r.mean_force_imbalance;
  q.force_imbalance_max = r.max_force_imbalance;
  q.energy_ratio_max = r.max_energy_ratio;
  q.inertial_number = r.inertial_number;
  q.energy_ratio_mean = r.mean_energy_ratio;
  q.energy_ratio_limit = spec.compact.numerics.energy_ratio_max;
  c.max_overlap = r.max_overlap;
  c.escaped = 0;  // a periodic cell: nothing can leave it
  c.numerics_used = {{"time_step", r.time_step},         {"contact_time", r.contact_time},
                     {"prep_seconds", r.prep_seconds},   {"pack_seconds", r.pack_seconds},
                     {"compact_seconds", r.compact_seconds}, {"rebuilds", r.rebuilds},
                     {"mean_a_star", r.mean_a_star}};
  return c;
}

// The "compact" block of the result (schemas/result.schema.json, definitions/compact).
json compact_block(const scene::CompactResult& r) {
  json j;
  j["samples"] = r.samples;
  j["particles"] = r.particles;
  j["initial_density"] = r.initial_density;
  j["final_density"] = r.final_density;
  j["reached_pressure"] = r.reached_pressure;
  j["stress_axial"] = r.final_stress_axial;
  j["stress_lateral"] = r.final_stress_lateral;
  j["lateral_ratio"] = r.lateral_ratio;
  json at = json::array();
  for (const auto& s : r.stress_at) {
    at.push_back({{"density", s.density}, {"axial", s.stress_axial}, {"lateral", s.stress_lateral}});
    // The headline columns of the view: "stress_at_050" for 0.5 (docs/DATABASE.md).
    char key[32];
    std::snprintf(key, sizeof key, "stress_at_%03d", int(std::lround(s.density * 100.0)));
    j[key] = s.stress_axial;
  }
  j["stress_at"] = at;
  const auto& h0 = r.heterogeneity_start;
  const auto& h1 = r.heterogeneity_end;
  j["heterogeneity"] = {{"cv_start", h0.cv}, {"cv_end", h1.cv},   {"mean_start", h0.mean}, {"mean_end", h1.mean},
                        {"min_end", h1.min}, {"max_end", h1.max}, {"subcells", h1.subcells}};
  j["coordination"] = r.curve.empty() ? 0.0 : r.curve.back().coordination;
  j["coordination_between"] = r.curve.empty() ? 0.0 : r.curve.back().coordination_between;
  j["breaks"] = {{"tensile", r.breaks_tensile}, {"shear", r.breaks_shear}, {"bonds", r.bonds}};
  j["prepared"] = {{"internal_density", r.internal_density}, {"coordination", r.coordination},
                   {"mean_a_star", r.mean_a_star}, {"rumpf", r.rumpf}};
  const auto& p = r.packing;
  j["pack_stage"] = {{"target", p.target},       {"density", p.density},         {"jammed", p.jammed},
                     {"steps", p.steps},         {"rebuilds", p.rebuilds},       {"time_step", p.time_step},
                     {"pressure", p.pressure},   {"max_overlap", p.max_overlap}, {"opening", p.opening},
                     {"kinetic_energy", p.kinetic_energy}, {"seconds", p.seconds}};
  j["numerics_used"] = {{"strain_rate", r.strain_rate}, {"loading_rate", r.loading_rate_used}};
  return j;
}

// Columns of curve.csv (docs/FORMATS.md).
std::string curve_csv(const scene::CompactResult& r) {
  CurveTable t;
  constexpr int K = 14;
  std::vector<double> c[K];
  const std::size_t n = r.curve.size();
  for (std::size_t k = 0; k < n; ++k) {
    const auto& p = r.curve[k];
    c[0].push_back(p.relative_density); c[1].push_back(p.strain); c[2].push_back(p.stress_axial);
    c[3].push_back(p.stress_lateral); c[4].push_back(p.coordination); c[5].push_back(p.coordination_between);
    c[6].push_back(p.breaks_tensile); c[7].push_back(p.breaks_shear); c[8].push_back(p.energy_ratio);
    c[9].push_back(p.force_imbalance); c[10].push_back(p.max_overlap); c[11].push_back(double(p.step));
    c[12].push_back(p.heterogeneity);
    c[13].push_back(p.stress_axial > 0.0 ? p.stress_lateral / p.stress_axial : 0.0);
  }
  const char* names[K] = {"relative_density", "strain", "stress_axial", "stress_lateral", "coordination",
                          "coordination_between", "breaks_tensile", "breaks_shear", "energy_ratio",
                          "force_imbalance", "max_overlap", "step", "heterogeneity", "lateral_ratio"};
  for (int k = 0; k < K; ++k) t.add_column(names[k], c[k]);
  return format_curve_csv(t);
}

}  // namespace

nlohmann::json compact_default_spec() { return compact_spec_to_json(scene::CompactSpec{}); }

ReplicaOutput run_compact(const json& spec_json, const ReplicaOptions& options, const ProgressFn& progress,
                          const SceneCheckpoints& checkpoints) {
  const scene::CompactSpec spec = parse_compact_spec(spec_json);  // throws SpecError naming the field
  scene::CompactObserver obs;
  if (progress)
    // The service's progress is a strain and its final value: the axial strain of the cell,
    // 1 - rho0 / rho (0 while the samples are prepared and packed).
    obs.progress = [&](const scene::CompactProgress& p) {
      const double start = p.stage == scene::CompactStage::Compact ? p.start : spec.compact.packing_density;
      const double strain = p.stage == scene::CompactStage::Compact && p.density > 0.0 ? 1.0 - start / p.density : 0.0;
      return progress({strain, 1.0 - start / spec.compact.final_density, p.steps});
    };
  if (!options.out_dir.empty()) {
    const auto& snaps = spec.compact.snapshot_densities;
    obs.snapshot = [&](double density, const dem::System& sys, const scene::VolumeElement&) {
      const bool final =
          density >= spec.compact.final_density || std::find(snaps.begin(), snaps.end(), density) == snaps.end();
      detail::write_snapshot(options.out_dir, final ? "final" : "rho" + detail::strain_tag(density), sys);
    };
  }
  if (checkpoints.due) {
    obs.want_checkpoint = checkpoints.due;
    obs.checkpoint = [&](std::vector<std::uint8_t> bytes, const scene::CompactProgress& p) {
      const double strain = p.density > 0.0 ? 1.0 - p.start / p.density : 0.0;  // as the progress above
      checkpoints.write(std::move(bytes), p.steps, strain, 1.0 - p.start / spec.compact.final_density);
    };
  }
  scene::CompactResult r;
  detail::SampleSource src;
  detail::guarded([&] {
    src = detail::sample_source(spec);
    if (!src.packing) throw SpecError("/sample/sample_file: a compact job cuts its samples from the packing");
    // A resume holds the packed volume element: nothing is prepared or packed again.
    r = checkpoints.resume.empty() ? scene::compact(spec, *src.packing, obs)
                                   : scene::compact_resume(spec, checkpoints.resume, obs);
  });
  ReplicaOutput out;
  out.result = detail::result_core("compact", spec, core_of(spec, r), &*src.packing, compact_spec_to_json(spec));
  out.result["compact"] = compact_block(r);
  if (r.stopped_by) {
    out.result["stopped_by"] = detail::stopped_by_json(*r.stopped_by);
    out.result["stopped_by"]["density"] = r.stopped_density;
  }
  out.curve_csv = curve_csv(r);
  detail::write_outputs(options, out, nullptr);
  return out;
}

}  // namespace powdem::io
