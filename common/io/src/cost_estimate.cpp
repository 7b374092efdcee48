// A replica's cost from its spec (cost_estimate.hpp; docs/SERVICE.md, "Budgets"). The step
// counts follow the scenes' loops (common/scene: crush.cpp, compact.cpp, compact_pack.cpp,
// sample.cpp), the contact time the engine's System::contact_time; neither is linked here:
// the coordinator stays engine-free, and tests/unit/test_cost_estimate.cpp holds the two
// together (the preset table and the step counts of real runs).
#include "powdem/io/cost_estimate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include "powdem/analysis/rumpf.hpp"
#include "powdem/io/spec.hpp"

namespace powdem::io {

using nlohmann::json;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The presets' departures from the default preset (common/scene: spec_core.cpp,
// crush_spec.cpp, compact_spec.cpp; docs/SERVICE.md, Job spec). The test
// CostEstimate.PresetTableEqualsTheRunnersLayering compares it with the runner's parsing.
struct PresetValue {
  const char* preset;
  const char* pointer;
  double value;
};
constexpr PresetValue kPresets[] = {
    {"reference", "/numerics/dt_safety", 0.075},
    {"fast", "/crush/numerics/loading_rate", 4e-5},
    {"fast", "/crush/numerics/adaptive_boost", 1.0},
    {"reference", "/crush/numerics/loading_rate", 5e-6},
    {"reference", "/crush/numerics/adaptive_boost", 1.0},
    {"fast", "/compact/numerics/inertial_number", 4e-3},
    {"fast", "/compact/numerics/pack_rate", 4e-4},
    {"reference", "/compact/numerics/inertial_number", 5e-4},
    {"reference", "/compact/numerics/pack_rate", 1e-4},
};

// Typical prepared samples (measured on 200-particle cuts of the 2000 and 20000 packings,
// 10 and 100 nm, both bond states): relative density 0.62-0.66, coordination 4.3-5.2.
// Used only for the Rumpf strength that sets the rate at a given inertial number.
constexpr double kTypicalDensity = 0.63;
constexpr double kTypicalCoordination = 4.7;
// The agglomerate relaxation (scene::prepare_agglomerate): until the kinetic energy is below
// 1e-4 of the elastic one, at most 500 blocks of 200 steps; measured 600-3400 steps at
// dt_safety 0.3 (10-100 nm), i.e. about 1000 contact times.
constexpr double kRelaxContactTimes = 1000.0;
constexpr double kRelaxMaxSteps = 100000.0;
// Memory (measured max RSS of `powdem sim`, aggregates, 100-10000 particles: 10.8-22.7 MB,
// about 1.3 kB per particle over a 9 MB base): 2 kB per simulated particle, 72 bytes per
// particle of the packing the sample is cut from (positions, radii, the cut's distance
// table), a 32 MiB base; a packing that is not cached yet is built by a DEM run of its own
// particles (2 kB each) before the replica.
constexpr double kBaseBytes = 32.0 * 1024 * 1024;
constexpr double kBytesPerParticle = 2048.0;
constexpr double kBytesPerPackingParticle = 72.0;
// The radii of a cut sample spread +-5 % (scene::PackingSpec::spread).
constexpr double kSpread = 0.05;

class Fields {
 public:
  explicit Fields(const json& spec) : given_(spec), full_(with_all_defaults(spec)) {
    preset_ = full_.at("numerics").at("preset").get<std::string>();
  }
  // The value the runner uses: the spec's own, else the preset's, else the schema default.
  double number(const std::string& pointer) const {
    const json::json_pointer p(pointer);
    if (given_.contains(p) && given_[p].is_number()) return given_[p].get<double>();
    for (const auto& pv : kPresets)
      if (preset_ == pv.preset && pointer == pv.pointer) return pv.value;
    return full_.at(p).get<double>();
  }
  bool boolean(const std::string& pointer) const { return full_.at(json::json_pointer(pointer)).get<bool>(); }
  std::string text(const std::string& pointer) const {
    const json::json_pointer p(pointer);
    return full_.contains(p) && full_[p].is_string() ? full_[p].get<std::string>() : std::string();
  }
  // The schema's default (what "far from its default" is measured against).
  double schema_default(const std::string& pointer) const {
    json bare = {{"test", full_.at("test")}, {"bond_state", full_.at("bond_state")}, {"diameter", full_.at("diameter")}};
    return with_all_defaults(bare).at(json::json_pointer(pointer)).get<double>();
  }

