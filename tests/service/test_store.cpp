// The store's layout: one view per test type (its headline fields), version refusal, and a
// test type that declares no strength (no Weibull fit, no strength columns).
#include <gtest/gtest.h>
#include "harness.hpp"
#include "powdem/io/spec.hpp"
#include "sqlite.hpp"
#include "store.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;
using proto::Command;

TEST(Store, EveryTestTypeOfTheJobSchemaHasItsView) {
  TempDir dir;
  server::Store store(dir.file("powdem.db"));
  const json schema = json::parse(io::job_schema_text());
  const json tests = schema.at("properties").at("test").at("enum");
  ASSERT_FALSE(tests.empty());
  for (const auto& t : tests) {
    SCOPED_TRACE(t.get<std::string>());
    EXPECT_FALSE(store.headline_columns(t.get<std::string>()).empty());
  }
  EXPECT_EQ(store.headline_columns("crush"),
            (std::vector<std::string>{"strength", "strain_at_strength", "behaviour", "fragments", "D", "Z"}));
  EXPECT_TRUE(store.headline_columns("no_such_test").empty());
  EXPECT_TRUE(store.headline_columns("x; DROP TABLE jobs").empty());
  EXPECT_EQ(query_text(dir.file("powdem.db"), "SELECT value FROM meta WHERE key='schema_version'"), "2");
}

TEST(Store, RefusesAVersion1DatabaseAndLeavesItUntouched) {
  TempDir dir;
  const std::string path = dir.file("old.db");
  {
    server::Database db(path);
    db.exec("CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT); INSERT INTO meta VALUES ('schema_version', '1');"
            "CREATE TABLE replicas(id INTEGER PRIMARY KEY, strength REAL, result TEXT);"
            "INSERT INTO replicas VALUES (1, 2.5e6, '{\"strength\": 2.5e6}');");
  }
  try {
    server::Store store(path);
    FAIL() << "a version-1 database was opened";
  } catch (const server::StoreError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("schema version 1"), std::string::npos) << what;
    EXPECT_NE(what.find("needs version 2"), std::string::npos) << what;
  }
  EXPECT_EQ(query_text(path, "SELECT value FROM meta WHERE key='schema_version'"), "1");
  EXPECT_EQ(query_int(path, "SELECT COUNT(*) FROM sqlite_master WHERE name='crush_replicas'"), 0);
  EXPECT_EQ(query_text(path, "SELECT strength FROM replicas"), "2500000.0");
  // powdemd says so and exits 1.
  Process p({POWDEMD_PATH, "--bind", free_tcp_endpoint(), "--db", path}, dir.file("log"));
  EXPECT_EQ(p.wait(10), 1);
  EXPECT_NE(read_file(dir.file("log")).find("schema version 1"), std::string::npos) << read_file(dir.file("log"));
}

TEST(Store, ATestWithoutAStrengthGetsNoWeibullFit) {
  TempDir dir;
  long long job = 0;
  {
    // A test type with no view (as a new one would be before its view exists): the store
    // keeps its replicas, `results` has only the common columns, `weibull` refuses.
    server::Store store(dir.file("powdem.db"));
    json spec = small_spec(2);
    spec["test"] = "compact";
    spec.erase("crush");
    job = store.submit(spec, 1.0);
    EXPECT_EQ(store.strengths(job), std::nullopt);
    EXPECT_EQ(store.not_quasi_static(job), 0);
    const json rows = store.replicas(job);
    ASSERT_EQ(rows.size(), 2u);
    EXPECT_FALSE(rows[0].contains("strength"));
    EXPECT_EQ(rows[0]["state"], "queued");
  }
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  RawClient c(co.endpoint);
  auto reply = c.request({{"op", "weibull"}, {"job", job}});
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->command, Command::Error);
  EXPECT_EQ(reply->body["code"], "bad_request");
  EXPECT_NE(reply->body["error"].get<std::string>().find("test 'compact' declares no scalar strength"), std::string::npos)
      << reply->body.dump();
  reply = c.request({{"op", "results"}, {"job", job}});
  ASSERT_TRUE(reply && reply->command == Command::Reply);
  EXPECT_EQ(reply->body["test"], "compact");
  EXPECT_EQ(reply->body["columns"], json::array());
}

}  // namespace
}  // namespace powdem::test
