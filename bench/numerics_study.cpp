// powdem-numerics-study: speed against error of the crushing test (docs/NUMERICS.md).
//
//   powdem-numerics-study --out docs [--quick] [--reuse] [--seeds 1,2,3] [--repeats 3]
//                         [--packing-particles 20000] [--cache DIR] [--only NAME,...]
//                         [--cases NAME,...] [--strain-agglomerate 0.15] [--strain-aggregate 0.1]
//
// For 500-particle agglomerates and aggregates at 2R = 10 nm and 100 nm (replicas cut from
// the cached periodic packing with scene::crush_replica), every numerics variant below is run
// and its strength compared with the converged reference of the same replica (same seed):
// 1/4 loading rate, 1/4 dt_safety, mass_scaling 1. The error of a variant is
// |strength(seed, knobs) - strength(seed, reference)| / strength(seed, reference), so the
// physical scatter between seeds never enters it. Cost: crushing particle-steps (steps x
// particles, deterministic), the preparation particle-steps, and wall times (noisy; run
// with OMP_NUM_THREADS=1).
//
// Writes <out>/numerics-runs.csv (one row per run), <out>/numerics-table.csv (one row per
// variant: cost and error over all replicas) and <out>/numerics-error-cost.png (gnuplot,
// log-log), and prints the table (Markdown), the Pareto front (cost against rms error) and
// the cheapest variants with an rms error below 1 % and 5 %. The "perturbation" variants
// change dt_safety by 0.1 %, which changes no physics: their error is the chaotic floor of a
// single replica, below which no setting can be told apart from the reference.
// --quick: seed 1, the two 100 nm cases, a few variants, files named numerics-quick-*.
// --reuse: keep the rows of an existing runs file whose case, seed and knobs match.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>
#include <CLI/CLI.hpp>
#include <omp.h>
#include <unistd.h>
#include "powdem/io/packing_cache.hpp"
#include "powdem/scene/crush.hpp"

using namespace powdem;
namespace fs = std::filesystem;

