#pragma once
// What one replica of a job spec will cost, from the spec's fields alone (no engine, no
// sample): the steps of each stage, the particle-steps, the peak memory and the expected
// wall time on the build machine. The coordinator refuses at submit what exceeds its
// budgets (powdemd --max-particle-steps, --max-memory) and `powdem submit --dry-run`
// prints it. The formulas, their approximations and the measured constants are in
// docs/SERVICE.md ("Budgets"); tests/unit/test_cost_estimate.cpp compares them with the
// steps the engine runs.
#include <string>
#include <vector>
#include <nlohmann/json.hpp>

namespace powdem::io {

// One-thread throughput of the engine on the build machine (2 cores shared with other
// builds): 9.0e9 particle-steps in 167 min of replica wall time over the validation
// campaign (docs/VALIDATION.md), 1.0-2.8e6 in the benchmarks (docs/BENCHMARKS.md).
inline constexpr double kParticleStepsPerSecond = 1.0e6;

struct StageCost {
  std::string name;        // "packing", "relaxation", "loading", "pack_stage", "compaction"
  double steps = 0;        // per replica (relaxation of a compact job: per sample)
  double particles = 0;    // particles moved in each of those steps
  double particle_steps = 0;
  bool bound = false;      // steps is an upper bound (a stage that may end earlier)
  std::string driven_by;   // the spec fields its step count follows
};

struct CostEstimate {
  std::string test;
  long long replicas = 1;
  double particles = 0;       // simulated together in the loading stage
  double contact_time = 0;    // s, the engine's t_c estimate (documented approximation)
  double time_step = 0;       // s
  double strain_per_step = 0;  // loading stage
  std::vector<StageCost> stages;
  double steps = 0;           // per replica, all stages (the packing, cached, not counted)
  double particle_steps = 0;  // per replica, all stages
  double memory_bytes = 0;    // peak per replica
  double seconds = 0;         // per replica, at kParticleStepsPerSecond on one thread
  // The field that makes the particle-steps large: the one furthest from its default in the
  // direction that costs (a JSON pointer), and the field that makes the memory large.
  std::string cost_field, memory_field;
  std::vector<std::string> notes;
  // Not a budget matter: a spec whose particles cannot form a sample (the refusal text).
  std::string unphysical;
};

// spec: a job spec that passes io::check_job_spec (raw, or as validate_job_spec stores it);
// the preset is layered as the runner does. Throws SpecError for an invalid spec.
CostEstimate estimate_cost(const nlohmann::json& spec);

struct Budget {
  double max_particle_steps = 0;  // per replica; 0 = no limit
  double max_memory_bytes = 0;    // per replica; 0 = no limit
};
// The coordinator's defaults (docs/SERVICE.md, "Budgets", says why).
inline constexpr double kDefaultMaxParticleSteps = 1e11;
inline constexpr double kDefaultMaxMemoryBytes = 4.0 * 1024 * 1024 * 1024;

// "" if the estimate fits the budget, else the refusal naming the field and both numbers
// (or the estimate's `unphysical`, under any memory budget: max_memory_bytes 0 admits it).
std::string budget_refusal(const CostEstimate& estimate, const Budget& budget);

nlohmann::json cost_json(const CostEstimate& estimate);
std::string cost_text(const CostEstimate& estimate);
// "4.1 GiB", "512 MiB"
std::string format_bytes(double bytes);
// Parses "4GiB", "512MiB", "2G", "1e9" (bytes); throws std::invalid_argument naming the text.
double parse_bytes(const std::string& text);

}  // namespace powdem::io
