// powdem report / study / --db (docs/REPORTS.md): a real tiny study run on the local pool
// (schemas/studies/study-tiny.json: 2 sizes x 3 replicas), then everything is read back
// from the database file without a coordinator.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <gtest/gtest.h>
#include "harness.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::string cell;
  bool quoted = false;
  for (char c : line) {
    if (c == '"') quoted = !quoted;
    else if (c == ',' && !quoted) out.push_back(cell), cell.clear();
    else cell += c;
  }
  out.push_back(cell);
  return out;
}

// The CSV as rows of name -> text.
std::vector<std::map<std::string, std::string>> read_csv(const std::string& path) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  const auto header = split(line);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(f, line)) {
    const auto cells = split(line);
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(row);
  }
  return rows;
}

class Report : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir;
    db_ = dir_->file("study.db");
    run_ = new Output(run({POWDEM_PATH, "study", "run", std::string(POWDEM_SCHEMA_DIR) + "/studies/study-tiny.json",
                           "--workers", "2", "--db", db_},
                          {{"POWDEM_CACHE", POWDEM_TEST_CACHE}}, dir_->path()));
  }
  static void TearDownTestSuite() {
    delete run_;
    delete dir_;
  }
  static Output powdem(std::vector<std::string> args) {
    args.insert(args.begin(), POWDEM_PATH);
    return run(args, {}, dir_->path());
  }
  void SetUp() override {
    ASSERT_EQ(run_->code, 0) << run_->out << run_->err << read_file(dir_->file("powdem-study.log"));
  }
  static TempDir* dir_;
  static std::string db_;
  static Output* run_;
};
TempDir* Report::dir_ = nullptr;
std::string Report::db_;
Output* Report::run_ = nullptr;

TEST_F(Report, StudyRunRecordsItsPointsInTheStudiesTable) {
  // One id space with the coordinator's studies: the study is a row of the database's
  // studies table, not a record file beside it.
  EXPECT_FALSE(fs::exists(db_ + ".studies.json"));
  const Output l = powdem({"study", "list", "--db", db_, "--json"});
  ASSERT_EQ(l.code, 0) << l.err;
  const json list = json::parse(l.out)["studies"];
  ASSERT_EQ(list.size(), 1u) << list;
  EXPECT_EQ(list[0]["study"], 1);
  EXPECT_EQ(list[0]["name"], "tiny");
  EXPECT_EQ(list[0]["points"], 2);
  EXPECT_EQ(list[0]["jobs_ended"], 2);
  EXPECT_EQ(list[0]["source"], "table");
  const Output s = powdem({"study", "status", "1", "--db", db_, "--json"});
  ASSERT_EQ(s.code, 0) << s.err;
  const json status = json::parse(s.out);
  EXPECT_EQ(status["study"], 1);
  ASSERT_EQ(status["points"].size(), 2u);
  for (const auto& p : status["points"]) {
    EXPECT_EQ(p["state"], "done");
    EXPECT_EQ(p["bond_state"], "agglomerate");
    EXPECT_TRUE(p["diameter"] == 5e-8 || p["diameter"] == 2e-7) << p;
    EXPECT_EQ(p["n"].get<int>() + p["excluded"]["not_quasi_static"].get<int>(), 3) << p;
    EXPECT_TRUE(p["sigma0"].is_number()) << p;
    // The same numbers as `powdem weibull --db`.
    const Output w = powdem({"weibull", std::to_string(p["job"].get<long long>()), "--db", db_, "--json"});
    ASSERT_EQ(w.code, 0) << w.err;
    EXPECT_EQ(json::parse(w.out)["mle"]["sigma0"], p["sigma0"]);
  }
  ASSERT_EQ(status["size_scaling"].size(), 1u);
  EXPECT_EQ(status["size_scaling"][0]["bond_state"], "agglomerate");
  // By name and by study file as well.
  EXPECT_EQ(powdem({"study", "status", "tiny", "--db", db_}).code, 0);
  EXPECT_EQ(powdem({"study", "status", std::string(POWDEM_SCHEMA_DIR) + "/studies/study-tiny.json", "--db", db_}).code, 0);
}