 private:
  json given_, full_;
  std::string preset_;
};

struct Material {
  double E, nu, gamma, mu, sigma_b, a_star, f_N, f_T, rho_scaled;
  bool aggregate, rotations;
};

// The engine's contact time (System::contact_time, h_ref = 0.05 R): sqrt(m_min / k_max) over
// the pair laws (reduced mass: factor 2; tangential springs with the rotational coupling
// 3.5/m), the platen laws when there are platens, and the bridge laws of aggregates. The
// radii are the cut's extremes, d/2 (1 +- spread); a sample file's radii are not known here.
double contact_time(const Material& m, double d, bool platens) {
  const double r_max = 0.5 * d * (1.0 + kSpread), r_min = 0.5 * d * (1.0 - kSpread);
  const double m_min = m.rho_scaled * 4.0 / 3.0 * kPi * r_min * r_min * r_min;
  const double E = m.E, nu = m.nu;
  const double R_pair = 0.5 * r_max, h = 0.05 * r_max, a_pair = std::sqrt(R_pair * h);
  const bool friction = m.mu > 0.0;
  double k = 2.0 * 2.0 * E / (2.0 * (1.0 - nu * nu)) * a_pair;
  if (friction) k = std::max(k, 2.0 * 3.5 * 8.0 * E / (4.0 * (2.0 - nu) * (1.0 + nu)) * a_pair);
  if (platens) {
    const double a = std::sqrt(r_max * h);
    k = std::max(k, 2.0 * E / (1.0 - nu * nu) * a);
    if (friction) k = std::max(k, 3.5 * 8.0 * E / (2.0 * (2.0 - nu) * (1.0 + nu)) * a);
  }
  if (m.aggregate) {
    const double a = m.a_star, a3 = a * a * a;
    const double cN = 2.0 * E / (1.0 - nu * nu) * m.f_N * a, cT = 4.0 * E / ((2.0 - nu) * (1.0 + nu)) * m.f_T * a;
    const double c_twist = 8.0 * E / ((2.0 - nu) * (1.0 + nu)) * m.f_T * a3, c_bend = 2.0 * E / (1.0 - nu * nu) * m.f_N * a3;
    const double R3 = R_pair * R_pair * R_pair;
    k = std::max({k, 2.0 * cN * R_pair, 2.0 * 3.5 * cT * R_pair, 2.0 * c_bend * R3 / (0.4 * r_min * r_min),
                  2.0 * c_twist * R3 / (0.4 * r_min * r_min)});
  }
  return std::sqrt(m_min / k);
}

// Eq. 11 for a typical prepared sample: the strength scale of the inertial-number loading
// (scene::base_strain_rate), 0 without adhesion or bridges.
double rumpf(const Material& m, double d) {
  if (m.aggregate) return analysis::rumpf_aggregate_strength(kTypicalDensity, kTypicalCoordination, m.sigma_b, m.a_star, d);
  if (m.gamma > 0.0) return analysis::rumpf_agglomerate_strength(kTypicalDensity, kTypicalCoordination, m.gamma, d);
  return 0.0;
}

// Steps to a strain at a given strain per step; infinite (not an overflow to a finite
// nonsense) when the strain per step underflows.
double steps_for(double strain, double per_step) {
  if (!(per_step > 0.0) || !std::isfinite(per_step)) return std::numeric_limits<double>::infinity();
  return std::ceil(strain / per_step);
}

std::string number_text(double v, const char* fmt = "%.3g") {
  if (std::isinf(v)) return "infinitely many";
  char b[64];
  std::snprintf(b, sizeof b, fmt, v);
  return b;
}

// The cost-driving field furthest from its default: each candidate with the factor by which
// it multiplies the particle-steps over its default value.
struct Candidate {
  std::string pointer;
  double factor;
};
std::string costliest(const std::vector<Candidate>& candidates) {
  const Candidate* best = nullptr;
  for (const auto& c : candidates)
    if (!best || c.factor > best->factor || (std::isnan(best->factor) && !std::isnan(c.factor))) best = &c;
  return best ? best->pointer : std::string();
}

double ratio(double a, double b) {
  if (!(b > 0.0)) return std::numeric_limits<double>::infinity();
  const double r = a / b;
  return std::isfinite(r) ? r : std::numeric_limits<double>::infinity();
}

}  // namespace

