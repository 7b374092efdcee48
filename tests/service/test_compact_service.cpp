// A compact job end to end (docs/COMPACTION.md, docs/TEST_TYPES.md): submitted to a real
// powdemd, run by a real powdem-worker, stored with its curves; `powdem results` shows the
// compact view's columns, `powdem weibull` refuses (no scalar strength), finished_replicas
// holds the replicas with NULL crush columns. A tiny volume element (4 samples of 50
// particles, density 0.2 -> 0.32): a few seconds of CPU per replica.
#include <algorithm>
#include <cmath>
#include <sstream>
#include <thread>
#include <gtest/gtest.h>
#include "harness.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;


constexpr double kFinalDensity = 0.32;
constexpr int kCurvePoints = 20;

json compact_spec(int replicas) {
  return {{"name", "compact e2e"},
          {"test", "compact"},
          {"bond_state", "agglomerate"},
          {"diameter", 1e-7},
          {"particles", 50},
          {"replicas", replicas},
          {"seed", 5},
          {"sample", {{"packing_particles", 2000}}},
          {"numerics", {{"preset", "fast"}, {"curve_points", kCurvePoints}}},
          {"compact", {{"samples", 4}, {"packing_density", 0.2}, {"final_density", kFinalDensity}}}};
}

// The columns of a curve CSV by name (header row, then numbers).
std::map<std::string, std::vector<double>> read_csv(const std::string& text) {
  std::istringstream in(text);
  std::string line, cell;
  std::getline(in, line);
  std::vector<std::string> names;
  for (std::istringstream h(line); std::getline(h, cell, ',');) names.push_back(cell);
  std::map<std::string, std::vector<double>> cols;
  while (std::getline(in, line)) {
    std::istringstream r(line);
    for (std::size_t k = 0; k < names.size() && std::getline(r, cell, ','); ++k) cols[names[k]].push_back(std::stod(cell));
  }
  return cols;
}