TEST_F(Report, OlderStudyRecordsAreReadAndTheTableWinsOnAnIdBoth) {
  // A DB.studies.json as `study run` of earlier versions wrote it, whose study 1 is not the
  // table's study 1: reached by its name, while the id names the table's study.
  TempDir d;
  const std::string db = d.file("copy.db");
  fs::copy_file(db_, db);
  {
    std::ofstream f(db + ".studies.json");
    f << json{{"studies", json::array({{{"study", 1}, {"name", "older"}, {"points", json::array({{{"job", 2}, {"values", {{"diameter", 2e-7}}}}})}}})}}.dump();
  }
  const Output older = run({POWDEM_PATH, "study", "status", "older", "--db", db, "--json"}, {}, d.path());
  ASSERT_EQ(older.code, 0) << older.err;
  EXPECT_EQ(json::parse(older.out)["points"].size(), 1u);
  const Output by_id = run({POWDEM_PATH, "study", "status", "1", "--db", db, "--json"}, {}, d.path());
  ASSERT_EQ(by_id.code, 0) << by_id.err;
  EXPECT_EQ(json::parse(by_id.out)["name"], "tiny");
  EXPECT_NE(by_id.err.find("older"), std::string::npos) << by_id.err;  // says the record is shadowed
}

TEST_F(Report, DrawsTheSectionsOfTheTypicalReplicaFromTheDatabase) {
  const Output r = powdem({"report", "--study", "1", "--db", db_, "--out", dir_->file("rep-sections")});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  const std::string html = read_file(dir_->file("rep-sections/index.html"));
  for (int job : {1, 2}) {
    SCOPED_TRACE(job);
    const std::string stem = "sections-job" + std::to_string(job);
    EXPECT_NE(html.find("figures/" + stem + ".png"), std::string::npos);
    EXPECT_GT(fs::file_size(dir_->file("rep-sections/figures/" + stem + ".png")), 1000u);
    // The disks of the initial and final sections: cut radii no larger than the particle
    // radius, and coordinations in [0, 12] (the spec's particles: 2R = 50 nm or 200 nm, the
    // sizes are those of the packing, within a few per cent of 2R).
    const double R = job == 1 ? 25e-9 : 100e-9;
    for (const char* label : {"initial", "final"}) {
      std::ifstream f(dir_->file("rep-sections/data/" + stem + "-" + label + ".csv"));
      std::string line;
      ASSERT_TRUE(std::getline(f, line)) << label;
      EXPECT_EQ(line, "u_m,v_m,radius_m,coordination");
      int rows = 0;
      while (std::getline(f, line)) {
        double u, v, rho, z;
        ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf,%lf,%lf", &u, &v, &rho, &z), 4) << line;
        EXPECT_GT(rho, 0.0);
        EXPECT_LE(rho, 1.2 * R) << line;
        EXPECT_GE(z, 0);
        EXPECT_LE(z, 12);
        ++rows;
      }
      EXPECT_GT(rows, 5) << label;  // a plane through the centre of a 200-particle sample cuts dozens
    }
  }
}

TEST_F(Report, ResultsTextShowsStressesInMegapascal) {
  const Output j = powdem({"results", "1", "--db", db_, "--json"});
  ASSERT_EQ(j.code, 0) << j.err;
  const json rows = json::parse(j.out);
  const Output t = powdem({"results", "1", "--db", db_});
  ASSERT_EQ(t.code, 0) << t.err;
  EXPECT_NE(t.out.find("STRENGTH_MPa"), std::string::npos) << t.out;
  std::istringstream lines(t.out);
  std::string line;
  std::getline(lines, line);  // header
  for (const auto& r : rows) {
    ASSERT_TRUE(std::getline(lines, line));
    if (!r["strength"].is_number()) continue;
    char mpa[32];
    std::snprintf(mpa, sizeof mpa, " %.4g ", r["strength"].get<double>() * 1e-6);
    EXPECT_NE(line.find(mpa), std::string::npos) << mpa << " in " << line;
  }
}