CostEstimate estimate_cost(const json& spec) {
  const Fields f(spec);
  CostEstimate c;
  c.test = f.text("/test");
  c.replicas = static_cast<long long>(f.number("/replicas"));
  const double d = f.number("/diameter");
  const double N = f.number("/particles");
  const double P = f.number("/sample/packing_particles");
  const bool from_file = !f.text("/sample/sample_file").empty();
  Material m{};
  m.E = f.number("/material/E");
  m.nu = f.number("/material/nu");
  m.gamma = f.number("/material/gamma");
  m.mu = f.number("/material/mu");
  m.sigma_b = f.number("/material/sigma_b");
  m.a_star = f.number("/material/bond_radius");
  m.f_N = f.number("/material/f_N");
  m.f_T = f.number("/material/f_T");
  m.rho_scaled = f.number("/material/density") * f.number("/numerics/mass_scaling");
  m.aggregate = f.text("/bond_state") == "aggregate";
  const double dt_safety = f.number("/numerics/dt_safety");
  const double sigma_R = rumpf(m, d);
  std::vector<Candidate> cost_candidates = {{"/numerics/dt_safety", ratio(f.schema_default("/numerics/dt_safety"), dt_safety)},
                                            {"/particles", ratio(N, f.schema_default("/particles"))}};

  // The agglomerate relaxation: at most kRelaxMaxSteps, about kRelaxContactTimes contact times.
  const double relax_steps = m.aggregate ? 0.0 : std::min(kRelaxMaxSteps, std::ceil(kRelaxContactTimes / dt_safety));
  auto add = [&](StageCost s) {
    s.particle_steps = s.steps * s.particles;
    c.stages.push_back(s);
  };

  if (c.test == "compact") {
    const double samples = f.number("/compact/samples");
    c.particles = samples * N;
    c.contact_time = contact_time(m, d, /*platens=*/false);
    c.time_step = dt_safety * c.contact_time;
    if (relax_steps > 0)
      add({"relaxation", relax_steps * samples, N, 0, true, "/numerics/dt_safety (each of compact.samples, at most 100000 steps)"});
    // Packing stage (scene::pack_volume_element): logarithmic strain pack_rate x dt_safety
    // per step from the insertion density to the tap density, then pack_relax_steps.
    const double rho_i = f.number("/compact/numerics/initial_density"), rho_p = f.number("/compact/packing_density");
    const double pack_rate = f.number("/compact/numerics/pack_rate");
    const double shrink = steps_for(std::log(rho_p / rho_i) / 3.0, pack_rate * dt_safety);
    add({"pack_stage", shrink + f.number("/compact/numerics/pack_relax_steps"), c.particles, 0, false,
         "/compact/numerics/pack_rate, /numerics/dt_safety"});
    // Compaction (scene::compact_volume_element): logarithmic strain rate x dt per step from
    // the tap density to final_density (final_pressure may end it earlier).
    const double I = f.number("/compact/numerics/inertial_number");
    const bool inertial = I > 0.0 && sigma_R > 0.0;
    const double rate = inertial ? I / (d * std::sqrt(m.rho_scaled / sigma_R))
                                 : f.number("/compact/numerics/loading_rate") / c.contact_time;
    c.strain_per_step = rate * c.time_step;
    const double strain = std::log(f.number("/compact/final_density") / rho_p);
    add({"compaction", steps_for(strain, c.strain_per_step), c.particles, 0, f.number("/compact/final_pressure") > 0.0,
         inertial ? "/compact/numerics/inertial_number, /numerics/dt_safety, the material (t_c, Rumpf strength)"
                  : "/compact/numerics/loading_rate, /numerics/dt_safety"});
    const double lr_equivalent = c.strain_per_step / dt_safety;  // strain rate x t_c
    cost_candidates.push_back({inertial ? "/compact/numerics/inertial_number" : "/compact/numerics/loading_rate",
                               ratio(f.schema_default("/compact/numerics/loading_rate"), lr_equivalent)});
    cost_candidates.push_back({"/compact/numerics/pack_rate", ratio(f.schema_default("/compact/numerics/pack_rate"), pack_rate)});
    cost_candidates.push_back({"/compact/samples", ratio(samples, f.schema_default("/compact/samples"))});
    c.memory_field = ratio(samples, f.schema_default("/compact/samples")) >= ratio(N, f.schema_default("/particles"))
                         ? "/compact/samples" : "/particles";
  } else {
    c.particles = N;
    c.contact_time = contact_time(m, d, /*platens=*/true);
    c.time_step = dt_safety * c.contact_time;
    if (relax_steps > 0) add({"relaxation", relax_steps, N, 0, true, "/numerics/dt_safety (at most 100000 steps)"});
    // Loading (scene::crush): the strain advances base_rate x dt per step, base_rate =
    // loading_rate / t_c (so loading_rate x dt_safety per step, whatever the material), or
    // I / (d sqrt(rho_scaled / sigma_R)) at an inertial number against the Rumpf strength.
    const double I = f.number("/crush/numerics/inertial_number");
    const bool inertial = I > 0.0 && sigma_R > 0.0;
    const double loading_rate = f.number("/crush/numerics/loading_rate");
    c.strain_per_step = inertial ? I / (d * std::sqrt(m.rho_scaled / sigma_R)) * c.time_step : loading_rate * dt_safety;
    const double strain_max = f.number("/crush/strain_max");
    add({"loading", steps_for(strain_max, c.strain_per_step), N, 0,
         f.boolean("/crush/numerics/stop_at_strength") || f.number("/crush/numerics/adaptive_boost") > 1.0,
         inertial ? "/crush/numerics/inertial_number, /numerics/dt_safety, the material (t_c, Rumpf strength)"
                  : "/crush/numerics/loading_rate, /numerics/dt_safety"});
    const double lr_equivalent = c.strain_per_step / dt_safety;
    cost_candidates.push_back({inertial ? "/crush/numerics/inertial_number" : "/crush/numerics/loading_rate",
                               ratio(f.schema_default("/crush/numerics/loading_rate"), lr_equivalent)});
    cost_candidates.push_back({"/crush/strain_max", ratio(strain_max, f.schema_default("/crush/strain_max"))});
    c.memory_field = "/particles";
  }

  for (const auto& s : c.stages) {
    c.steps += s.steps;
    c.particle_steps += s.particle_steps;
  }
  c.seconds = c.particle_steps / kParticleStepsPerSecond;
  c.cost_field = costliest(cost_candidates);

  // Memory: the replica's system, the packing it is cut from (none with a sample file), and
  // the packing's own build when it is not cached yet.
  const double packing = from_file ? 0.0 : P;
  c.memory_bytes = kBaseBytes + std::max(kBytesPerParticle * c.particles + kBytesPerPackingParticle * packing,
                                         kBytesPerParticle * packing);
  if (packing * kBytesPerParticle > kBytesPerParticle * c.particles) {
    if (P / f.schema_default("/sample/packing_particles") > ratio(c.particles, f.schema_default("/particles")))
      c.memory_field = "/sample/packing_particles";
  }
  if (from_file)
    c.notes.push_back("sample.sample_file: the particle count and radii are the file's; the estimate takes `particles` and d/2 +- 5 %");
  if (packing > 0)
    c.notes.push_back("the packing of sample.packing_particles is built once per worker cache (not counted in the steps)");
  for (const auto& s : c.stages)
    if (s.bound) c.notes.push_back(s.name + ": an upper bound (the stage may end earlier)");

  // A contact law that cannot hold a sample: the DMT equilibrium indentation of two mean
  // particles, h_e = a_e^2 / R* with a_e^3 = 3 pi w R*^2 (1 - nu^2) / E (scene::
  // prepare_agglomerate), deeper than a particle radius (at the default E it is 0.6 % of d at
  // 100 nm, 12 % at 1 nm). Every contact would trip the overlap guard, and the preparation scales the sample by 1 - h_e / d: for E = 2 Pa at 100 nm
  // that is -1.2e5, which spreads 60 particles over centimetres, and the cell grid of
  // scene::near_pairs (up to 512^3 cells, 3.2 GB) follows the spread.
  if (m.gamma > 0.0) {
    const double Rs = 0.25 * d, w = 2.0 * m.gamma;
    const double a_e = std::cbrt(3.0 * kPi * w * Rs * Rs * (1.0 - m.nu * m.nu) / m.E);
    const double h_e = a_e * a_e / Rs, r_min = 0.5 * d * (1.0 - kSpread);
    if (!(h_e <= r_min))
      c.unphysical = "/material/E: " + number_text(m.E) + " Pa with material.gamma " + number_text(m.gamma) +
                     " J/m^2 gives an adhesive equilibrium overlap of " + number_text(h_e / d) +
                     " particle diameters, deeper than a particle radius: no sample of such particles holds "
                     "together (the preparation would scale it by 1 - h_e/d = " + number_text(1.0 - h_e / d) + ")";
  }
  return c;
}

