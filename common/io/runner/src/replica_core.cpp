#include "replica_core.hpp"

#include <cstdio>
#include <omp.h>
#include "powdem/dem/system.hpp"
#include "powdem/io/packing_cache.hpp"
#include "powdem/io/section_png.hpp"
#include "powdem/io/section_cut.hpp"
#include "powdem/io/text_file.hpp"
#include "powdem/io/vtk.hpp"
#include "powdem/io/xyzr.hpp"
#include "powdem/dem/bytes.hpp"
#include "powdem/scene/crush.hpp"  // scene::Cancelled, StoppedBy

namespace powdem::io::detail {

using nlohmann::json;

void guarded(const std::function<void()>& body) {
  try {
    body();
  } catch (const dem::CheckpointError& e) {
    throw CheckpointError(e.what());
  } catch (const dem::NumericalError& e) {
    throw RunError(std::string("numerical failure: ") + e.what());
  } catch (const scene::Cancelled& e) {
    throw RunError(e.what());
  } catch (const SpecError&) {
    throw;
  } catch (const RunError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw SpecError(e.what());
  } catch (const std::exception& e) {
    throw RunError(e.what());
  }
}

SampleSource sample_source(const scene::SpecCore& spec) {
  SampleSource src;
  if (!spec.sample.sample_file.empty()) {
    const XyzrData d = read_xyzr(spec.sample.sample_file);
    src.sample = scene::Sample{d.x, d.r};
    scene::centre_on_centroid(*src.sample);
  } else {
    scene::PackingSpec ps;
    ps.particles = spec.sample.packing_particles;
    src.packing = load_or_make_packing(ps, spec.sample.cache_dir);
  }
  return src;
}

std::string strain_tag(double strain) {
  char b[32];
  std::snprintf(b, sizeof b, "%.4f", strain);
  return b;
}

void write_snapshot(const std::string& dir, const std::string& tag, const dem::System& sys) {
  const auto& p = sys.particles();
  const auto z = sys.coordination();
  std::vector<double> Z(z.begin(), z.end()), broken(p.size(), 0.0);
  std::vector<IndexPair> bonds;
  for (const auto& pv : sys.interacting_pairs()) {
    if (pv.state == dem::BridgeState::Broken || pv.state == dem::BridgeState::Resumed) { broken[pv.a] += 1; broken[pv.b] += 1; }
    if (pv.state == dem::BridgeState::Intact) bonds.emplace_back(pv.a, pv.b);
  }
  write_vtp(dir + "/snapshot-" + tag + ".vtp", p.x, p.r, {{"coordination", Z}, {"broken_bonds", broken}}, bonds);
  SectionOptions so;
  so.normal = Axis::x;  // a section containing the loading axis (z), through the centre
  so.value_min = 0.0;
  so.value_max = 12.0;
  write_section_png(dir + "/section-" + tag + ".png", p.x, p.r, Z, so);
}

json section_of(const dem::System& sys, const std::string& label, double strain) {
  const auto& p = sys.particles();
  const auto z = sys.coordination();
  const std::vector<double> Z(z.begin(), z.end());
  return section_json(section_cut(p.x, p.r, Z, Axis::x), label, strain, "coordination");
}

json result_core(std::string_view test, const scene::SpecCore& spec, const CoreResult& c, const scene::Packing* packing,
                 json spec_json) {
  const auto& q = c.quasi_static;
  json j = {
      {"test", std::string(test)},
      {"seed", spec.seed},
      {"steps", c.steps},
      {"wall_seconds", c.wall_seconds},
      {"particle_steps_per_second", c.particle_steps_per_second},
      // What produced the speed figures above (speed only: every kernel and thread count
      // gives bitwise the same results): the force kernel and the threads a step may use.
      {"engine", {{"kernel", dem::kernel_isa_name(dem::kernel_isa())}, {"threads", omp_get_max_threads()}}},
      {"particles", spec.particles},
      {"quasi_static",
       {{"ok", q.ok}, {"force_imbalance_mean", q.force_imbalance_mean}, {"force_imbalance_max", q.force_imbalance_max},
        {"energy_ratio_max", q.energy_ratio_max}, {"inertial_number", q.inertial_number}}},
      {"guards", {{"max_overlap", c.max_overlap}, {"escaped", c.escaped}}},
      {"numerics_used", c.numerics_used},
      {"spec", std::move(spec_json)},
  };
  if (q.imbalance_max) j["quasi_static"]["imbalance_max"] = *q.imbalance_max;
  if (q.energy_ratio_mean) j["quasi_static"]["energy_ratio_mean"] = *q.energy_ratio_mean;
  if (q.energy_ratio_limit) j["quasi_static"]["energy_ratio_limit"] = *q.energy_ratio_limit;
  if (packing) j["packing"] = {{"particles", packing->x.size()}, {"fraction", packing->fraction}, {"coordination", packing->coordination}};
  return j;
}

json stopped_by_json(const scene::StoppedBy& s) {
  return {{"guard", s.guard}, {"message", s.message}, {"step", s.step}, {"strain", s.strain}};
}

void write_outputs(const ReplicaOptions& options, const ReplicaOutput& out, const scene::Sample* initial) {
  if (options.out_dir.empty()) return;
  try {
    write_text_file(options.out_dir + "/result.json", out.result.dump(2) + "\n");
    write_text_file(options.out_dir + "/curve.csv", out.curve_csv);
    if (initial) write_xyzr(options.out_dir + "/sample-initial.xyzr", initial->x, initial->r, "initial prepared sample (m): x y z r");
  } catch (const std::runtime_error& e) {
    throw RunError(e.what());  // names the file
  }
}

}  // namespace powdem::io::detail
