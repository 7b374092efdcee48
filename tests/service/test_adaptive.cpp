// Adaptive replica count (docs/SERVICE.md, Adaptive replica count) through a real powdemd,
// with scripted workers whose strengths the test chooses: an easy condition stops at
// min_replicas used replicas (the queued ones cancelled, a running one kept), a hopeless
// target runs to the maximum.
#include <gtest/gtest.h>
#include "harness.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;
using proto::Command;

Output client(const Coordinator& co, std::vector<std::string> args) {
  args.insert(args.begin(), {POWDEM_PATH, "--server", co.endpoint});
  return run(args);
}

long long submit(const Coordinator& co, const TempDir& dir, const json& spec) {
  const Output o = client(co, {"--json", "submit", dir.write("spec.json", spec.dump())});
  EXPECT_EQ(o.code, 0) << o.err;
  return o.code == 0 ? json::parse(o.out)["job"].get<long long>() : -1;
}

// Strengths within +-1 % of 10 MPa: a Weibull modulus in the hundreds, a narrow interval.
double narrow(long long index) { return 1e7 * (1.0 + 0.01 * static_cast<double>((index * 7) % 11 - 5) / 5.0); }

json status(const Coordinator& co, long long job) {
  const Output o = client(co, {"--json", "status", std::to_string(job)});
  EXPECT_EQ(o.code, 0) << o.err;
  return o.code == 0 ? json::parse(o.out) : json();
}

TEST(Adaptive, EasyConditionStopsAtMinReplicasAndKeepsTheRunningOne) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", "1000", "--liveness", "30"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  json spec = small_spec(30, "adaptive-easy");
  spec["adaptive"] = {{"rel_halfwidth", 0.5}, {"min_replicas", 5}};
  const long long job = submit(co, dir, spec);
  // The stored spec keeps the block, min_replicas as written.
  EXPECT_EQ(json::parse(query_text(co.db, "SELECT spec FROM jobs"))["adaptive"]["min_replicas"], 5);

  // `slow` takes replica 0 and holds it; `fast` returns the others one by one.
  ScriptedWorker slow(co.endpoint, "slow"), fast(co.endpoint, "fast");
  slow.ready();
  auto held = slow.expect(Command::Work, 5);
  ASSERT_TRUE(held);
  ASSERT_EQ(held->body["index"], 0);
  fast.ready();
  std::vector<long long> returned;
  while (true) {
    auto work = fast.expect(Command::Work, 3);
    if (!work) break;  // nothing left to dispatch: the job stopped
    const long long index = work->body["index"].get<long long>();
    fast.result(*work, narrow(index));
    ASSERT_TRUE(fast.expect(Command::Reply, 5));
    returned.push_back(index);
    ASSERT_LE(returned.size(), 29u) << "never stopped";
    fast.ready();
  }
  // Replicas 1..5 are used (5 = min_replicas; replica 0 is still running): stopped there.
  EXPECT_EQ(returned, (std::vector<long long>{1, 2, 3, 4, 5}));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='cancelled'"), 24);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='cancelled' AND error LIKE 'adaptive stop: 95 %'"), 24);
  json s = status(co, job);
  EXPECT_EQ(s["state"], "running");  // replica 0 runs on
  EXPECT_EQ(s["stopped_early"], true);
  EXPECT_EQ(s["adaptive"]["used"], (json{1, 2, 3, 4, 5}));
  EXPECT_EQ(s["adaptive"]["n"], 5);
  EXPECT_EQ(s["adaptive"]["cancelled"], 24);
  EXPECT_NE(s["stop_reason"].get<std::string>().find("within +- 0.5 x sigma_0"), std::string::npos) << s.dump();
  EXPECT_LE(s["adaptive"]["sigma0_ci"][0].get<double>(), s["adaptive"]["sigma0"].get<double>());

  // The running replica is let finish and kept (it flags itself not quasi-static:
  // ScriptedWorker::result, so it is stored but excluded from the fit).
  slow.result(*held, narrow(0));
  ASSERT_TRUE(slow.expect(Command::Reply, 5));
  ASSERT_TRUE(eventually([&] { return query_text(co.db, "SELECT state FROM jobs") == "done"; }, 10));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 6);
  s = status(co, job);
  EXPECT_EQ(s["stopped_early"], true);
  EXPECT_EQ(s["done"], 6);
  const Output w = client(co, {"--json", "weibull", std::to_string(job)});
  ASSERT_EQ(w.code, 0) << w.err;
  EXPECT_EQ(json::parse(w.out)["n"], 5);
  EXPECT_EQ(json::parse(w.out)["excluded"]["cancelled"], 24);
  // `wait` on a job that stopped early: done, exit 0.
  EXPECT_EQ(client(co, {"wait", std::to_string(job)}).code, 0);
}