std::string budget_refusal(const CostEstimate& c, const Budget& b) {
  // A memory matter (it is how such a spec exhausts a worker): a coordinator without a
  // memory budget admits it, and the worker's run-time budget is left to stop it.
  if (!c.unphysical.empty() && b.max_memory_bytes > 0) return c.unphysical;
  if (b.max_particle_steps > 0 && !(c.particle_steps <= b.max_particle_steps)) {
    const StageCost* worst = nullptr;
    for (const auto& s : c.stages)
      if (!worst || !(s.particle_steps <= worst->particle_steps)) worst = &s;
    std::string why = c.cost_field + ": a replica would take " + number_text(c.particle_steps) +
                      " particle-steps, more than this coordinator's limit of " + number_text(b.max_particle_steps) +
                      " (--max-particle-steps; about " + number_text(b.max_particle_steps / kParticleStepsPerSecond / 3600, "%.2g") +
                      " h of one core)";
    if (worst)
      why += ": its " + worst->name + " stage needs " + number_text(worst->steps) + " steps of " +
             number_text(worst->particles) + " particles (" + worst->driven_by + ")";
    return why;
  }
  if (b.max_memory_bytes > 0 && !(c.memory_bytes <= b.max_memory_bytes))
    return c.memory_field + ": a replica would need about " + format_bytes(c.memory_bytes) + " (" +
           number_text(c.particles) + " particles), more than this coordinator's limit of " +
           format_bytes(b.max_memory_bytes) + " (--max-memory)";
  return {};
}

