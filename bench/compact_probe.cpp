// One closed-die compaction of a volume element (docs/COMPACTION.md), printed: the packing
// stage, every k-th curve point, the result summary as one JSON line. Also the cost per step
// of the compaction system at a given size (--cost-steps): the numbers of docs/COMPACTION.md.
//   powdem-compact-probe --samples 10 --particles 500 --bond-state agglomerate --diameter 1e-7
#include <chrono>
#include <ctime>
#include <cstdio>
#include <string>
#include <CLI/CLI.hpp>
#include "powdem/io/packing_cache.hpp"
#include "powdem/scene/compact.hpp"

using namespace powdem;

namespace {

const char* stage_name(scene::CompactStage s) {
  switch (s) {
    case scene::CompactStage::Prepare: return "prepare";
    case scene::CompactStage::Pack: return "pack";
    default: return "compact";
  }
}

void print_result(const scene::CompactSpec& spec, const scene::CompactResult& r) {
  std::printf("{\"bond_state\": \"%s\", \"diameter\": %g, \"samples\": %zu, \"particles\": %zu, \"bonds\": %zu, "
              "\"internal_density\": %.4f, \"coordination\": %.3f, \"rumpf_MPa\": %.4g, "
              "\"pack\": {\"density\": %.4f, \"steps\": %lld, \"rebuilds\": %lld, \"pressure_Pa\": %.3g, "
              "\"max_overlap\": %.3g, \"opening\": %.3g, \"seconds\": %.2f}, "
              "\"initial_density\": %.4f, \"final_density\": %.4f, \"final_axial_MPa\": %.4g, "
              "\"final_lateral_MPa\": %.4g, \"lateral_ratio\": %.3f, \"reached_pressure\": %d, ",
              spec.bond_state == scene::BondState::Aggregate ? "aggregate" : "agglomerate", spec.diameter, r.samples,
              r.particles, r.bonds, r.internal_density, r.coordination, r.rumpf * 1e-6, r.packing.density,
              r.packing.steps, r.packing.rebuilds, r.packing.pressure, r.packing.max_overlap, r.packing.opening,
              r.packing.seconds, r.initial_density, r.final_density, r.final_stress_axial * 1e-6,
              r.final_stress_lateral * 1e-6, r.lateral_ratio, int(r.reached_pressure));
  std::printf("\"stress_at\": [");
  for (std::size_t k = 0; k < r.stress_at.size(); ++k)
    std::printf("%s{\"density\": %.2f, \"axial_MPa\": %.4g, \"lateral_MPa\": %.4g}", k ? ", " : "",
                r.stress_at[k].density, r.stress_at[k].stress_axial * 1e-6, r.stress_at[k].stress_lateral * 1e-6);
  std::printf("], \"heterogeneity_start\": {\"mean\": %.4f, \"cv\": %.4f}, \"heterogeneity_end\": {\"mean\": %.4f, "
              "\"cv\": %.4f}, \"quasi_static\": %d, \"mean_force_imbalance\": %.4f, \"max_force_imbalance\": %.4f, "
              "\"mean_energy_ratio\": %.3g, \"max_energy_ratio\": %.3g, \"inertial_number\": %.3g, \"loading_rate_used\": %.3g, "
              "\"breaks_tensile\": %d, \"breaks_shear\": %d, \"max_overlap\": %.3g, \"steps\": %lld, \"rebuilds\": %lld, "
              "\"prep_s\": %.2f, \"pack_s\": %.2f, \"compact_s\": %.2f, \"particle_steps_per_s\": %.4g}\n",
              r.heterogeneity_start.mean, r.heterogeneity_start.cv, r.heterogeneity_end.mean, r.heterogeneity_end.cv,
              int(r.quasi_static), r.mean_force_imbalance, r.max_force_imbalance, r.mean_energy_ratio, r.max_energy_ratio,
              r.inertial_number, r.loading_rate_used, r.breaks_tensile, r.breaks_shear, r.max_overlap, r.steps, r.rebuilds,
              r.prep_seconds, r.pack_seconds, r.compact_seconds, r.particle_steps_per_second);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"powdem-compact-probe: one closed-die compaction of a volume element"};
  scene::CompactSpec spec;
  spec.compact.samples = 10;
  std::string state = "agglomerate", cache;
  int every = 10, cost_steps = 0;
  bool pack_only = false;
  app.add_option("--samples", spec.compact.samples)->capture_default_str();
  app.add_option("--particles", spec.particles, "particles per sample")->capture_default_str();
  app.add_option("--bond-state", state)->capture_default_str();
  app.add_option("--diameter", spec.diameter)->capture_default_str();
  app.add_option("--seed", spec.seed)->capture_default_str();
  app.add_option("--packing-particles", spec.sample.packing_particles)->capture_default_str();
  app.add_option("--cache", cache, "packing cache folder");
  app.add_option("--packing-density", spec.compact.packing_density)->capture_default_str();
  app.add_option("--final-density", spec.compact.final_density)->capture_default_str();
  app.add_option("--final-pressure", spec.compact.final_pressure)->capture_default_str();
  app.add_option("--inertial-number", spec.compact.numerics.inertial_number)->capture_default_str();
  app.add_option("--pack-rate", spec.compact.numerics.pack_rate)->capture_default_str();
  app.add_option("--pack-overlap", spec.compact.numerics.pack_overlap)->capture_default_str();
  app.add_option("--curve-points", spec.numerics.curve_points)->capture_default_str();
  app.add_option("--mu", spec.material.mu)->capture_default_str();
  app.add_option("--gamma", spec.material.gamma)->capture_default_str();
  app.add_option("--print-every", every, "print every k-th curve point (0: none)")->capture_default_str();
  app.add_option("--cost-steps", cost_steps,
                 "instead of compacting: time this many compaction steps after the packing stage")->capture_default_str();
  app.add_flag("--pack-only", pack_only, "prepare and pack only, print the packing stage");
  CLI11_PARSE(app, argc, argv);
  spec.bond_state = state == "aggregate" ? scene::BondState::Aggregate : scene::BondState::Agglomerate;
  scene::PackingSpec ps;
  ps.particles = spec.sample.packing_particles;
  const scene::Packing packing = io::load_or_make_packing(ps, cache);

