// A numerical guard that fires after a replica's result is established ends the run with
// the result and the curve so far, flagged stopped_by (issue 10; docs/CRUSHING.md
// "Numerical guards after the strength", docs/COMPACTION.md "Numerical guards"); before,
// it fails the replica with the engine's message, as it always did. The independent values:
// the same spec run without the guard in the way (a larger max_overlap changes nothing
// until a guard fires), its curve and, for crushing, the strength a stop_at_strength run
// reports (the rule that defines "established").
#include <gtest/gtest.h>

#include <cstdlib>
#include "powdem/io/curve_csv.hpp"
#include "powdem/io/replica.hpp"
#include "powdem/io/spec.hpp"
#include "regression_fixture.hpp"

using namespace powdem;
using nlohmann::json;

namespace {

// The case on the test packing: a 500-particle 50 nm aggregate with sigma_b = 20 GPa
// crushed to 0.3; loading_rate 0 = the default.
json strong_aggregate(double max_overlap, double loading_rate = 0.0) {
  ::setenv("POWDEM_CACHE", regression::cache_dir().c_str(), 1);
  json s{{"test", "crush"},
         {"bond_state", "aggregate"},
         {"diameter", 5e-8},
         {"particles", 500},
         {"seed", regression::kSeed},
         {"material", {{"sigma_b", 2e10}}},
         {"numerics", {{"max_overlap", max_overlap}}},
         {"crush", {{"strain_max", 0.3}}},
         {"sample", {{"packing_particles", regression::kPackingParticles}}}};
  if (loading_rate > 0.0) s["crush"]["numerics"]["loading_rate"] = loading_rate;
  return s;
}

json small_compaction(double max_overlap) {
  json s = regression::compact_spec_json(8, 100, 0.4);
  s["numerics"]["max_overlap"] = max_overlap;
  return s;
}

std::vector<std::string> rows(const std::string& csv) {
  std::vector<std::string> out;
  std::size_t a = 0;
  while (a < csv.size()) {
    const std::size_t b = csv.find('\n', a);
    out.push_back(csv.substr(a, b == std::string::npos ? std::string::npos : b - a));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return out;
}

// Every row of `part` (header included) is the same row of `whole`.
void expect_prefix(const std::string& part, const std::string& whole) {
  const auto p = rows(part), w = rows(whole);
  ASSERT_LE(p.size(), w.size());
  for (std::size_t k = 0; k + 1 < p.size(); ++k) ASSERT_EQ(p[k], w[k]) << "row " << k;
}

std::string run_failure(const json& spec) {
  try {
    io::run_replica(spec, {});
  } catch (const io::RunError& e) {
    return e.what();
  }
  return "no failure";
}

}  // namespace

// The reproduction: the particle-platen overlap guard fires at strain ~0.28, long after
// the strength (0.19): the replica keeps its result, flagged. Its strength is the one a
// stop_at_strength run reports, and that run's curve is the beginning of this one's.
TEST(GuardStop, CrushGuardAfterTheStrengthKeepsTheResult) {
  const auto out = io::run_replica(strong_aggregate(0.5), {});
  const json& r = out.result;
  EXPECT_EQ(io::check_result(r), "") << r.dump(2);
  ASSERT_TRUE(r.contains("stopped_by")) << r.dump(2);
  const json& s = r.at("stopped_by");
  std::printf("[measured] guard after the strength: %s at step %lld, strain %.4f; strength %.4g MPa at %.4f\n",
              s.at("guard").get<std::string>().c_str(), s.at("step").get<long long>(), s.at("strain").get<double>(),
              r.at("crush").at("strength").get<double>() * 1e-6, r.at("crush").at("strain_at_strength").get<double>());
  EXPECT_EQ(s.at("guard"), "platen_overlap");
  EXPECT_NE(s.at("message").get<std::string>().find("exceeds the guard 0.5"), std::string::npos);
  EXPECT_EQ(s.at("step").get<long long>(), r.at("steps").get<long long>());
  EXPECT_LT(s.at("strain").get<double>(), 0.3);
  EXPECT_EQ(s.at("strain").get<double>(), r.at("crush").at("strain_reached").get<double>());
  EXPECT_GT(s.at("strain").get<double>(), r.at("crush").at("strain_at_strength").get<double>() + 0.02);

  json watched = strong_aggregate(0.5);
  watched["crush"]["numerics"]["stop_at_strength"] = true;
  const auto ref = io::run_replica(watched, {});
  EXPECT_FALSE(ref.result.contains("stopped_by"));
  EXPECT_LT(ref.result.at("steps").get<long long>(), s.at("step").get<long long>());
  EXPECT_EQ(ref.result.at("crush").at("strength"), r.at("crush").at("strength"));
  EXPECT_EQ(ref.result.at("crush").at("strain_at_strength"), r.at("crush").at("strain_at_strength"));
  expect_prefix(ref.curve_csv, out.curve_csv);
}

// A guard before the strength is certain still fails the replica with the engine's message
// (at 4x the loading rate, overlap guard 0.35: it fires at a strain the same run without it
// reaches before its stop_at_strength point).
TEST(GuardStop, CrushGuardBeforeTheStrengthFailsTheReplica) {
  const std::string why = run_failure(strong_aggregate(0.35, 8e-5));
  EXPECT_EQ(why.rfind("numerical failure: step ", 0), 0u) << why;
  EXPECT_NE(why.find("exceeds the guard 0.35"), std::string::npos) << why;
  const long long guard_step = std::atoll(why.c_str() + std::string("numerical failure: step ").size());
  json watched = strong_aggregate(0.9, 8e-5);
  watched["crush"]["numerics"]["stop_at_strength"] = true;
  const auto ref = io::run_replica(watched, {});
  EXPECT_GT(ref.result.at("steps").get<long long>(), guard_step) << "the strength was certain before the guard";
}

// Compaction: a guard after some curve keeps the curve so far (the densities reached); the
// run without the guard in the way has the same curve up to there.
TEST(GuardStop, CompactionGuardAfterSomeCurveKeepsIt) {
  const auto out = io::run_replica(small_compaction(0.03), {});
  const json& r = out.result;
  EXPECT_EQ(io::check_result(r), "") << r.dump(2);
  ASSERT_TRUE(r.contains("stopped_by")) << r.dump(2);
  const json& s = r.at("stopped_by");
  EXPECT_EQ(s.at("guard"), "pair_overlap");
  EXPECT_EQ(s.at("step").get<long long>(), r.at("steps").get<long long>());
  EXPECT_LT(r.at("compact").at("final_density").get<double>(), 0.4);
  EXPECT_GE(s.at("density").get<double>(), r.at("compact").at("final_density").get<double>());
  const auto curve = io::parse_curve_csv(out.curve_csv, "curve.csv");
  EXPECT_GE(curve.rows(), 2u);
  const auto ref = io::run_replica(small_compaction(0.5), {});
  EXPECT_FALSE(ref.result.contains("stopped_by"));
  expect_prefix(out.curve_csv, ref.curve_csv);
  EXPECT_LT(rows(out.curve_csv).size(), rows(ref.curve_csv).size());
}

// ... and one before two curve points fails the replica as before.
TEST(GuardStop, CompactionGuardAtTheStartFailsTheReplica) {
  const std::string why = run_failure(small_compaction(0.02));
  EXPECT_EQ(why.rfind("numerical failure: step ", 0), 0u) << why;
  EXPECT_NE(why.find("exceeds the guard 0.02"), std::string::npos) << why;
}
