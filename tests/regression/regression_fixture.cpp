#include "regression_fixture.hpp"

#include <cstdio>
#include <cstdlib>
#include "powdem/io/packing_cache.hpp"

namespace powdem::regression {

scene::PackingSpec packing_spec() {
  scene::PackingSpec s;
  s.particles = kPackingParticles;
  return s;
}

std::string cache_dir() { return POWDEM_TEST_CACHE; }

const scene::Packing& packing() {
  static const scene::Packing p = io::load_or_make_packing(packing_spec(), cache_dir());
  return p;
}

nlohmann::json compact_spec_json(int samples, int particles, double final_density) {
  ::setenv("POWDEM_CACHE", cache_dir().c_str(), 1);
  return nlohmann::json{{"test", "compact"},
                        {"bond_state", "agglomerate"},
                        {"diameter", 1e-7},
                        {"particles", particles},
                        {"seed", kSeed},
                        {"sample", {{"packing_particles", kPackingParticles}}},
                        {"numerics", {{"curve_points", 50}}},
                        {"compact", {{"samples", samples}, {"final_density", final_density},
                                     {"numerics", {{"inertial_number", 4e-3}}}}}};
}

scene::CrushSpec crush_spec(scene::BondState state, double diameter, double strain_max) {
  scene::CrushSpec s;
  s.crush.strain_max = strain_max;
  s.name = "regression";
  s.bond_state = state;
  s.diameter = diameter;
  s.particles = 500;
  s.seed = kSeed;
  s.sample.packing_particles = kPackingParticles;
  s.sample.cache_dir = cache_dir();
  return s;
}

double end_stress(const scene::CrushResult& r, double fraction) {
  const std::size_t n = r.curve.size();
  const std::size_t k = std::max<std::size_t>(1, std::size_t(fraction * double(n)));
  double s = 0.0;
  for (std::size_t i = n - k; i < n; ++i) s += r.curve[i].stress;
  return s / double(k);
}

std::string summary(const std::string& name, const scene::CrushResult& r) {
  const double d_mean = r.preparation.sample.r.empty() ? 1.0 : scene::mean_diameter(r.preparation.sample);
  char b[768];
  std::snprintf(b, sizeof b,
                "[measured] %s: strength %.4g MPa at strain %.4f (first_drop %d), max %.4g MPa at %.4f, end %.4g MPa, "
                "behaviour %s, fragments %zu (largest %.3f), breaks tensile %d shear %d of %zu bonds, D %.4f, Z %.3f, "
                "rumpf %.4g MPa, max_energy_ratio %.3g, radius %.4g d (enclosing %.4g d), steps %lld, strain %.3f, "
                "wall %.2f s (prep %.2f s)",
                name.c_str(), r.strength * 1e-6, r.strain_at_strength, int(r.first_drop), r.max_stress * 1e-6,
                r.strain_at_max, end_stress(r) * 1e-6, std::string(analysis::to_string(r.behaviour)).c_str(),
                r.fragments.count_significant, r.fragments.largest_fraction, r.breaks_tensile, r.breaks_shear, r.bonds,
                r.relative_density, r.coordination, r.rumpf * 1e-6, r.max_energy_ratio, r.sample_radius / d_mean,
                r.sample_radius_max / d_mean, r.steps, r.strain_reached,
                r.wall_seconds, r.prep_seconds);
  std::printf("%s\n", b);
  std::fflush(stdout);
  return b;
}

scene::CrushResult run(const std::string& name, const scene::CrushSpec& spec) {
  auto r = scene::crush_replica(spec, packing());
  summary(name, r);
  return r;
}

}  // namespace powdem::regression