namespace {

struct Case {
  std::string name;
  scene::BondState bond;
  double diameter;
  double strain_max;
  double max_overlap;  // guard (Numerics::max_overlap) used for this case
};

// All knobs of a crushing run in one flat value: the shared numerics and the crush block's.
struct Knobs : scene::Numerics, scene::CrushNumerics {};

struct Variant {
  std::string name, group;
  Knobs n;
  bool key = false;  // run on every seed (others: first seed only)
};

struct Row {
  std::string case_name, variant, group, knobs;
  unsigned long long seed = 0;
  int repeat = 0;
  bool ok = false;
  double strength = 0, strain_at_strength = 0, max_stress = 0, max_energy_ratio = 0, strain_reached = 0;
  bool quasi_static = false, first_drop = false;
  std::string behaviour;
  long long steps = 0, relax_steps = 0, particles = 0;
  double wall = 0, prep_wall = 0, time_step = 0;
};

std::string fmt(double v) {
  char b[64];
  std::snprintf(b, sizeof b, "%.8g", v);
  return b;
}

std::string g_packing_key;  // part of every row's knobs: rows of another packing are never reused

std::string knobs_of(const Knobs& n, double strain_max, double max_overlap) {
  std::ostringstream s;
  s << "lr=" << fmt(n.loading_rate) << ";dt=" << fmt(n.dt_safety) << ";ms=" << fmt(n.mass_scaling)
    << ";skin=" << fmt(n.skin) << ";damp=" << fmt(n.damping) << ";boost=" << fmt(n.adaptive_boost)
    << ";ert=" << fmt(n.energy_ratio_target) << ";stop=" << (n.stop_at_strength ? 1 : 0) << ";smax=" << fmt(strain_max)
    << ";mo=" << fmt(max_overlap) << ";pk=" << g_packing_key;
  return s.str();
}

const char* kRunsHeader =
    "case,seed,variant,group,repeat,ok,strength_Pa,strain_at_strength,max_stress_Pa,behaviour,first_drop,"
    "quasi_static,max_energy_ratio,strain_reached,steps,relax_steps,particles,crush_particle_steps,"
    "prep_particle_steps,wall_s,prep_wall_s,time_step_s,knobs";

std::string to_csv(const Row& r) {
  std::ostringstream s;
  s << r.case_name << ',' << r.seed << ',' << r.variant << ',' << r.group << ',' << r.repeat << ',' << (r.ok ? 1 : 0) << ','
    << fmt(r.strength) << ',' << fmt(r.strain_at_strength) << ',' << fmt(r.max_stress) << ',' << r.behaviour << ','
    << (r.first_drop ? 1 : 0) << ',' << (r.quasi_static ? 1 : 0) << ',' << fmt(r.max_energy_ratio) << ','
    << fmt(r.strain_reached) << ',' << r.steps << ',' << r.relax_steps << ',' << r.particles << ','
    << r.steps * r.particles << ',' << r.relax_steps * r.particles << ',' << fmt(r.wall) << ',' << fmt(r.prep_wall)
    << ',' << fmt(r.time_step) << ',' << r.knobs;
  return s.str();
}

bool from_csv(const std::string& line, Row& r) {
  std::vector<std::string> f;
  std::stringstream ss(line);
  std::string x;
  while (std::getline(ss, x, ',')) f.push_back(x);
  if (f.size() != 23 || f[0] == "case") return false;
  try {
    r.case_name = f[0];
    r.seed = std::stoull(f[1]);
    r.variant = f[2];
    r.group = f[3];
    r.repeat = std::stoi(f[4]);
    r.ok = f[5] == "1";
    r.strength = std::stod(f[6]);
    r.strain_at_strength = std::stod(f[7]);
    r.max_stress = std::stod(f[8]);
    r.behaviour = f[9];
    r.first_drop = f[10] == "1";
    r.quasi_static = f[11] == "1";
    r.max_energy_ratio = std::stod(f[12]);
    r.strain_reached = std::stod(f[13]);
    r.steps = std::stoll(f[14]);
    r.relax_steps = std::stoll(f[15]);
    r.particles = std::stoll(f[16]);
    r.wall = std::stod(f[19]);
    r.prep_wall = std::stod(f[20]);
    r.time_step = std::stod(f[21]);
    r.knobs = f[22];
  } catch (const std::exception&) {
    return false;
  }
  return true;
}

std::string row_key(const std::string& c, unsigned long long seed, const std::string& knobs, int repeat) {
  return c + "|" + std::to_string(seed) + "|" + knobs + "|" + std::to_string(repeat);
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t m = v.size() / 2;
  return v.size() % 2 ? v[m] : 0.5 * (v[m - 1] + v[m]);
}

// The variants: one factor at a time around the base (the defaults before this study:
// loading_rate 2e-5, dt_safety 0.2, mass_scaling 1, skin 0.1, damping 0.05, constant speed),
// plus combinations. The reference is fixed at 1/4 loading rate and 1/4 dt_safety of that
// base (= the "reference" preset of the base), so that results stay comparable when the
// presets change; the current "default" and "fast" presets are run too (rows with the same
// knobs are computed once with --reuse).
std::vector<Variant> make_variants(bool quick) {
  Knobs base;
  base.loading_rate = 2e-5;
  base.dt_safety = 0.2;
  base.mass_scaling = 1.0;
  base.skin = 0.1;
  base.damping = 0.05;
  base.adaptive_boost = 1.0;
  base.energy_ratio_target = 1e-3;
  base.stop_at_strength = false;
  std::vector<Variant> v;
  auto add = [&](std::string name, std::string group, auto&& edit, bool key = false) {
    Knobs n = base;
    edit(n);
    v.push_back({std::move(name), std::move(group), n, key});
  };
  add("reference", "reference", [](auto& n) { n.loading_rate = 5e-6; n.dt_safety = 0.05; }, true);
  Knobs def, fast;
  scene::apply_preset(def, "default");
  scene::apply_crush_preset(def, "default");
  scene::apply_preset(fast, "fast");
  scene::apply_crush_preset(fast, "fast");
  v.push_back({"default", "preset", def, true});
  v.push_back({"fast", "preset", fast, true});
  add("base", "base", [](auto&) {}, true);
  if (quick) {
    add("mass=100", "mass_scaling", [](auto& n) { n.mass_scaling = 100; });
    add("stop", "stop_at_strength", [](auto& n) { n.stop_at_strength = true; });
    add("base_dt+0.1%", "perturbation", [](auto& n) { n.dt_safety = 0.2002; });
    return v;
  }
  for (double lr : {1e-5, 4e-5, 1e-4, 2e-4})
    add("lr=" + fmt(lr), "loading_rate", [&](auto& n) { n.loading_rate = lr; });
  for (double dt : {0.1, 0.3, 0.4, 0.5})
    add("dt=" + fmt(dt), "dt_safety", [&](auto& n) { n.dt_safety = dt; }, dt == 0.3 || dt == 0.4);
  add("mass=100", "mass_scaling", [](auto& n) { n.mass_scaling = 100; });
  for (double sk : {0.05})
    add("skin=" + fmt(sk), "skin", [&](auto& n) { n.skin = sk; });
  for (double dm : {0.02, 0.2})
    add("damp=" + fmt(dm), "damping", [&](auto& n) { n.damping = dm; });
  add("boost4_t1e-2", "adaptive", [](auto& n) { n.adaptive_boost = 4; n.energy_ratio_target = 1e-2; });
  add("boost4_t1e-1", "adaptive", [](auto& n) { n.adaptive_boost = 4; n.energy_ratio_target = 1e-1; });
  add("stop", "stop_at_strength", [](auto& n) { n.stop_at_strength = true; });
  // Combinations: slow loading with a large step, adaptive speed-up, early stop.
  add("lr5e-6_dt0.4", "combo", [](auto& n) { n.loading_rate = 5e-6; n.dt_safety = 0.4; });
  add("lr1e-5_dt0.4", "combo", [](auto& n) { n.loading_rate = 1e-5; n.dt_safety = 0.4; }, true);
  // Sensitivity floor: a 0.1 % change of the step, which changes no physics, only the
  // rounding of the trajectory. Its "error" is the chaotic scatter of one replica.
  add("base_dt+0.1%", "perturbation", [](auto& n) { n.dt_safety = 0.2002; }, true);
  add("lr5e-6_dt0.4+0.1%", "perturbation", [](auto& n) { n.loading_rate = 5e-6; n.dt_safety = 0.4004; });
  add("lr4e-5_dt0.4", "combo", [](auto& n) { n.loading_rate = 4e-5; n.dt_safety = 0.4; }, true);
  add("lr4e-5_dt0.3", "combo", [](auto& n) { n.loading_rate = 4e-5; n.dt_safety = 0.3; }, true);
  add("lr1e-5_dt0.4+0.1%", "perturbation", [](auto& n) { n.loading_rate = 1e-5; n.dt_safety = 0.4004; }, true);
  add("reference+0.1%", "perturbation", [](auto& n) { n.loading_rate = 5e-6; n.dt_safety = 0.05005; });
  add("lr5e-6_dt0.4_stop", "combo", [](auto& n) { n.loading_rate = 5e-6; n.dt_safety = 0.4; n.stop_at_strength = true; });
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"powdem-numerics-study: strength error against cost of the crushing numerics"};
  std::string out = "docs", cache, seeds_s = "1,2,3", only_s;
  int packing_particles = 20000, repeats = 3;
  bool quick = false, reuse = false, no_plot = false;
  double smax_agglo = 0.15, smax_aggr = 0.10;
  app.add_option("--out", out, "output folder")->capture_default_str();
  app.add_flag("--quick", quick, "seed 1, 100 nm cases, few variants (files numerics-quick-*)");
  app.add_flag("--reuse", reuse, "reuse matching rows of the existing runs file");
  app.add_option("--seeds", seeds_s, "seeds of the key variants (others: the first)")->capture_default_str();
  app.add_option("--repeats", repeats, "timing repeats of the chosen variants (100 nm agglomerate)")->capture_default_str();
  app.add_option("--packing-particles", packing_particles, "packing the samples are cut from")->capture_default_str();
  app.add_option("--cache", cache, "packing cache folder");
  app.add_option("--only", only_s, "comma-separated variant names to run (reference always)");
  app.add_option("--strain-agglomerate", smax_agglo, "strain_max of agglomerates")->capture_default_str();
  app.add_option("--strain-aggregate", smax_aggr, "strain_max of aggregates")->capture_default_str();
  app.add_flag("--no-plot", no_plot, "skip gnuplot");
  std::string cases_s;
  double mo_10nm = 0.5;
  app.add_option("--cases", cases_s, "comma-separated case names to run (default: all)");
  app.add_option("--max-overlap-10nm", mo_10nm, "overlap guard of the 10 nm cases (0.25 stops them)")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  omp_set_num_threads(1);