TEST_F(Report, WritesHtmlFiguresAndCsvEqualToWeibullJson) {
  const auto before = fs::last_write_time(db_);
  const Output r = powdem({"report", "--study", "1", "--db", db_, "--out", dir_->file("rep"), "--json"});
  ASSERT_EQ(r.code, 0) << r.out << r.err;
  EXPECT_EQ(fs::last_write_time(db_), before);  // read-only
  const std::string html = read_file(dir_->file("rep/index.html"));
  EXPECT_NE(html.find("<img src=\"figures/weibull-job1.png\""), std::string::npos);
  EXPECT_NE(html.find("figures/size-scaling.png"), std::string::npos);
  EXPECT_NE(html.find("figures/curve-job1.png"), std::string::npos);
  for (const std::string f : {"weibull-job1", "weibull-job2", "size-scaling", "curve-job1", "curve-job2"})
    for (const std::string ext : {".png", ".svg"}) {
      const std::string path = dir_->file("rep/figures/" + f + ext);
      ASSERT_TRUE(fs::exists(path)) << path;
      EXPECT_GT(fs::file_size(path), 1000u) << path;
    }
  EXPECT_EQ(read_file(dir_->file("rep/figures/weibull-job1.png")).substr(1, 3), "PNG");
  const auto rows = read_csv(dir_->file("rep/jobs.csv"));
  ASSERT_EQ(rows.size(), 2u);
  for (const auto& row : rows) {
    const Output w = powdem({"weibull", row.at("job"), "--db", db_, "--json"});
    ASSERT_EQ(w.code, 0) << w.err;
    const json j = json::parse(w.out);
    auto same = [&](const std::string& column, const json& v) {
      if (v.is_null()) EXPECT_EQ(row.at(column), "") << column;
      else EXPECT_EQ(std::stod(row.at(column)), v.get<double>()) << column;
    };
    EXPECT_EQ(std::stoi(row.at("replicas_used")), j["n"].get<int>());
    EXPECT_EQ(std::stoi(row.at("excluded_not_quasi_static")), j["excluded"]["not_quasi_static"].get<int>());
    same("ls_sigma0_Pa", j["least_squares"]["sigma0"]);
    same("ls_m", j["least_squares"]["m"]);
    same("ls_r2", j["least_squares"]["r2"]);
    same("mle_sigma0_Pa", j["mle"]["sigma0"]);
    same("mle_m", j["mle"]["m"]);
    same("mle_sigma0_ci_low_Pa", j["mle"]["sigma0_ci"][0]);
    same("mle_m_ci_high", j["mle"]["m_ci"][1]);
    same("ad_statistic", j["goodness_of_fit"]["statistic"]);
  }
  EXPECT_FALSE(read_csv(dir_->file("rep/weibull-points.csv")).empty());
  // A report of named jobs works as well.
  EXPECT_EQ(powdem({"report", "1", "2", "--db", db_, "--out", dir_->file("rep2")}).code, 0);
}