json cost_json(const CostEstimate& c) {
  auto finite = [](double v) { return std::isfinite(v) ? json(v) : json(nullptr); };  // JSON has no infinity
  json stages = json::array();
  for (const auto& s : c.stages)
    stages.push_back({{"stage", s.name}, {"steps", finite(s.steps)}, {"particles", s.particles},
                      {"particle_steps", finite(s.particle_steps)}, {"upper_bound", s.bound}, {"driven_by", s.driven_by}});
  return {{"test", c.test},
          {"replicas", c.replicas},
          {"particles", c.particles},
          {"contact_time", c.contact_time},
          {"time_step", c.time_step},
          {"strain_per_step", c.strain_per_step},
          {"steps_per_replica", finite(c.steps)},
          {"particle_steps_per_replica", finite(c.particle_steps)},
          {"memory_bytes_per_replica", finite(c.memory_bytes)},
          {"seconds_per_replica", finite(c.seconds)},
          {"particle_steps_per_second", kParticleStepsPerSecond},
          {"seconds_total_one_worker", finite(c.seconds * double(c.replicas))},
          {"cost_field", c.cost_field},
          {"memory_field", c.memory_field},
          {"stages", stages},
          {"notes", c.notes},
          {"refused", c.unphysical.empty() ? json(nullptr) : json(c.unphysical)}};
}