  std::vector<unsigned long long> seeds;
  {
    std::stringstream ss(seeds_s);
    std::string x;
    while (std::getline(ss, x, ',')) seeds.push_back(std::stoull(x));
  }
  if (quick) seeds = {1};
  std::set<std::string> only;
  {
    std::stringstream ss(only_s);
    std::string x;
    while (std::getline(ss, x, ',')) only.insert(x);
  }
  const double mo = scene::Numerics{}.max_overlap;
  std::vector<Case> cases = {{"agglomerate-100nm", scene::BondState::Agglomerate, 100e-9, smax_agglo, mo},
                             {"aggregate-100nm", scene::BondState::Aggregate, 100e-9, smax_aggr, mo},
                             {"agglomerate-10nm", scene::BondState::Agglomerate, 10e-9, smax_agglo, mo_10nm},
                             {"aggregate-10nm", scene::BondState::Aggregate, 10e-9, smax_aggr, mo_10nm}};
  if (quick) cases = {cases[0], cases[1]};
  const std::vector<Case> all_cases = cases;  // summarised (rows of earlier runs included)
  if (!cases_s.empty()) {
    std::vector<Case> keep;
    for (const auto& c : cases)
      if (("," + cases_s + ",").find("," + c.name + ",") != std::string::npos) keep.push_back(c);
    cases = keep;
  }
  if (cases.empty()) { std::fprintf(stderr, "powdem-numerics-study: no case selected\n"); return 1; }
  const auto variants = make_variants(quick);