TEST_F(Report, ResultsAndCurvesFromTheDatabaseFile) {
  const Output r = powdem({"results", "1", "--db", db_, "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json replicas = json::parse(r.out);
  ASSERT_EQ(replicas.size(), 3u);
  EXPECT_EQ(replicas[0]["state"], "done");
  EXPECT_TRUE(replicas[0]["strength"].is_number());
  EXPECT_TRUE(replicas[0]["Z"].is_number());
  const Output text = powdem({"results", "1", "--db", db_});
  EXPECT_NE(text.out.find("STRENGTH"), std::string::npos) << text.out;
  const Output c = powdem({"curves", "1", "--db", db_, "--out", dir_->file("curves")});
  ASSERT_EQ(c.code, 0) << c.err;
  EXPECT_TRUE(fs::exists(dir_->file("curves/replica-0000.csv")));
  const Output w = powdem({"weibull", "1", "--db", db_});
  EXPECT_NE(w.out.find(" MPa"), std::string::npos) << w.out;
  EXPECT_EQ(powdem({"weibull", "99", "--db", db_}).code, 4);
  EXPECT_EQ(powdem({"weibull", "1", "--db", dir_->file("missing.db")}).code, 1);
}

// `results --db` takes its columns from the view `<test>_replicas` as powdemd does: the same
// answer, text and JSON, as the coordinator's `results`, for the crush jobs of the study and
// for a tiny compact job run here by a real powdemd and worker on a copy of the database.
TEST_F(Report, ResultsFromTheDatabaseFileEqualTheCoordinators) {
  TempDir dir;
  for (const std::string ext : {"", "-wal", "-shm"})
    if (fs::exists(db_ + ext)) fs::copy_file(db_ + ext, dir.file("powdem.db") + ext);
  Coordinator co{dir, {"--heartbeat-ms", "200", "--liveness", "5"}};
  ASSERT_TRUE(wait_ready(co.endpoint, 10)) << read_file(co.log);
  Process worker({POWDEM_WORKER_PATH, "--connect", co.endpoint, "--threads", "1", "--heartbeat-ms", "200", "--name", "w"},
                 dir.file("w.log"), {{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  auto client = [&](std::vector<std::string> args) {
    args.insert(args.begin(), {POWDEM_PATH, "--server", co.endpoint});
    return run(args);
  };
  // 4 samples of 50 particles compacted from 0.2 to 0.32 (as test_compact_service.cpp).
  const json spec = {{"name", "compact results"}, {"test", "compact"}, {"bond_state", "agglomerate"},
                     {"diameter", 1e-7}, {"particles", 50}, {"replicas", 1}, {"seed", 5},
                     {"sample", {{"packing_particles", 2000}}},
                     {"numerics", {{"preset", "fast"}, {"curve_points", 10}}},
                     {"compact", {{"samples", 4}, {"packing_density", 0.2}, {"final_density", 0.32}}}};
  const Output sub = client({"submit", dir.write("compact.json", spec.dump()), "--json"});
  ASSERT_EQ(sub.code, 0) << sub.err;
  const std::string compact = json::parse(sub.out)["job"].dump();
  const Output w = client({"wait", compact, "--timeout", "240"});
  ASSERT_EQ(w.code, 0) << w.err << read_file(co.log) << read_file(dir.file("w.log"));
  for (const std::string& job : std::vector<std::string>{"1", "2", compact}) {
    SCOPED_TRACE("job " + job);
    const Output cj = client({"results", job, "--json"}), dj = powdem({"results", job, "--db", co.db, "--json"});
    ASSERT_EQ(cj.code, 0) << cj.err;
    ASSERT_EQ(dj.code, 0) << dj.err;
    EXPECT_EQ(json::parse(dj.out), json::parse(cj.out));
    const Output ct = client({"results", job}), dt = powdem({"results", job, "--db", co.db});
    ASSERT_EQ(dt.code, 0) << dt.err;
    EXPECT_EQ(dt.out, ct.out);
    const bool is_compact = job == compact;
    EXPECT_EQ(dt.out.find("STRESS_AXIAL") != std::string::npos, is_compact) << dt.out;
    EXPECT_EQ(dt.out.find("STRENGTH") != std::string::npos, !is_compact) << dt.out;
  }
  EXPECT_EQ(powdem({"results", "99", "--db", co.db}).code, 4);
}

TEST(ReportStudy, BadPointIsRefusedNamingThePointAndTheField) {
  TempDir dir;
  const json base = json::parse(read_file(std::string(POWDEM_SCHEMA_DIR) + "/studies/study-tiny.json"));
  json bad = base;
  bad["sweep"]["diameter"] = {1e-7, -1.0};
  const Output o = run({POWDEM_PATH, "study", "run", dir.write("bad.json", bad.dump()), "--db", dir.file("x.db")}, {},
                       dir.path());
  EXPECT_EQ(o.code, 3);
  EXPECT_NE(o.err.find("point 2"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("/diameter"), std::string::npos) << o.err;
  json typo = base;
  typo["sweeps"] = typo["sweep"];
  const Output t = run({POWDEM_PATH, "study", "run", dir.write("typo.json", typo.dump()), "--db", dir.file("x.db")}, {},
                       dir.path());
  EXPECT_EQ(t.code, 3);
  EXPECT_NE(t.err.find("sweeps"), std::string::npos) << t.err;
  EXPECT_FALSE(fs::exists(dir.file("x.db")));
}

}  // namespace
}  // namespace powdem::test
