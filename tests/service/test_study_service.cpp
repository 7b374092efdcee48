// Studies on a coordinator (docs/SERVICE.md, Studies): `powdem study submit` creates one job
// per point in one transaction and records the study in the studies / study_points tables;
// `study status` against the running coordinator and `--db FILE` give the same JSON; `study
// list`. A real powdemd and two real workers run schemas/studies/study-tiny.json (2 points x
// 3 replicas of 200 particles).
#include <filesystem>
#include <gtest/gtest.h>
#include "harness.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;
const std::string kTiny = std::string(POWDEM_SCHEMA_DIR) + "/studies/study-tiny.json";

Output client(const Coordinator& co, std::vector<std::string> args) {
  args.insert(args.begin(), {POWDEM_PATH, "--server", co.endpoint});
  return run(args);
}

TEST(StudyService, SubmitStatusListThroughARealCoordinatorAndWorkers) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", "200", "--liveness", "10"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  Output o = client(co, {"--json", "study", "submit", kTiny});
  ASSERT_EQ(o.code, 0) << o.err;
  const json submitted = json::parse(o.out);
  EXPECT_EQ(submitted["study"], 1);
  EXPECT_EQ(submitted["jobs"], (json{1, 2}));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM studies"), 1);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM study_points"), 2);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas"), 6);
  EXPECT_EQ(json::parse(query_text(co.db, "SELECT swept FROM study_points WHERE point=2")),
            (json{{"diameter", 2e-7}, {"bond_state", "agglomerate"}}));
  EXPECT_EQ(query_text(co.db, "SELECT name FROM jobs WHERE id=1"), "tiny: bond_state = agglomerate, diameter = 5e-08");

  o = client(co, {"--json", "study", "list"});
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(json::parse(o.out)["studies"][0]["name"], "tiny");
  EXPECT_EQ(json::parse(o.out)["studies"][0]["points"], 2);

  std::vector<Process> workers;
  for (const char* name : {"w1", "w2"})
    workers.emplace_back(std::vector<std::string>{POWDEM_WORKER_PATH, "--connect", co.endpoint, "--threads", "1",
                                                  "--heartbeat-ms", "200", "--name", name},
                         dir.file(std::string(name) + ".log"), std::map<std::string, std::string>{{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  for (const char* job : {"1", "2"}) {
    const Output w = client(co, {"wait", job, "--timeout", "240"});
    ASSERT_EQ(w.code, 0) << w.err << read_file(co.log) << read_file(dir.file("w1.log"));
  }

  o = client(co, {"--json", "study", "status", "1"});
  ASSERT_EQ(o.code, 0) << o.err;
  const json live = json::parse(o.out);
  EXPECT_EQ(live["study"], 1);
  ASSERT_EQ(live["points"].size(), 2u);
  for (const auto& p : live["points"]) {
    EXPECT_EQ(p["state"], "done");
    long long excluded = 0;  // a real replica may be excluded (not quasi-static): counted
    for (const auto& [reason, count] : p["excluded"].items()) excluded += count.get<long long>();
    EXPECT_EQ(p["n"].get<long long>() + excluded, 3) << p.dump();
    EXPECT_GE(p["n"].get<long long>(), 2) << p.dump();
    EXPECT_EQ(p["bond_state"], "agglomerate");
    EXPECT_TRUE(p["diameter"].is_number());
    EXPECT_TRUE(p["sigma0"].is_number()) << p.dump();
    EXPECT_TRUE(p.contains("sigma0_ci") && p.contains("m") && p.contains("m_ci"));
  }
  EXPECT_EQ(live["points"][0]["job"], 1);
  EXPECT_EQ(live["points"][1]["diameter"], 2e-7);
  ASSERT_EQ(live["size_scaling"].size(), 1u);
  EXPECT_EQ(live["size_scaling"][0]["bond_state"], "agglomerate");
  // Three replicas per point give no interval: the fit says why rather than inventing one.
  EXPECT_TRUE(live["size_scaling"][0].contains("error"));

  // The database file read directly (read-only, the coordinator still running): the same JSON.
  o = run({POWDEM_PATH, "--json", "study", "status", "1", "--db", co.db});
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(json::parse(o.out), live) << o.out;
  o = run({POWDEM_PATH, "--json", "study", "status", "tiny", "--db", co.db});
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(json::parse(o.out), live);
  o = client(co, {"--json", "study", "status", "tiny"});
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(json::parse(o.out), live);
  o = run({POWDEM_PATH, "--json", "study", "list", "--db", co.db});
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(json::parse(o.out)["studies"][0]["jobs_ended"], 2);
  // Text forms.
  o = client(co, {"study", "status", "1"});
  ASSERT_EQ(o.code, 0) << o.err;
  EXPECT_NE(o.out.find("study 1 'tiny'"), std::string::npos) << o.out;
  EXPECT_EQ(client(co, {"study", "list"}).code, 0);
  // Unknown studies: exit 4 both ways.
  EXPECT_EQ(client(co, {"study", "status", "7"}).code, 4);
  EXPECT_EQ(run({POWDEM_PATH, "study", "status", "7", "--db", co.db}).code, 4);
}

TEST(StudyService, BadStudiesAreRefusedNamingTheFieldAndStoreNothing) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  const json tiny = json::parse(read_file(kTiny));
  json bad = tiny;
  bad["sweep"]["diameter"] = {5e-8, -1.0};  // point 2 is not a valid job spec
  Output o = client(co, {"study", "submit", dir.write("bad.json", bad.dump())});
  EXPECT_EQ(o.code, 3) << o.err;
  EXPECT_NE(o.err.find("bad.json"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("point 2"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("/diameter"), std::string::npos) << o.err;
  bad = tiny;
  bad.erase("base");
  o = client(co, {"study", "submit", dir.write("nobase.json", bad.dump())});
  EXPECT_EQ(o.code, 3) << o.err;
  EXPECT_NE(o.err.find("base"), std::string::npos) << o.err;

  // All or nothing: a point the coordinator refuses leaves no study and no job behind.
  RawClient raw(co.endpoint);
  json good_spec = tiny["base"], bad_spec = tiny["base"];
  bad_spec["particles"] = 1;
  const auto reply = raw.request({{"op", "study_submit"},
                                  {"study", tiny},
                                  {"points", {{{"values", {{"diameter", 1e-7}}}, {"spec", good_spec}},
                                              {{"values", {{"diameter", 1e-7}}}, {"spec", bad_spec}}}}});
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->command, proto::Command::Error);
  EXPECT_EQ(reply->body["code"], "bad_spec");
  EXPECT_NE(reply->body["error"].get<std::string>().find("/points/1/spec"), std::string::npos) << reply->body.dump();
  EXPECT_NE(reply->body["error"].get<std::string>().find("/particles"), std::string::npos) << reply->body.dump();
  for (const char* table : {"studies", "study_points", "jobs", "replicas"})
    EXPECT_EQ(query_int(co.db, std::string("SELECT COUNT(*) FROM ") + table), 0) << table;
  EXPECT_TRUE(co.process.running());
}

}  // namespace
}  // namespace powdem::test
