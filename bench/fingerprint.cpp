// powdem-fingerprint: bit-level fingerprints of the engine on small scenes, to check that a
// refactoring changes no floating-point result (same hash = same bits). Not a test (the
// hashes change on purpose whenever the arithmetic does); compare before/after by hand:
//
//   powdem-fingerprint [--cache DIR] [--threads N]
//
// Scenes: a fresh periodic frictional packing (1000 particles), and from the 4000-particle
// packing of the cache: agglomerate preparation (relaxation without platens), agglomerate,
// aggregate (with breaks) and Hertz-only crushes through scene::crush. Each line: scene,
// FNV-1a hash of every double of the final state (positions, velocities, spins, forces,
// torques, platen forces, curve), and a few readable numbers.
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>
#include <CLI/CLI.hpp>
#include <omp.h>
#include "powdem/io/packing_cache.hpp"
#include "powdem/scene/crush.hpp"

using namespace powdem;

namespace {
struct Hash {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t k = 0; k < n; ++k) { h ^= c[k]; h *= 1099511628211ull; }
  }
  void add(double x) { bytes(&x, sizeof x); }
  void add(const dem::Vec3& v) { add(v.x()); add(v.y()); add(v.z()); }
  template <class T>
  void add(const std::vector<T>& v) { for (const auto& x : v) add(x); }
};

void print(const char* name, const Hash& h, const std::string& extra) {
  std::printf("%-28s %016llx  %s\n", name, (unsigned long long)h.h, extra.c_str());
  std::fflush(stdout);
}

void crush_case(const char* name, scene::CrushSpec spec, const scene::Packing& packing) {
  Hash h;
  scene::CrushObserver obs;
  spec.crush.snapshot_strains = {spec.crush.strain_max};
  obs.snapshot = [&](double, const dem::System& sys) {
    const auto& p = sys.particles();
    h.add(p.x); h.add(p.v); h.add(p.w); h.add(p.f); h.add(p.t);
    for (const auto& pl : sys.platens()) { h.add(pl.force); h.add(pl.point); }
    const auto e = sys.energies();
    h.add(e.kinetic); h.add(e.elastic);
    for (const auto& b : sys.break_log()) { h.add(double(b.a)); h.add(double(b.b)); h.add(double(b.step)); h.add(b.position); }
  };
  const auto r = scene::crush_replica(spec, packing, obs);
  for (const auto& pt : r.curve) { h.add(pt.stress); h.add(pt.coordination); h.add(pt.energy_ratio); h.add(pt.max_overlap); }
  h.add(r.time_step);
  char b[256];
  std::snprintf(b, sizeof b, "dt %a strength %.9g steps %lld breaks %d/%d", r.time_step, r.strength, r.steps,
                r.breaks_tensile, r.breaks_shear);
  print(name, h, b);
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"powdem-fingerprint: bit-level hashes of small engine scenes"};
  std::string cache = "build/release/test-cache";
  int threads = 1;
  bool adaptive = false;
  app.add_option("--cache", cache, "packing cache with the 4000-particle packing")->capture_default_str();
  app.add_option("--threads", threads, "OpenMP threads")->capture_default_str();
  app.add_flag("--adaptive", adaptive, "let the engine use fewer threads when faster (default: exactly --threads)");
  CLI11_PARSE(app, argc, argv);
  omp_set_num_threads(threads);
  dem::set_default_thread_policy({adaptive});

  {  // periodic cell, friction, set_box, virial stress
    scene::PackingSpec ps;
    ps.particles = 1000;
    ps.seed = 5;
    const auto pk = scene::make_packing(ps);
    Hash h;
    h.add(pk.x); h.add(pk.r); h.add(pk.L);
    char b[128];
    std::snprintf(b, sizeof b, "fraction %.9g steps %lld", pk.fraction, pk.steps);
    print("packing-1000", h, b);
  }
  scene::PackingSpec ps;
  ps.particles = 4000;
  const auto packing = io::load_or_make_packing(ps, cache);
  {
    scene::CrushSpec spec;
    const auto s = scene::cut_sample(packing, 500, 1, 100e-9);
    const auto prep = scene::prepare_agglomerate(s, spec.material, spec.numerics);
    Hash h;
    h.add(prep.sample.x);
    char b[128];
    std::snprintf(b, sizeof b, "relax steps %lld ratio %.9g", prep.relax_steps, prep.relax_ratio);
    print("prepare-agglomerate-500", h, b);
  }
  scene::CrushSpec base;
  base.particles = 500;
  base.seed = 1;
  base.sample.packing_particles = 4000;
  base.sample.cache_dir = cache;
  base.numerics.curve_points = 50;
  {
    auto spec = base;
    spec.crush.strain_max = 0.01;
    crush_case("crush-agglomerate-100nm", spec, packing);
  }
  {
    auto spec = base;
    spec.bond_state = scene::BondState::Aggregate;
    spec.crush.strain_max = 0.015;
    crush_case("crush-aggregate-100nm", spec, packing);
  }
  {
    auto spec = base;
    spec.bond_state = scene::BondState::Aggregate;
    spec.diameter = 10e-9;
    spec.crush.strain_max = 0.01;
    spec.crush.numerics.loading_rate *= 8;
    crush_case("crush-aggregate-10nm-fast", spec, packing);
  }
  {
    auto spec = base;
    spec.material.gamma = 0.0;
    spec.material.mu = 0.0;
    spec.numerics.rotations = false;
    spec.crush.strain_max = 0.01;
    crush_case("crush-repulsive-100nm", spec, packing);
  }
  return 0;
}