TEST(CompactService, JobRunsStoresItsCurvesAndRefusesWeibull) {
  Pool pool;
  pool.add_worker("w");
  const Output sub = pool.client({"submit", pool.dir.write("compact.json", compact_spec(2).dump()), "--json"});
  ASSERT_EQ(sub.code, 0) << sub.err;
  const long long job = json::parse(sub.out)["job"].get<long long>();
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "240"});
  ASSERT_EQ(w.code, 0) << w.err << pool.logs();

  // Stored: two done replicas, each with its curve of curve_points rows.
  const std::string db = pool.co.db;
  EXPECT_EQ(query_int(db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 2);
  EXPECT_EQ(query_int(db, "SELECT COUNT(*) FROM curves"), 2);
  EXPECT_EQ(query_text(db, "SELECT test FROM jobs"), "compact");

  // `results --json`: the compact view's headline fields, checked against the stored curve
  // (another path: the CSV the worker wrote, not the result block).
  const Output res = pool.client({"results", std::to_string(job), "--json"});
  ASSERT_EQ(res.code, 0) << res.err;
  const json rows = json::parse(res.out);
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& r : rows) {
    SCOPED_TRACE(r.dump());
    EXPECT_EQ(r["state"], "done");
    EXPECT_FALSE(r.contains("strength"));
    const std::string csv = query_text(db, "SELECT c.csv FROM curves c JOIN replicas p ON p.id = c.replica_id "
                                           "WHERE p.idx = " + r["index"].dump());
    const auto cols = read_csv(csv);
    ASSERT_EQ(cols.at("relative_density").size(), std::size_t(kCurvePoints));
    for (const char* c : {"stress_axial", "stress_lateral", "coordination", "breaks_tensile", "breaks_shear",
                          "energy_ratio", "heterogeneity"})
      EXPECT_EQ(cols.count(c), 1u) << c;
    const double rho_end = cols.at("relative_density").back();
    EXPECT_GE(rho_end, kFinalDensity);
    EXPECT_LT(rho_end, kFinalDensity + 0.01);  // stops at the first step past it
    EXPECT_DOUBLE_EQ(r["D"].get<double>(), rho_end);
    EXPECT_DOUBLE_EQ(r["stress_axial"].get<double>(), cols.at("stress_axial").back());
    // At 0.32 the samples only begin to touch: the sign of the axial virial stress is set by
    // adhesion (tensile, ~1 kPa) against contact repulsion, so it is not asserted here (the
    // regression tests compact to 0.5-0.6, where it is). lateral_ratio is 0 without a
    // compressive axial stress (result.schema.json).
    const double axial = cols.at("stress_axial").back(), lateral = cols.at("stress_lateral").back();
    EXPECT_NEAR(r["lateral_ratio"].get<double>(), axial > 0.0 ? lateral / axial : 0.0, 1e-12);
    EXPECT_DOUBLE_EQ(r["heterogeneity"].get<double>(), cols.at("heterogeneity").back());
    EXPECT_TRUE(r.value("stress_at_050", json()).is_null());  // 0.5 not reached
    // Monotone densification: each row denser than the one before.
    const auto& rho = cols.at("relative_density");
    for (std::size_t k = 1; k < rho.size(); ++k) EXPECT_GT(rho[k], rho[k - 1]);
  }

  // The text table names the compact columns after the common ones.
  const Output text = pool.client({"results", std::to_string(job)});
  ASSERT_EQ(text.code, 0) << text.err;
  for (const char* h : {"INDEX", "STATE", "D ", "STRESS_AXIAL", "LATERAL_RATIO", "STRESS_AT_050", "HETEROGENEITY"})
    EXPECT_NE(text.out.find(h), std::string::npos) << h << "\n" << text.out;
  EXPECT_EQ(text.out.find("STRENGTH"), std::string::npos) << text.out;

  // weibull refuses, saying why.
  const Output wb = pool.client({"weibull", std::to_string(job)});
  EXPECT_NE(wb.code, 0);
  EXPECT_NE((wb.out + wb.err).find("test 'compact' declares no scalar strength"), std::string::npos)
      << wb.out << wb.err;

  // weibull --db (the database read offline) refuses alike.
  const Output wdb = run({POWDEM_PATH, "weibull", std::to_string(job), "--db", db});
  EXPECT_NE(wdb.code, 0);
  EXPECT_NE(wdb.err.find("declares no scalar strength"), std::string::npos) << wdb.err;

  // powdem report: the compaction figure and its table, the mean final density of the
  // replicas as `results` gave it.
  const std::string rep = pool.dir.file("report");
  const Output ro = run({POWDEM_PATH, "report", "--db", db, "--out", rep});
  ASSERT_EQ(ro.code, 0) << ro.err;
  EXPECT_GT(std::filesystem::file_size(rep + "/figures/compaction.png"), 1000u);
  const std::string table = read_file(rep + "/data/compaction.csv");
  std::istringstream lines(table);
  std::string header, row;
  std::getline(lines, header);
  std::getline(lines, row);
  EXPECT_EQ(header.rfind("job,condition,replicas,final_density,", 0), 0u) << header;
  const auto q1 = row.find('"'), q2 = row.find('"', q1 + 1);  // the quoted condition
  std::istringstream rest(row.substr(q2 + 2));
  std::string replicas, final_density;
  std::getline(rest, replicas, ',');
  std::getline(rest, final_density, ',');
  EXPECT_EQ(replicas, "2");
  EXPECT_NEAR(std::stod(final_density), 0.5 * (rows[0]["D"].get<double>() + rows[1]["D"].get<double>()), 1e-12);
  EXPECT_EQ(read_file(rep + "/index.html").find("Weibull plots"), std::string::npos);
  // A replica whose quasi-static check failed is drawn dashed, the others solid.
  const std::string gp = read_file(rep + "/figures/compaction.gp");
  std::size_t dashed = 0;
  for (auto at = gp.find(" dt 2 "); at != std::string::npos; at = gp.find(" dt 2 ", at + 1)) ++dashed;
  EXPECT_EQ(static_cast<long long>(dashed),
            query_int(db, "SELECT COUNT(*) FROM replicas WHERE json_extract(result, '$.quasi_static.ok') = 0"))
      << gp;

  // finished_replicas: the documented columns, NULL where compaction has none.
  EXPECT_EQ(query_int(db, "SELECT COUNT(*) FROM finished_replicas WHERE test='compact' AND strength IS NULL "
                          "AND behaviour IS NULL AND D IS NOT NULL AND Z > 0"),
            2);
}

