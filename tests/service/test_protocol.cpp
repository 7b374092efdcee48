// powdemd against scripted protocol peers: dispatch, leases, exactly-once storage, bad
// input over the wire, restart. Real coordinator process, real sockets, real database.
#include <csignal>
#include <thread>
#include <gtest/gtest.h>
#include "harness.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;
using proto::Command;

long long submit(const std::string& endpoint, const json& spec) {
  RawClient c(endpoint);
  auto reply = c.request({{"op", "submit"}, {"spec", spec}});
  EXPECT_TRUE(reply && reply->command == Command::Reply) << (reply ? reply->body.dump() : "no reply");
  return reply ? reply->body.value("job", -1LL) : -1;
}

json ask(const std::string& endpoint, const json& body) {
  RawClient c(endpoint);
  auto reply = c.request(body);
  return reply ? reply->body : json();
}

TEST(Protocol, BadInputOverTheWireIsRefusedAndNothingStored) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  const std::vector<std::pair<json, std::string>> cases = {
      {{{"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", -1e-7}}, "/diameter: must be >= 1e-09"},
      {{{"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}, {"material", {{"mu", -1}}}},
       "/material/mu: must be >= 0"},
      {{{"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}, {"replicas", 0}}, "/replicas: must be >= 1"},
      {{{"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}, {"particles", 1e9}},
       "/particles: must be of type integer"},
      {{{"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}, {"colour", "red"}},
       "/colour: unknown field"},
      {{{"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", "big"}}, "/diameter: must be of type number"},
      {json::array(), "(root): must be of type object"},
  };
  for (const auto& [spec, message] : cases) {
    RawClient c(co.endpoint);
    auto reply = c.request({{"op", "submit"}, {"spec", spec}});
    ASSERT_TRUE(reply);
    EXPECT_EQ(reply->command, Command::Error);
    EXPECT_EQ(reply->body["code"], "bad_spec");
    EXPECT_NE(reply->body["error"].get<std::string>().find(message), std::string::npos) << reply->body.dump();
  }
  // Not an envelope at all: wrong tag, wrong frame count, malformed JSON body.
  RawClient raw(co.endpoint);
  raw.send_raw({"HTTP/1.1", "\x20", "", "{}"});
  auto r = raw.receive(5000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->command, Command::Error);
  EXPECT_NE(r->body["error"].get<std::string>().find("unknown protocol tag"), std::string::npos);
  raw.send_raw({"POWDEM1", "\x20", "", "{\"op\": \"submit\", \"spec\": {"});
  r = raw.receive(5000);
  ASSERT_TRUE(r);
  EXPECT_NE(r->body["error"].get<std::string>().find("malformed JSON body"), std::string::npos);
  raw.send_raw({"POWDEM1", "\x20"});
  r = raw.receive(5000);
  ASSERT_TRUE(r);
  EXPECT_NE(r->body["error"].get<std::string>().find("expected 4 frames"), std::string::npos);
  const json unknown = ask(co.endpoint, {{"op", "explode"}});
  EXPECT_NE(unknown.value("error", "").find("unknown request"), std::string::npos);
  EXPECT_EQ(ask(co.endpoint, {{"op", "results"}, {"job", 12345}})["code"], "not_found");
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM jobs"), 0);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas"), 0);
}

TEST(Protocol, DuplicateResultIsStoredExactlyOnce) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  const long long job = submit(co.endpoint, small_spec(2));
  ScriptedWorker w(co.endpoint, "w1");
  w.ready();
  auto work = w.expect(Command::Work, 5);
  ASSERT_TRUE(work);
  EXPECT_EQ(work->job, std::to_string(job));
  EXPECT_EQ(work->body["attempt"], 1);
  EXPECT_EQ(work->body["spec"]["material"]["E"], 200e9);  // stored with defaults filled
  w.result(*work, 1.5e6);
  ASSERT_TRUE(w.expect(Command::Reply, 5));
  w.result(*work, 9.9e9);  // the same replica again (a resend)
  ASSERT_TRUE(w.expect(Command::Reply, 5));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 1);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM curves"), 1);
  EXPECT_EQ(query_text(co.db, "SELECT strength FROM crush_replicas WHERE state='done'"), "1500000.0");
  EXPECT_EQ(query_text(co.db, "SELECT strength FROM finished_replicas"), "1500000.0");
}

TEST(Protocol, SilentWorkerIsRequeuedThenFailsAfterMaxAttempts) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", "100", "--liveness", "3", "--max-attempts", "2"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  submit(co.endpoint, small_spec(1));
  for (int attempt = 1; attempt <= 2; ++attempt) {
    ScriptedWorker w(co.endpoint, "silent-" + std::to_string(attempt));
    w.ready();
    auto work = w.expect(Command::Work, 5);
    ASSERT_TRUE(work);
    EXPECT_EQ(work->body["attempt"], attempt);
    // Goes silent: no heartbeats, then the socket closes.
  }
  // Declared dead after 3 silent beats of 100 ms: wait for the outcome, not for a guess.
  ASSERT_TRUE(eventually([&] { return query_text(co.db, "SELECT state FROM replicas") == "failed"; }, 10))
      << query_text(co.db, "SELECT state || ' ' || attempts FROM replicas");
  EXPECT_EQ(query_int(co.db, "SELECT attempts FROM replicas"), 2);
  const std::string error = query_text(co.db, "SELECT error FROM replicas");
  EXPECT_NE(error.find("worker went silent"), std::string::npos) << error;
  EXPECT_NE(error.find("no attempts left"), std::string::npos) << error;
  EXPECT_EQ(query_text(co.db, "SELECT state FROM jobs"), "failed");
}

TEST(Protocol, InvalidResultAndReportedFailureAreNeverStrengths) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  submit(co.endpoint, small_spec(2));
  ScriptedWorker w(co.endpoint, "w");
  w.ready();
  auto work = w.expect(Command::Work, 5);
  ASSERT_TRUE(work);
  json invalid = fake_result(1, 1e6);
  invalid["crush"]["strength"] = "high";
  w.send(Command::Result, work->job, {{"replica", work->body["replica"]}, {"result", invalid}});
  ASSERT_TRUE(w.expect(Command::Reply, 5));
  w.ready();
  work = w.expect(Command::Work, 5);
  ASSERT_TRUE(work);
  w.send(Command::Failed, work->job, {{"replica", work->body["replica"]}, {"kind", "run"}, {"seed", 77},
                                      {"error", "overlap guard: 0.31 > max_overlap 0.25"}});
  ASSERT_TRUE(w.expect(Command::Reply, 5));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM crush_replicas WHERE state='failed' AND strength IS NULL"), 2);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE result IS NOT NULL"), 0);
  const std::string why = query_text(co.db, "SELECT error FROM replicas WHERE idx=0");
  EXPECT_NE(why.find("invalid result"), std::string::npos) << why;
  EXPECT_NE(why.find("/crush/strength: must be of type number"), std::string::npos) << why;
  EXPECT_EQ(query_text(co.db, "SELECT error FROM replicas WHERE idx=1"), "overlap guard: 0.31 > max_overlap 0.25");
  EXPECT_EQ(query_int(co.db, "SELECT seed FROM replicas WHERE idx=1"), 77);
}