  fs::create_directories(out);
  const std::string prefix = out + (quick ? "/numerics-quick-" : "/numerics-");
  const std::string runs_path = prefix + "runs.csv", table_path = prefix + "table.csv", png_path = prefix + "error-cost.png";

  std::map<std::string, Row> old;
  if (reuse) {
    std::ifstream in(runs_path);
    std::string line;
    Row r;
    while (std::getline(in, line))
      if (from_csv(line, r)) old[row_key(r.case_name, r.seed, r.knobs, r.repeat)] = r;
    std::printf("reusing up to %zu rows of %s\n", old.size(), runs_path.c_str());
  }

  scene::Packing packing;
  try {
    scene::PackingSpec ps;
    ps.particles = packing_particles;
    bool made = false;
    packing = io::load_or_make_packing(ps, cache, &made);
    g_packing_key = scene::packing_key(ps);
    std::printf("packing: %d particles (%s), fraction %.3f\n", packing_particles, made ? "made" : "cached", packing.fraction);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "powdem-numerics-study: %s\n", e.what());
    return 1;
  }

  std::vector<Row> rows;
  std::map<std::string, Row> now;  // rows of this run, by key
  std::ofstream runs_out(runs_path + ".tmp");
  runs_out << kRunsHeader << '\n';
  auto run = [&](const Case& c, unsigned long long seed, const Variant& v, int repeat) -> const Row& {
    const std::string knobs = knobs_of(v.n, c.strain_max, c.max_overlap);
    const std::string key = row_key(c.name, seed, knobs, repeat);
    const Row* prev = nullptr;  // an earlier file's row, or one of this run under another name
    if (const auto it = old.find(key); it != old.end()) prev = &it->second;
    else if (const auto jt = now.find(key); jt != now.end()) prev = &jt->second;
    const bool reused = prev != nullptr;
    Row r;
    if (reused) {
      r = *prev;
      r.variant = v.name;
      r.group = v.group;
    } else {
      scene::CrushSpec spec;
      spec.bond_state = c.bond;
      spec.diameter = c.diameter;
      spec.particles = 500;
      spec.seed = seed;
      spec.crush.strain_max = c.strain_max;
      spec.numerics = static_cast<const scene::Numerics&>(v.n);
      spec.crush.numerics = static_cast<const scene::CrushNumerics&>(v.n);
      spec.numerics.max_overlap = c.max_overlap;
      r.case_name = c.name;
      r.seed = seed;
      r.variant = v.name;
      r.group = v.group;
      r.repeat = repeat;
      r.knobs = knobs;
      r.particles = spec.particles;
      try {
        const auto res = scene::crush_replica(spec, packing);
        r.ok = true;
        r.strength = res.strength;
        r.strain_at_strength = res.strain_at_strength;
        r.max_stress = res.max_stress;
        r.behaviour = std::string(analysis::to_string(res.behaviour));
        r.first_drop = res.first_drop;
        r.quasi_static = res.quasi_static;
        r.max_energy_ratio = res.max_energy_ratio;
        r.strain_reached = res.strain_reached;
        r.steps = res.steps;
        r.relax_steps = res.preparation.relax_steps;
        r.particles = static_cast<long long>(res.preparation.sample.x.size());
        r.wall = res.wall_seconds;
        r.prep_wall = res.prep_seconds;
        r.time_step = res.time_step;
      } catch (const std::exception& e) {
        r.ok = false;
        r.behaviour = "failed";
        std::fprintf(stderr, "  %s seed %llu %s: %s\n", c.name.c_str(), seed, v.name.c_str(), e.what());
      }
    }
    std::printf("%-18s seed %llu %-14s rep %d: strength %.5g Pa at %.4f  steps %lld  E_k/E_el %.2g  %.2f s%s\n",
                c.name.c_str(), seed, v.name.c_str(), repeat, r.strength, r.strain_at_strength, r.steps,
                r.max_energy_ratio, r.wall, reused ? " (reused)" : "");
    now[key] = r;
    std::fflush(stdout);
    rows.push_back(r);
    runs_out << to_csv(r) << '\n';
    runs_out.flush();
    return rows.back();
  };

  for (const auto& c : cases)
    for (std::size_t si = 0; si < seeds.size(); ++si)
      for (const auto& v : variants) {
        if (si > 0 && !v.key) continue;
        if (!only.empty() && v.name != "reference" && !only.count(v.name)) continue;
        run(c, seeds[si], v, 0);
      }

  // Rows of the earlier runs file that this run did not redo are kept (e.g. other cases).
  {
    std::set<std::string> done;
    for (const auto& r : rows) done.insert(row_key(r.case_name, r.seed, r.knobs, r.repeat));
    for (const auto& [k, r] : old)
      if (!done.count(k)) rows.push_back(r);
    // One row per key (a run reused under another variant name appears once).
    std::set<std::string> seen;
    std::vector<Row> unique;
    for (const auto& r : rows)
      if (seen.insert(row_key(r.case_name, r.seed, r.knobs, r.repeat)).second) unique.push_back(r);
    rows = std::move(unique);
  }
  auto knobs_for = [&](const Variant& v, const std::string& case_name) -> std::string {
    for (const auto& c : all_cases)
      if (c.name == case_name) return knobs_of(v.n, c.strain_max, c.max_overlap);
    return {};
  };
  auto is_variant = [&](const Row& r, const Variant& v) { return r.knobs == knobs_for(v, r.case_name); };

  // Errors against the reference of the same case and seed.
  std::map<std::string, double> ref;  // case|seed -> strength
  for (const auto& r : rows)
    if (is_variant(r, variants[0]) && r.repeat == 0 && r.ok) ref[r.case_name + "|" + std::to_string(r.seed)] = r.strength;
  struct Summary {
    const Variant* v = nullptr;
    int n = 0, failed = 0, not_qs = 0;
    double err_max = 0, err_mean = 0, err_rms = 0, bias = 0, psteps = 0, prep_psteps = 0, er_max = 0;
    std::map<std::string, double> err_case;  // max over seeds, per case
    std::vector<double> wall_agglo100;
  };
  std::vector<Summary> sums;
  for (const auto& v : variants) {
    Summary s;
    s.v = &v;
    for (const auto& r : rows) {
      if (r.repeat != 0 || !is_variant(r, v)) continue;
      const auto it = ref.find(r.case_name + "|" + std::to_string(r.seed));
      if (it == ref.end()) continue;  // no reference for this replica: not counted
      if (!r.ok) { ++s.failed; continue; }
      const double e = std::abs(r.strength - it->second) / it->second;
      ++s.n;
      s.err_max = std::max(s.err_max, e);
      s.err_mean += e;
      s.err_rms += e * e;
      s.bias += (r.strength - it->second) / it->second;
      s.err_case[r.case_name] = std::max(s.err_case[r.case_name], e);
      s.psteps += double(r.steps * r.particles);
      s.prep_psteps += double(r.relax_steps * r.particles);
      s.er_max = std::max(s.er_max, r.max_energy_ratio);
      if (!r.quasi_static) ++s.not_qs;
    }
    if (s.n == 0) continue;
    s.err_mean /= s.n;
    s.bias /= s.n;
    s.err_rms = std::sqrt(s.err_rms / s.n);
    s.psteps /= s.n;
    s.prep_psteps /= s.n;
    sums.push_back(s);
  }

  // Timing repeats on the 100 nm agglomerate, seed 1: default, fast, and the cheapest
  // variants below 1 % and 5 % error (the candidates for the presets).
  auto cheapest_below = [&](double tol) -> const Summary* {
    const Summary* best = nullptr;
    for (const auto& s : sums)
      if (s.failed == 0 && s.n >= 3 && s.err_rms < tol && s.v->name != "reference" && (!best || s.psteps < best->psteps))
        best = &s;
    return best;
  };
  const Summary* c1 = cheapest_below(0.01);
  const Summary* c5 = cheapest_below(0.05);
  std::set<std::string> timed = {"default", "fast"};
  if (c1) timed.insert(c1->v->name);
  if (c5) timed.insert(c5->v->name);
  for (const auto& v : variants)
    if (timed.count(v.name) && all_cases[0].name == cases[0].name)
      for (int rep = 1; rep < repeats; ++rep) run(cases[0], seeds[0], v, rep);
  runs_out.close();
  fs::remove(runs_path + ".tmp");
  {
    std::ofstream f(runs_path);
    f << kRunsHeader << '\n';
    std::set<std::string> written;
    for (const auto& r : rows)
      if (written.insert(row_key(r.case_name, r.seed, r.knobs, r.repeat)).second) f << to_csv(r) << '\n';
  }

  for (auto& s : sums) {
    std::set<int> reps;
    for (const auto& r : rows)
      if (r.ok && r.case_name == all_cases[0].name && r.seed == seeds[0] && is_variant(r, *s.v) && reps.insert(r.repeat).second)
        s.wall_agglo100.push_back(r.wall + r.prep_wall);
  }

  // Pareto front: no other variant is both cheaper (crushing particle-steps) and more exact.
  std::vector<const Summary*> front;
  for (const auto& s : sums) {
    if (s.failed) continue;
    bool dominated = false;
    for (const auto& o : sums)
      if (&o != &s && !o.failed && o.psteps <= s.psteps && o.err_rms <= s.err_rms &&
          (o.psteps < s.psteps || o.err_rms < s.err_rms))
        dominated = true;
    if (!dominated) front.push_back(&s);
  }
  std::sort(front.begin(), front.end(), [](auto a, auto b) { return a->psteps < b->psteps; });
  auto on_front = [&](const Summary& s) { return std::find(front.begin(), front.end(), &s) != front.end(); };

  {
    std::ofstream t(table_path);
    t << "variant,group,replicas,failed,crush_particle_steps,prep_particle_steps,cost_vs_default,err_max_pct,err_mean_pct,err_rms_pct,signed_mean_pct";
    for (const auto& c : all_cases) t << ",err_" << c.name << "_pct";
    t << ",max_energy_ratio,not_quasi_static,wall_agglo100_median_s,wall_agglo100_runs,on_front,knobs\n";
    double def_ps = 1.0;
    for (const auto& s : sums)
      if (s.v->name == "default") def_ps = s.psteps;
    for (const auto& s : sums) {
      t << s.v->name << ',' << s.v->group << ',' << s.n << ',' << s.failed << ',' << fmt(s.psteps) << ','
        << fmt(s.prep_psteps) << ',' << fmt(s.psteps / def_ps) << ',' << fmt(100 * s.err_max) << ','
        << fmt(100 * s.err_mean) << ',' << fmt(100 * s.err_rms) << ',' << fmt(100 * s.bias);
      for (const auto& c : all_cases) {
        const auto it = s.err_case.find(c.name);
        t << ',' << (it == s.err_case.end() ? std::string("") : fmt(100 * it->second));
      }
      t << ',' << fmt(s.er_max) << ',' << s.not_qs << ',' << fmt(median(s.wall_agglo100)) << ','
        << s.wall_agglo100.size() << ',' << (on_front(s) ? 1 : 0) << ',' << knobs_of(s.v->n, 0, 0) << '\n';
    }
  }

  // The table as Markdown (docs/NUMERICS.md).
  {
    double def_ps = 1.0;
    for (const auto& s : sums)
      if (s.v->name == "base") def_ps = s.psteps;
    std::printf("\n| variant | group | replicas | crush particle-steps | cost / base | error max %% | rms %% | signed mean %% |");
    for (const auto& c : all_cases) std::printf(" %s max %% |", c.name.c_str());
    std::printf(" max E_k/E_el | failed | front |\n|---|---|---|---|---|---|---|---|");
    for (std::size_t i = 0; i < all_cases.size(); ++i) std::printf("---|");
    std::printf("---|---|---|\n");
    for (const auto& s : sums) {
      std::printf("| %s | %s | %d | %.3g | %.3g | %.2f | %.2f | %+.2f |", s.v->name.c_str(), s.v->group.c_str(), s.n,
                  s.psteps, s.psteps / def_ps, 100 * s.err_max, 100 * s.err_rms, 100 * s.bias);
      for (const auto& c : all_cases) {
        const auto it = s.err_case.find(c.name);
        if (it == s.err_case.end()) std::printf(" - |");
        else std::printf(" %.2f |", 100 * it->second);
      }
      std::printf(" %.2g | %d | %s |\n", s.er_max, s.failed, on_front(s) ? "yes" : "");
    }
  }
  std::printf("\n%-16s %12s %9s %9s %8s %10s\n", "front: variant", "p-steps", "err max%", "err rms%", "E_k/E_el", "wall(100nm agglo, median)");
  for (const auto* s : front)
    std::printf("%-16s %12.4g %9.3f %9.3f %8.2g %8.2f s\n", s->v->name.c_str(), s->psteps, 100 * s->err_max,
                100 * s->err_rms, s->er_max, median(s->wall_agglo100));
  std::printf("cheapest with rms error below 1 %% (>= 3 replicas): %s\n", c1 ? c1->v->name.c_str() : "none");
  std::printf("cheapest with rms error below 5 %% (>= 3 replicas): %s\n", c5 ? c5->v->name.c_str() : "none");
  std::printf("wrote %s, %s\n", runs_path.c_str(), table_path.c_str());

  // The chaotic floor: rms error of the perturbation variants (same knobs as a base variant
  // but for a 0.1 % longer step), pooled.
  double floor_rms = 0.0;
  {
    double sq = 0.0;
    int n = 0;
    for (const auto& s : sums)
      if (s.v->group == "perturbation") { sq += s.err_rms * s.err_rms * s.n; n += s.n; }
    floor_rms = n ? std::sqrt(sq / n) : 1e-4;
    std::printf("chaotic floor: rms %.2f %% over %d perturbed replicas\n", 100 * floor_rms, n);
  }
  if (!no_plot) {
    // gnuplot: error (max over replicas, floored at 1e-4 %) against crushing particle-steps.
    const fs::path tmp = fs::temp_directory_path() / ("powdem-numerics-" + std::to_string(::getpid()));
    fs::create_directories(tmp);
    {
      std::ofstream dat(tmp / "all.dat"), fr(tmp / "front.dat");
      for (const auto& s : sums)
        if (!s.failed && s.v->name != "reference")
          dat << fmt(s.psteps) << ' ' << fmt(std::max(1e-2, 100 * s.err_rms)) << ' ' << s.v->name << "(" << s.n << ")\n";
      for (const auto* s : front)
        if (s->v->name != "reference") fr << fmt(s->psteps) << ' ' << fmt(std::max(1e-2, 100 * s->err_rms)) << '\n';
      std::ofstream gp(tmp / "plot.gp");
      char floor_txt[32];
      std::snprintf(floor_txt, sizeof floor_txt, "%.1f", 100 * floor_rms);
    gp << "set terminal pngcairo noenhanced size 1100,750 font ',10'\n"
         << "set output '" << fs::absolute(png_path).string() << "'\n"
         << "set logscale xy\nset grid\nset yrange [0.5:300]\n"
         << "set xlabel 'cost: crushing particle-steps per 500-particle replica'\n"
         << "set ylabel 'strength error vs reference of the same replica, rms over replicas (%)'\n"
         << "set key top right\n"
         << "set title 'powdem crushing numerics: error against cost (" << all_cases.size() << " cases, seeds " << seeds_s
         << ")'\n"
         << "set arrow from graph 0, first 1 to graph 1, first 1 nohead dt 2 lc rgb 'dark-green'\n"
         << "set arrow from graph 0, first 5 to graph 1, first 5 nohead dt 2 lc rgb 'orange'\n"
         << "set label 'chaotic floor (rms of 0.1 %-dt perturbations): " << floor_txt << " %' at graph 0.02, first "
         << fmt(100 * floor_rms * 1.25) << " tc rgb 'purple'\n"
         << "set arrow from graph 0, first " << fmt(100 * floor_rms) << " to graph 1, first " << fmt(100 * floor_rms)
         << " nohead lw 2 lc rgb 'purple'\n"
         << "plot '" << (tmp / "all.dat").string() << "' u 1:2 w p pt 7 ps 1.2 lc rgb 'blue' t 'variants', \\\n"
         << "     '' u 1:2:3 w labels offset 0.6,0.6 left font ',8' notitle, \\\n"
         << "     '" << (tmp / "front.dat").string() << "' u 1:2 w lp lw 2 pt 6 ps 2 lc rgb 'red' t 'Pareto front'\n";
    }
    const std::string cmd = "gnuplot '" + (tmp / "plot.gp").string() + "'";
    if (std::system(cmd.c_str()) != 0) std::fprintf(stderr, "powdem-numerics-study: gnuplot failed\n");
    else std::printf("wrote %s\n", png_path.c_str());
    fs::remove_all(tmp);
  }
  return 0;
}
