// The admission estimate (common/io/src/cost_estimate.cpp) against the engine: the preset
// table it carries equals the runner's layering, and the steps it predicts are those the
// scenes run, within the factor stated in docs/SERVICE.md ("Budgets"): loading stages of a
// constant rate within 1 %, at an inertial number within 25 %, the agglomerate relaxation (a
// stop-when-at-rest loop: 600 steps at 10 nm, 3400 at 100 nm) from a third to 6 times, and
// the compaction stages within a factor of 3.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <gtest/gtest.h>
#include "powdem/io/cost_estimate.hpp"
#include "powdem/io/replica.hpp"
#include "powdem/io/scene_spec.hpp"
#include "powdem/io/spec.hpp"

namespace {

using nlohmann::json;
namespace io = powdem::io;

class CostEstimate : public ::testing::Test {
 protected:
  void SetUp() override { ::setenv("POWDEM_CACHE", POWDEM_TEST_CACHE, 1); }
};

// One thread: the test compares step counts, and two threads on a loaded 2-core machine
// only make it slower.
io::ReplicaOptions one_thread() {
  io::ReplicaOptions o;
  o.threads = 1;
  return o;
}

const io::StageCost& stage(const io::CostEstimate& c, const std::string& name) {
  for (const auto& s : c.stages)
    if (s.name == name) return s;
  throw std::runtime_error("no stage " + name);
}

json crush(const std::string& bond, double d, int n, double strain) {
  return {{"test", "crush"}, {"bond_state", bond}, {"diameter", d}, {"particles", n},
          {"sample", {{"packing_particles", 2000}}}, {"crush", {{"strain_max", strain}}}};
}

// These two first: the engine's runs below set flush-to-zero on this thread (dem::System::step),
// after which the denormal 1e-320 reads as 0.
// The specs of issue 10 that would run for ever, and E = 2 Pa: refused at admission, naming
// the field, under the coordinator's default budget.
TEST_F(CostEstimate, ForeverSpecsAreRefusedNamingTheField) {
  const io::Budget budget{io::kDefaultMaxParticleSteps, io::kDefaultMaxMemoryBytes};
  struct Case {
    const char* pointer;
    json value;
  };
  const Case cases[] = {{"/crush/numerics/loading_rate", 1e-320},
                        {"/numerics/dt_safety", 1e-9},
                        {"/crush/numerics/inertial_number", 1e-9},
                        {"/material/E", 2.0}};
  for (const auto& c : cases) {
    json s = crush("agglomerate", 1e-7, 60, 0.2);
    s[json::json_pointer(c.pointer)] = c.value;
    const auto e = io::estimate_cost(s);
    const std::string why = io::budget_refusal(e, budget);
    EXPECT_EQ(why.rfind(c.pointer, 0), 0u) << c.pointer << ": " << why;
  }
  // The default job fits, and so does the largest sample at the default numerics.
  EXPECT_EQ(io::budget_refusal(io::estimate_cost(crush("agglomerate", 1e-7, 500, 0.2)), budget), "");
  json big = crush("aggregate", 1e-7, 100000, 0.2);
  big["sample"]["packing_particles"] = 200000;
  EXPECT_EQ(io::budget_refusal(io::estimate_cost(big), budget), "");
  // Its memory, against a small budget: named.
  const auto e = io::estimate_cost(big);
  EXPECT_GT(e.memory_bytes, 100e6);
  EXPECT_LT(e.memory_bytes, budget.max_memory_bytes);
  const std::string small_budget = io::budget_refusal(e, {0, 64.0 * 1024 * 1024});
  EXPECT_EQ(small_budget.rfind("/particles: a replica would need about", 0), 0u) << small_budget;
  EXPECT_NE(small_budget.find("--max-memory"), std::string::npos);
}

TEST_F(CostEstimate, JsonAndTextForms) {
  json s = crush("agglomerate", 1e-7, 500, 0.2);
  const auto e = io::estimate_cost(s);
  const json j = io::cost_json(e);
  EXPECT_EQ(j["replicas"], 1);
  EXPECT_NEAR(j["steps_per_replica"].get<double>(), 0.2 / (2e-5 * 0.3) + 3334, 2);
  EXPECT_DOUBLE_EQ(j["particle_steps_per_second"].get<double>(), io::kParticleStepsPerSecond);
  EXPECT_NE(io::cost_text(e).find("expected wall time"), std::string::npos);
  s["crush"]["numerics"] = {{"loading_rate", 1e-320}};
  EXPECT_TRUE(io::cost_json(io::estimate_cost(s))["steps_per_replica"].is_null());  // infinite
  EXPECT_DOUBLE_EQ(io::parse_bytes("4GiB"), 4.0 * 1024 * 1024 * 1024);
  EXPECT_DOUBLE_EQ(io::parse_bytes("512M"), 512.0 * 1024 * 1024);
  EXPECT_DOUBLE_EQ(io::parse_bytes("1e9"), 1e9);
  EXPECT_THROW(io::parse_bytes("4 parsecs"), std::invalid_argument);
  EXPECT_EQ(io::format_bytes(4.1 * 1024 * 1024 * 1024), "4.1 GiB");
}

// Every preset: the values the estimate takes equal those the runner parses.
TEST_F(CostEstimate, PresetTableEqualsTheRunnersLayering) {
  for (const char* preset : {"default", "fast", "reference"}) {
    json c = crush("agglomerate", 1e-7, 60, 0.01);
    c["numerics"] = {{"preset", preset}};
    const auto parsed = io::parse_crush_spec(c);
    const auto e = io::estimate_cost(c);
    // The loading stage's strain per step is loading_rate x dt_safety without an inertial number.
    EXPECT_DOUBLE_EQ(e.strain_per_step, parsed.crush.numerics.loading_rate * parsed.numerics.dt_safety) << preset;
    json k = {{"test", "compact"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}, {"particles", 50},
              {"numerics", {{"preset", preset}}}, {"sample", {{"packing_particles", 2000}}},
              {"compact", {{"samples", 4}, {"packing_density", 0.2}, {"final_density", 0.32}}}};
    const auto pk = io::parse_compact_spec(k);
    const auto ek = io::estimate_cost(k);
    const double shrink = std::ceil(std::log(0.2 / pk.compact.numerics.initial_density) / 3.0 /
                                    (pk.compact.numerics.pack_rate * pk.numerics.dt_safety));
    EXPECT_DOUBLE_EQ(stage(ek, "pack_stage").steps, shrink + pk.compact.numerics.pack_relax_steps) << preset;
  }
}

// The contact time is the engine's (System::contact_time) up to the radii of the cut.
TEST_F(CostEstimate, ContactTimeAndLoadingStepsMatchTheEngine) {
  struct Case {
    json spec;
    double tolerance;  // on the loading steps
  };
  json inertial_agg = crush("aggregate", 5e-8, 60, 0.01);
  inertial_agg["crush"]["numerics"] = {{"inertial_number", 1e-3}};
  json inertial_agl = crush("agglomerate", 1e-7, 60, 0.01);
  inertial_agl["crush"]["numerics"] = {{"inertial_number", 2e-3}};
  json reference = crush("agglomerate", 1e-8, 40, 0.002);
  reference["numerics"] = {{"preset", "reference"}};
  // Constant loading_rate: the strain per step is exact (loading_rate x dt_safety); at an
  // inertial number the rate follows the sample's own Rumpf strength (D Z of the cut
  // against the estimate's typical 0.63 x 4.7): within 25 %.
  const Case cases[] = {{crush("agglomerate", 1e-7, 60, 0.01), 0.01}, {reference, 0.01},
                        {inertial_agg, 0.25}, {inertial_agl, 0.25}};
  for (const auto& c : cases) {
    const auto e = io::estimate_cost(c.spec);
    const io::ReplicaOutput out = io::run_replica(c.spec, one_thread());
    const json& r = out.result;
    const double tc = r["numerics_used"]["contact_time"].get<double>();
    EXPECT_NEAR(e.contact_time / tc, 1.0, 0.05) << c.spec.dump();
    const double steps = r["steps"].get<double>();
    std::printf("%s %g m: t_c %.4g (engine %.4g), loading steps %.0f (engine %.0f)", c.spec["bond_state"].get<std::string>().c_str(),
                c.spec["diameter"].get<double>(), e.contact_time, tc, stage(e, "loading").steps, steps);
    if (c.spec["bond_state"] == "agglomerate")
      std::printf(", relaxation %.0f (engine %.0f)", stage(e, "relaxation").steps, r["numerics_used"]["relax_steps"].get<double>());
    std::printf("\n");
    EXPECT_NEAR(stage(e, "loading").steps / steps, 1.0, c.tolerance) << c.spec.dump() << " engine " << steps;
    if (c.spec["bond_state"] == "agglomerate") {
      const double relax = r["numerics_used"]["relax_steps"].get<double>();
      const double est = stage(e, "relaxation").steps;
      // The relaxation of a 60-particle agglomerate ends when its kinetic energy has decayed,
      // which depends on the last bits of the arithmetic (measured 5600 and 15800 steps for
      // this spec before and after the engine's 3-vectors became scalar code, issue 12): the
      // estimate is held to a factor of 6 either way.
      EXPECT_GT(est * 6.0, relax) << c.spec.dump();
      EXPECT_LT(est, relax * 6.0 + 1000) << c.spec.dump();
    }
  }
}

TEST_F(CostEstimate, CompactionStagesWithinAFactorOfThree) {
  json k = {{"test", "compact"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}, {"particles", 50},
            {"seed", 5}, {"numerics", {{"preset", "fast"}, {"curve_points", 20}}},
            {"sample", {{"packing_particles", 2000}}},
            {"compact", {{"samples", 4}, {"packing_density", 0.2}, {"final_density", 0.32}}}};
  const auto e = io::estimate_cost(k);
  const json r = io::run_replica(k, one_thread()).result;
  const double pack = r["compact"]["pack_stage"]["steps"].get<double>(), compaction = r["steps"].get<double>();
  const double est_pack = stage(e, "pack_stage").steps, est_compaction = stage(e, "compaction").steps;
  std::printf("compact: pack stage %.0f (engine %.0f), compaction %.0f (engine %.0f)\n", est_pack, pack, est_compaction,
              compaction);
  EXPECT_LT(est_pack / pack, 3.0) << pack;
  EXPECT_GT(est_pack / pack, 1.0 / 3.0) << pack;
  EXPECT_LT(est_compaction / compaction, 3.0) << compaction;
  EXPECT_GT(est_compaction / compaction, 1.0 / 3.0) << compaction;
  EXPECT_EQ(e.particles, 200);
}

}  // namespace