TEST(Protocol, FairDispatchBetweenJobs) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  const long long big = submit(co.endpoint, small_spec(30, "big"));
  const long long small = submit(co.endpoint, small_spec(2, "small"));
  ScriptedWorker w(co.endpoint, "w");
  std::vector<std::string> order;
  for (int i = 0; i < 6; ++i) {
    w.ready();
    auto work = w.expect(Command::Work, 5);
    ASSERT_TRUE(work);
    order.push_back(work->job);
    w.result(*work, 1e6 + i);
    ASSERT_TRUE(w.expect(Command::Reply, 5));
  }
  // Round robin: big, small, big, small, big, big - the small job is not stuck behind.
  EXPECT_EQ(order, (std::vector<std::string>{std::to_string(big), std::to_string(small), std::to_string(big),
                                             std::to_string(small), std::to_string(big), std::to_string(big)}));
  EXPECT_EQ(query_text(co.db, "SELECT state FROM jobs WHERE id=" + std::to_string(small)), "done");
}

TEST(Protocol, CoordinatorRestartRequeuesRunningAndKeepsFinished) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", "100"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  submit(co.endpoint, small_spec(3));
  {
    ScriptedWorker w(co.endpoint, "w");
    w.ready();
    auto work = w.expect(Command::Work, 5);
    ASSERT_TRUE(work);
    w.result(*work, 2e6);
    ASSERT_TRUE(w.expect(Command::Reply, 5));
    w.ready();
    ASSERT_TRUE(w.expect(Command::Work, 5));  // second replica now running
  }
  co.kill9();
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='running'"), 1);
  co.start();
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='running'"), 0);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='queued'"), 2);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 1);
  ScriptedWorker w(co.endpoint, "w2");
  for (int i = 0; i < 2; ++i) {
    w.ready();
    auto work = w.expect(Command::Work, 5);
    ASSERT_TRUE(work);
    w.result(*work, 3e6);
    ASSERT_TRUE(w.expect(Command::Reply, 5));
  }
  EXPECT_EQ(query_text(co.db, "SELECT state FROM jobs"), "done");
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM finished_replicas"), 3);
}

TEST(Protocol, CancelStopsRunningReplicas) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  const long long job = submit(co.endpoint, small_spec(4));
  ScriptedWorker w(co.endpoint, "w");
  w.ready();
  auto work = w.expect(Command::Work, 5);
  ASSERT_TRUE(work);
  const json r = ask(co.endpoint, {{"op", "cancel"}, {"job", job}});
  EXPECT_EQ(r["state"], "cancelled");
  auto cancel = w.expect(Command::Cancel, 5);
  ASSERT_TRUE(cancel);
  EXPECT_EQ(cancel->body["replica"], work->body["replica"]);
  w.result(*work, 1e6);  // arrives too late: ignored
  ASSERT_TRUE(w.expect(Command::Reply, 5));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='cancelled'"), 4);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM curves"), 0);
}

}  // namespace
}  // namespace powdem::test