  if (pack_only) {
    scene::VolumeElement ve = scene::make_volume_element(spec, packing);
    const auto st = scene::pack_volume_element(ve, spec);
    std::printf("{\"samples\": %zu, \"particles\": %zu, \"density\": %.4f, \"jammed\": %d, \"steps\": %lld, "
                "\"rebuilds\": %lld, \"pressure_Pa\": %.3g, \"max_overlap\": %.3g, \"opening\": %.3g, "
                "\"prep_s\": %.2f, \"pack_s\": %.2f}\n",
                ve.samples(), ve.size(), st.density, int(st.jammed), st.steps, st.rebuilds, st.pressure,
                st.max_overlap, st.opening, ve.prep_seconds, st.seconds);
    return 0;
  }
  if (cost_steps > 0) {
    auto t0 = std::chrono::steady_clock::now();
    scene::VolumeElement ve = scene::make_volume_element(spec, packing);
    const double prep = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const auto pack = scene::pack_volume_element(ve, spec);
    scene::CompactSetup setup;
    dem::System sys = scene::make_compact_system(spec, ve, setup);
    const double Lz0 = ve.box.z();
    double Lz = Lz0;
    sys.step();  // first build
    t0 = std::chrono::steady_clock::now();
    const std::clock_t c0 = std::clock();
    for (int s = 0; s < cost_steps; ++s) {
      Lz *= 1.0 - 2e-6;
      sys.set_box(dem::Vec3::Zero(), dem::Vec3(ve.box.x(), ve.box.y(), Lz));
      sys.step();
    }
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double cpu = double(std::clock() - c0) / CLOCKS_PER_SEC;
    std::printf("{\"particles\": %zu, \"samples\": %zu, \"pairs\": %zu, \"bonds\": %zu, \"steps\": %d, "
                "\"seconds\": %.3f, \"cpu_seconds\": %.3f, \"us_per_step\": %.1f, \"cpu_ns_per_particle_step\": %.1f, \"rebuilds\": %lld, "
                "\"prep_s\": %.2f, \"pack_s\": %.2f, \"pack_steps\": %lld}\n",
                ve.size(), ve.samples(), sys.pair_count(), setup.bonds, cost_steps, secs, cpu, 1e6 * secs / cost_steps,
                1e9 * cpu / cost_steps / double(ve.size()), sys.rebuild_count(), prep, pack.seconds, pack.steps);
    return 0;
  }

  scene::CompactObserver obs;
  obs.progress = [last = -1.0](const scene::CompactProgress& p) mutable {
    if (p.density - last >= 0.01 || p.stage != scene::CompactStage::Compact) {
      if (p.stage == scene::CompactStage::Compact) last = p.density;
      if (p.stage != scene::CompactStage::Pack || p.steps % 2000 == 0)
        std::fprintf(stderr, "  %s: density %.4f -> %.3f, step %lld\n", stage_name(p.stage), p.density, p.target,
                     p.steps);
    }
    return true;
  };
  const auto r = scene::compact(spec, packing, obs);
  if (every > 0) {
    std::printf("# density strain axial_MPa lateral_MPa Z Z_between breaks_t breaks_s energy_ratio imbalance max_overlap step\n");
    for (std::size_t k = 0; k < r.curve.size(); k += std::size_t(every)) {
      const auto& p = r.curve[k];
      std::printf("%.4f %.4f %.5g %.5g %.3f %.3f %d %d %.3g %.3f %.3g %lld\n", p.relative_density, p.strain,
                  p.stress_axial * 1e-6, p.stress_lateral * 1e-6, p.coordination, p.coordination_between,
                  p.breaks_tensile, p.breaks_shear, p.energy_ratio, p.force_imbalance, p.max_overlap, p.step);
    }
  }
  print_result(spec, r);
}