TEST(Adaptive, HopelessTargetRunsToTheMaximum) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  json spec = small_spec(8, "adaptive-hopeless");
  spec["adaptive"] = {{"rel_halfwidth", 1e-6}};  // min_replicas: the default, 10 > 8: never checked
  long long job = submit(co, dir, spec);
  ScriptedWorker w(co.endpoint, "w");
  w.ready();
  for (int k = 0; k < 8; ++k) {
    auto work = w.expect(Command::Work, 5);
    ASSERT_TRUE(work);
    w.result(*work, narrow(work->body["index"].get<long long>()));
    ASSERT_TRUE(w.expect(Command::Reply, 5));
    w.ready();
  }
  ASSERT_TRUE(eventually([&] { return query_text(co.db, "SELECT state FROM jobs WHERE id=1") == "done"; }, 10));
  json s = status(co, job);
  EXPECT_EQ(s["stopped_early"], false);
  EXPECT_EQ(s["adaptive"]["stopped_early"], false);
  EXPECT_EQ(s["adaptive"]["min_replicas"], 10);  // the schema's default, stored
  EXPECT_EQ(s["done"], 8);
  EXPECT_EQ(s["cancelled"], 0);

  // min_replicas 5, rel_halfwidth 1e-6: checked after every result, never holds.
  spec["adaptive"] = {{"rel_halfwidth", 1e-6}, {"min_replicas", 5}};
  job = submit(co, dir, spec);
  for (int k = 0; k < 8; ++k) {
    auto work = w.expect(Command::Work, 5);
    ASSERT_TRUE(work);
    w.result(*work, narrow(work->body["index"].get<long long>()));
    ASSERT_TRUE(w.expect(Command::Reply, 5));
    w.ready();
  }
  ASSERT_TRUE(eventually([&] { return query_text(co.db, "SELECT state FROM jobs WHERE id=2") == "done"; }, 10));
  s = status(co, job);
  EXPECT_EQ(s["stopped_early"], false);
  EXPECT_EQ(s["done"], 8);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM adaptive_stops"), 0);
}

// The same with real workers running real 200-particle replicas: rel_halfwidth 0.5 stops
// near min_replicas (5) of 16, 1e-6 runs all 6.
TEST(Adaptive, RealWorkersStopEarlyOnAnEasyTargetAndRunToTheMaximumOnAHopelessOne) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", "200", "--liveness", "10"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  std::vector<Process> workers;
  for (const char* name : {"w1", "w2"})
    workers.emplace_back(std::vector<std::string>{POWDEM_WORKER_PATH, "--connect", co.endpoint, "--threads", "1",
                                                  "--heartbeat-ms", "200", "--name", name},
                         dir.file(std::string(name) + ".log"),
                         std::map<std::string, std::string>{{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  json spec = small_spec(16, "adaptive-real-easy");
  spec["particles"] = 200;
  spec["adaptive"] = {{"rel_halfwidth", 0.5}, {"min_replicas", 5}};
  const long long easy = submit(co, dir, spec);
  spec = small_spec(6, "adaptive-real-hopeless");
  spec["particles"] = 200;
  spec["adaptive"] = {{"rel_halfwidth", 1e-6}, {"min_replicas", 5}};
  const long long hopeless = submit(co, dir, spec);
  for (long long job : {easy, hopeless}) {
    const Output w = client(co, {"wait", std::to_string(job), "--timeout", "200"});
    ASSERT_EQ(w.code, 0) << w.err << read_file(co.log);
  }
  json s = status(co, easy);
  EXPECT_EQ(s["state"], "done");
  EXPECT_EQ(s["stopped_early"], true) << s.dump();
  EXPECT_GE(s["adaptive"]["n"].get<long long>(), 5);
  EXPECT_GT(s["cancelled"].get<long long>(), 0);
  EXPECT_EQ(s["done"].get<long long>() + s["failed"].get<long long>() + s["cancelled"].get<long long>(), 16);
  // The decision's replicas are done ones, recorded by index.
  for (const auto& i : s["adaptive"]["used"])
    EXPECT_EQ(query_text(co.db, "SELECT state FROM replicas WHERE job_id=" + std::to_string(easy) +
                                    " AND idx=" + std::to_string(i.get<long long>())), "done");
  s = status(co, hopeless);
  EXPECT_EQ(s["stopped_early"], false);
  EXPECT_EQ(s["cancelled"], 0);
  EXPECT_EQ(s["done"].get<long long>() + s["failed"].get<long long>(), 6);
}

TEST(Adaptive, SpecsWithoutTheBlockStayWithoutItAndBadBlocksAreRefused) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  (void)submit(co, dir, small_spec(2));
  EXPECT_FALSE(json::parse(query_text(co.db, "SELECT spec FROM jobs"))/*stored as written*/.contains("adaptive"));
  json spec = small_spec(20);
  spec["adaptive"] = {{"min_replicas", 5}};
  Output o = client(co, {"submit", dir.write("bad.json", spec.dump())});
  EXPECT_EQ(o.code, 3);
  EXPECT_NE(o.err.find("/adaptive"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("rel_halfwidth"), std::string::npos) << o.err;
  spec["adaptive"] = {{"rel_halfwidth", 0.1}, {"min_replicas", 4}};
  o = client(co, {"submit", dir.write("bad.json", spec.dump())});
  EXPECT_EQ(o.code, 3);
  EXPECT_NE(o.err.find("/adaptive/min_replicas"), std::string::npos) << o.err;
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM jobs"), 1);
}

}  // namespace
}  // namespace powdem::test