// `powdem study status` of a compact study: no Weibull line and no size scaling, but the
// means of the compact headline columns over the finished replicas, equal to the mean of what
// `results` gives (the coordinator's answer and the database read alike); a finished replica
// without a strength is not counted as failed.
TEST(CompactService, StudyStatusShowsTheHeadlineMeansOfACompactStudy) {
  Pool pool;
  pool.add_worker("w");
  json study = {{"name", "compact-tiny"}, {"base", compact_spec(2)}, {"sweep", {{"diameter", {1e-7}}}}};
  study["base"].erase("name");
  const Output sub = pool.client({"--json", "study", "submit", pool.dir.write("study.json", study.dump())});
  ASSERT_EQ(sub.code, 0) << sub.err;
  const long long job = json::parse(sub.out)["jobs"][0].get<long long>();
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "240"});
  ASSERT_EQ(w.code, 0) << w.err << pool.logs();
  const json rows = json::parse(pool.client({"results", std::to_string(job), "--json"}).out);
  ASSERT_EQ(rows.size(), 2u);
  const double mean_axial = 0.5 * (rows[0]["stress_axial"].get<double>() + rows[1]["stress_axial"].get<double>());
  const double mean_D = 0.5 * (rows[0]["D"].get<double>() + rows[1]["D"].get<double>());
  for (const bool offline : {false, true}) {
    SCOPED_TRACE(offline ? "--db" : "coordinator");
    const Output o = offline ? run({POWDEM_PATH, "--json", "study", "status", "1", "--db", pool.co.db})
                             : pool.client({"--json", "study", "status", "1"});
    ASSERT_EQ(o.code, 0) << o.err;
    const json s = json::parse(o.out);
    ASSERT_EQ(s["points"].size(), 1u);
    const json& p = s["points"][0];
    ASSERT_TRUE(p.contains("means")) << p.dump();
    EXPECT_EQ(p["means"]["test"], "compact");
    EXPECT_EQ(p["means"]["done"], 2);
    EXPECT_DOUBLE_EQ(p["means"]["values"]["stress_axial"].get<double>(), mean_axial);
    EXPECT_DOUBLE_EQ(p["means"]["values"]["D"].get<double>(), mean_D);
    EXPECT_TRUE(p["sigma0"].is_null());
    EXPECT_TRUE(s["size_scaling"].empty()) << s["size_scaling"].dump();
    if (offline) EXPECT_EQ(p["excluded"]["failed"], 0) << p.dump();
  }
  const Output text = run({POWDEM_PATH, "study", "status", "1", "--db", pool.co.db});
  ASSERT_EQ(text.code, 0) << text.err;
  // "compact, 2 done: D ..." or, when a replica failed its quasi-static check,
  // "compact, 2 done (1 not quasi-static): D ..."
  EXPECT_NE(text.out.find("compact, 2 done"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find(": D "), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("stress_axial "), std::string::npos) << text.out;
  EXPECT_EQ(text.out.find("sigma0"), std::string::npos) << text.out;
  EXPECT_EQ(text.out.find("size scaling"), std::string::npos) << text.out;
}

}  // namespace
}  // namespace powdem::test