std::string cost_text(const CostEstimate& c) {
  std::string out = "test " + c.test + ": " + std::to_string(c.replicas) + (c.replicas == 1 ? " replica of " : " replicas of ") +
                    number_text(c.particles) + " particles\n";
  out += "per replica: " + number_text(c.steps) + " steps, " + number_text(c.particle_steps) + " particle-steps, about " +
         format_bytes(c.memory_bytes) + "\n";
  for (const auto& s : c.stages)
    out += "  " + s.name + ": " + (s.bound ? "at most " : "") + number_text(s.steps) + " steps x " + number_text(s.particles) +
           " particles (" + s.driven_by + ")\n";
  auto duration = [](double s) {
    if (!std::isfinite(s)) return std::string("forever");
    char b[64];
    if (s < 120) std::snprintf(b, sizeof b, "%.0f s", s);
    else if (s < 7200) std::snprintf(b, sizeof b, "%.0f min", s / 60);
    else std::snprintf(b, sizeof b, "%.1f h", s / 3600);
    return std::string(b);
  };
  out += "expected wall time on one thread of the build machine (" + number_text(kParticleStepsPerSecond) +
         " particle-steps/s): " + duration(c.seconds) + " per replica, " + duration(c.seconds * double(c.replicas)) +
         " for the job on one worker\n";
  for (const auto& n : c.notes) out += "note: " + n + "\n";
  return out;
}

std::string format_bytes(double bytes) {
  if (!std::isfinite(bytes)) return "unbounded memory";
  char b[64];
  const double KiB = 1024, MiB = KiB * 1024, GiB = MiB * 1024, TiB = GiB * 1024;
  if (bytes >= TiB) std::snprintf(b, sizeof b, "%.3g TiB", bytes / TiB);
  else if (bytes >= GiB) std::snprintf(b, sizeof b, "%.2g GiB", bytes / GiB);
  else if (bytes >= MiB) std::snprintf(b, sizeof b, "%.0f MiB", bytes / MiB);
  else std::snprintf(b, sizeof b, "%.0f KiB", bytes / KiB);
  return b;
}

double parse_bytes(const std::string& text) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    throw std::invalid_argument("'" + text + "': not a size (e.g. 4GiB, 512MiB, 2e9)");
  }
  const std::string unit = text.substr(used);
  double f = 0;
  if (unit.empty() || unit == "B") f = 1;
  else if (unit == "K" || unit == "KiB") f = 1024.0;
  else if (unit == "M" || unit == "MiB") f = 1024.0 * 1024;
  else if (unit == "G" || unit == "GiB") f = 1024.0 * 1024 * 1024;
  else if (unit == "T" || unit == "TiB") f = 1024.0 * 1024 * 1024 * 1024;
  else throw std::invalid_argument("'" + text + "': unknown unit '" + unit + "' (B, KiB, MiB, GiB, TiB)");
  if (!(v >= 0) || !std::isfinite(v * f)) throw std::invalid_argument("'" + text + "': not a size");
  return v * f;
}

}  // namespace powdem::io
