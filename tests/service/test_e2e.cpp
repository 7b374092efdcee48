// End to end with real workers running real replicas (500 particles or fewer, stopped at
// the strength; packings cached once for the whole suite): results, Weibull, kill -9 of a worker, coordinator restart, SIGTERM, and
// `powdem run`.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <thread>
#include <gtest/gtest.h>
#include "harness.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;

constexpr const char* kBeat = "200";

json spec(int replicas, int particles = 300) {
  json s = small_spec(replicas, "e2e");
  s["particles"] = particles;
  return s;
}

TEST(EndToEnd, TwoWorkersResultsAndWeibull) {
  Pool pool;
  pool.add_worker("a");
  pool.add_worker("b");
  const long long job = pool.submit(spec(4, 500));
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "240"});
  ASSERT_EQ(w.code, 0) << w.err << pool.logs();
  const json results = json::parse(pool.client({"results", std::to_string(job), "--json"}).out);
  ASSERT_EQ(results.size(), 4u);
  std::set<long long> seeds;
  for (const auto& r : results) {
    EXPECT_EQ(r["state"], "done");
    EXPECT_GT(r["strength"].get<double>(), 0);
    seeds.insert(r["seed"].get<long long>());
  }
  EXPECT_EQ(seeds.size(), 4u);
  const Output wb = pool.client({"weibull", std::to_string(job), "--json"});
  ASSERT_EQ(wb.code, 0) << wb.err;
  const json fit = json::parse(wb.out);
  // Every replica is either fitted or excluded for being flagged not quasi-static.
  EXPECT_EQ(fit["n"].get<int>() + fit["excluded"]["not_quasi_static"].get<int>(), 4) << wb.out;
  EXPECT_GT(fit["mle"]["sigma0"].get<double>(), 0);
  // Both workers took part.
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(DISTINCT worker) FROM replicas"), 2);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM curves"), 4);
}

TEST(EndToEnd, KilledWorkerReplicaIsRequeuedAndStoredOnce) {
  Pool pool;
  Process& victim = pool.add_worker("victim");
  // Replicas long enough (~2-4 s each: 800 particles, the default numerics to strain 0.2)
  // that the victim is still inside its first one when it is killed 300 ms after it
  // started (300 particles stopped being enough when the engine got faster, issue 12).
  json s = spec(2, 800);
  s["crush"]["strain_max"] = 0.2;
  s["numerics"] = {{"curve_points", 50}};
  const long long job = pool.submit(s);
  // Wait until the victim is computing (a replica is running), then kill -9.
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='running'", 1, 60)) << pool.logs();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  victim.signal(SIGKILL);
  victim.wait(5);
  pool.add_worker("rescuer");
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "240"});
  ASSERT_EQ(w.code, 0) << w.err << pool.logs();
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 2);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM curves"), 2);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE attempts >= 2"), 1);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE worker='victim'"), 0);
  EXPECT_NE(read_file(pool.co.log).find("worker went silent"), std::string::npos);
}

TEST(EndToEnd, CoordinatorRestartLosesNothing) {
  Pool pool;
  pool.add_worker("w");
  const long long job = pool.submit(spec(3));
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='done'", 1, 120)) << pool.logs();
  pool.co.kill9();
  const long long done_before = query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'");
  pool.co.start();
  ASSERT_TRUE(wait_ready(pool.co.endpoint, 10));
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "240"});
  ASSERT_EQ(w.code, 0) << w.err << pool.logs();
  EXPECT_GE(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), done_before);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 3);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM curves"), 3);
}

TEST(EndToEnd, WorkerRidesOutACoordinatorOutage) {
  Pool pool;
  pool.add_worker("w");
  json longer = spec(3);
  longer["particles"] = 500;
  const long long job = pool.submit(longer);
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='running'", 1, 60)) << pool.logs();
  pool.co.kill9();
  // Down for several liveness periods: the worker backs off and reconnects; a replica that
  // finishes meanwhile is kept and resent until acknowledged.
  std::this_thread::sleep_for(std::chrono::seconds(4));
  pool.co.start();
  ASSERT_TRUE(wait_ready(pool.co.endpoint, 10));
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "240"});
  ASSERT_EQ(w.code, 0) << w.err << pool.logs();
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 3);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM curves"), 3);
  EXPECT_NE(read_file(pool.dir.file("w.log")).find("reconnecting"), std::string::npos) << pool.logs();
}

TEST(EndToEnd, SigtermFinishesTheCurrentReplicaThenExits) {
  Pool pool;
  Process& w = pool.add_worker("w");
  pool.submit(spec(2, 500));  // long enough for the signal to land inside the first replica
  // 'running' is written when the WORK is sent; a SIGTERM before the worker has read it finds
  // the worker idle, and that WORK is rightly handed back uncounted. So wait for the worker
  // to say it started.
  ASSERT_TRUE(eventually([&] { return read_file(pool.dir.file("w.log")).find(") started") != std::string::npos; }, 60))
      << pool.logs();
  w.signal(SIGTERM);
  const auto code = w.wait(120);
  ASSERT_TRUE(code.has_value()) << pool.logs();
  EXPECT_EQ(*code, 0);
  // The replica it had was finished and stored, not abandoned; it took no other.
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 1) << pool.logs();
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE state='queued'"), 1);
  EXPECT_EQ(query_int(pool.co.db, "SELECT MAX(attempts) FROM replicas"), 1);
}

TEST(EndToEnd, CancelStopsTheComputingWorker) {
  Pool pool;
  pool.add_worker("w");
  json long_job = spec(2);
  long_job["crush"]["numerics"]["stop_at_strength"] = false;
  long_job["crush"]["strain_max"] = 0.3;
  // Loaded 10x slower than the default, so that the replica is still computing when the
  // cancel comes, however fast the engine is (at the default rate it finished within the
  // 0.5 s below once the contact kernel ran AVX2).
  long_job["crush"]["numerics"]["loading_rate"] = 2e-6;
  const long long job = pool.submit(long_job);
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='running'", 1, 60)) << pool.logs();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const Output c = pool.client({"cancel", std::to_string(job)});
  ASSERT_EQ(c.code, 0) << c.err;
  const long long next = pool.submit(spec(1));
  const Output w = pool.client({"wait", std::to_string(next), "--timeout", "120"});
  EXPECT_EQ(w.code, 0) << w.err << pool.logs();
  EXPECT_EQ(pool.client({"wait", std::to_string(job)}).code, 7);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE job_id=" + std::to_string(job) +
                                      " AND state='cancelled'"), 2);
  EXPECT_NE(read_file(pool.dir.file("w.log")).find("cancelled by the coordinator"), std::string::npos) << pool.logs();
}

TEST(EndToEnd, BadSpecReachingAWorkerIsAFailureWithItsMessage) {
  Pool pool;
  pool.add_worker("w", {"--sample-dir", pool.dir.path()});  // without one, every sample file is refused
  json s = spec(1);
  s["sample"]["sample_file"] = pool.dir.file("no-such-sample.xyzr");
  const long long job = pool.submit(s);
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "60"});
  EXPECT_EQ(w.code, 6) << w.err;
  const std::string error = query_text(pool.co.db, "SELECT error FROM replicas");
  EXPECT_NE(error.find("no-such-sample.xyzr"), std::string::npos) << error;
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM crush_replicas WHERE strength IS NOT NULL"), 0);
}

TEST(EndToEnd, NumericalGuardIsAFailureWithItsMessage) {
  Pool pool;
  pool.add_worker("w");
  json s = spec(2);
  s["numerics"]["max_overlap"] = 1e-9;  // trips the overlap guard at the first step
  const long long job = pool.submit(s);
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "60"});
  EXPECT_EQ(w.code, 6) << w.err;
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM crush_replicas WHERE state='failed' AND strength IS NULL"), 2);
  EXPECT_EQ(query_int(pool.co.db, "SELECT attempts FROM replicas WHERE idx=0"), 1);  // deterministic: not retried
  const std::string error = query_text(pool.co.db, "SELECT error FROM replicas WHERE idx=0");
  EXPECT_NE(error.find("exceeds the guard"), std::string::npos) << error;
  const Output r = pool.client({"results", std::to_string(job)});
  EXPECT_NE(r.out.find("exceeds the guard"), std::string::npos) << r.out;
  EXPECT_EQ(pool.client({"weibull", std::to_string(job)}).code, 8);
}

TEST(EndToEnd, DozensOfSmallJobsFromSeveralClients) {
  Pool pool;
  pool.add_worker("a");
  pool.add_worker("b");
  json tiny = spec(1);
  tiny["particles"] = 100;
  tiny["sample"]["packing_particles"] = 1000;
  const auto file = pool.dir.write("tiny.json", tiny.dump());
  constexpr int kClients = 4, kJobsEach = 6;
  std::vector<std::thread> clients;
  std::atomic<int> ok{0};
  for (int c = 0; c < kClients; ++c)
    clients.emplace_back([&] {
      for (int j = 0; j < kJobsEach; ++j)
        if (pool.client({"submit", file}).code == 0) ++ok;
    });
  for (auto& t : clients) t.join();
  EXPECT_EQ(ok, kClients * kJobsEach);
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM jobs WHERE state='done'", kClients * kJobsEach, 240)) << pool.logs();
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM finished_replicas"), kClients * kJobsEach);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM curves"), kClients * kJobsEach);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(DISTINCT worker) FROM replicas"), 2);
}

TEST(EndToEnd, RealWorkerWithWrongKeyIsNeverGivenWork) {
  TempDir dir;
  for (const char* name : {"server", "good", "rogue"}) ASSERT_EQ(run({POWDEM_PATH, "keygen", dir.file(name)}).code, 0);
  dir.write("authorized", read_file(dir.file("good.pub")));
  Coordinator co(dir, {"--heartbeat-ms", kBeat, "--curve-key", dir.file("server.key"), "--authorized",
                       dir.file("authorized")});
  auto worker = [&](const std::string& name, const std::string& key) {
    return Process({POWDEM_WORKER_PATH, "--connect", co.endpoint, "--heartbeat-ms", kBeat, "--name", name, "--key",
                    dir.file(key + ".key"), "--server-key", dir.file("server.pub")},
                   dir.file(name + ".log"), {{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  };
  const std::vector<std::string> curve = {"--key", dir.file("good.key"), "--server-key", dir.file("server.pub")};
  auto client = [&](std::vector<std::string> args) {
    args.insert(args.begin(), curve.begin(), curve.end());
    args.insert(args.begin(), {POWDEM_PATH, "--server", co.endpoint});
    return run(args);
  };
  Process rogue = worker("rogue", "rogue");
  const Output s = client({"submit", dir.write("spec.json", spec(2).dump()), "--json"});
  ASSERT_EQ(s.code, 0) << s.err;
  std::this_thread::sleep_for(std::chrono::seconds(2));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='queued'"), 2);
  EXPECT_EQ(json::parse(client({"workers", "--json"}).out).size(), 0u);
  Process good = worker("good", "good");
  const Output w = client({"wait", "1", "--timeout", "120"});
  EXPECT_EQ(w.code, 0) << w.err;
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE worker='good' AND state='done'"), 2);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM workers WHERE name='rogue'"), 0);
  EXPECT_NE(read_file(co.log).find("zap: rejected"), std::string::npos);
}

TEST(EndToEnd, ResultsDoNotDependOnWhichWorkerRanAReplica) {
  Pool pool;
  pool.add_worker("a");
  pool.add_worker("b");
  const long long first = pool.submit(spec(3));
  const long long second = pool.submit(spec(3));  // same spec, same job seed
  for (long long job : {first, second})
    ASSERT_EQ(pool.client({"wait", std::to_string(job), "--timeout", "240"}).code, 0) << pool.logs();
  // Round robin interleaves the two jobs over both workers, so the same index ran on
  // different workers at different times; seeds and strengths must still agree.
  const json a = json::parse(pool.client({"results", std::to_string(first), "--json"}).out);
  const json b = json::parse(pool.client({"results", std::to_string(second), "--json"}).out);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  int other_worker = 0;
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a[i]["seed"], b[i]["seed"]);
    EXPECT_EQ(a[i]["strength"], b[i]["strength"]) << "replica " << i;
    other_worker += a[i]["worker"] != b[i]["worker"];
  }
  EXPECT_NE(a[0]["seed"], a[1]["seed"]);
  std::printf("[ info ] %d of 3 replica pairs ran on different workers\n", other_worker);
}

// Workers on hosts with different CPUs: each says which force kernel it runs (`workers`),
// and a replica gives the same strength whichever kernel ran it (the engine's kernels do
// the same IEEE operations in the same order: docs/MODEL.md, Determinism). The same job
// runs first on a worker with the CPU's best kernel alone, then on one made to run the
// baseline kernel (POWDEM_ISA=generic).
TEST(EndToEnd, EitherForceKernelGivesTheSameResultsAndWorkersSayWhichTheyRun) {
  Pool pool;
  Process& best = pool.add_worker("best");
  json w = json::array();
  ASSERT_TRUE(eventually([&] { return (w = json::parse(pool.client({"workers", "--json"}).out)).size() == 1; }, 20))
      << pool.logs();
  const std::string best_kernel = w[0]["kernel"].get<std::string>();
  EXPECT_TRUE(best_kernel == "avx2" || best_kernel == "generic") << best_kernel;
  const long long first = pool.submit(spec(3));
  ASSERT_EQ(pool.client({"wait", std::to_string(first), "--timeout", "240"}).code, 0) << pool.logs();
  best.signal(SIGTERM);
  ASSERT_TRUE(best.wait(30).has_value());

  pool.add_worker("generic", {}, {{"POWDEM_ISA", "generic"}});
  const long long second = pool.submit(spec(3));  // same spec, same job seed
  ASSERT_EQ(pool.client({"wait", std::to_string(second), "--timeout", "240"}).code, 0) << pool.logs();
  w = json::parse(pool.client({"workers", "--json"}).out);
  const auto g = std::find_if(w.begin(), w.end(), [](const json& x) { return x["name"] == "generic"; });
  ASSERT_NE(g, w.end()) << w.dump();
  EXPECT_EQ((*g)["kernel"], "generic");
  const Output text = pool.client({"workers"});
  EXPECT_NE(text.out.find("KERNEL"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("generic "), std::string::npos) << text.out;

  const json a = json::parse(pool.client({"results", std::to_string(first), "--json"}).out);
  const json b = json::parse(pool.client({"results", std::to_string(second), "--json"}).out);
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a[i]["worker"], "best");
    EXPECT_EQ(b[i]["worker"], "generic");
    EXPECT_EQ(a[i]["seed"], b[i]["seed"]);
    EXPECT_EQ(a[i]["strength"], b[i]["strength"]) << "replica " << i << " (" << best_kernel << " against generic)";
  }
}

TEST(EndToEnd, WorkerHelp) { EXPECT_EQ(run({POWDEM_WORKER_PATH, "--help"}).code, 0); }

TEST(EndToEnd, PowdemRunLocalPool) {
  TempDir dir;
  // Five replicas: about one in four of these small fast-preset replicas is flagged not
  // quasi-static and left out of the fit (2 of 8 measured), and the fit needs two.
  const auto spec_file = dir.write("spec.json", spec(5).dump());
  const Output o = run({POWDEM_PATH, "run", spec_file, "--workers", "2"}, {{"POWDEM_CACHE", POWDEM_TEST_CACHE}},
                       dir.path());
  ASSERT_EQ(o.code, 0) << o.out << o.err << read_file(dir.file("powdem-run.log"));
  EXPECT_NE(o.out.find("Weibull (n = "), std::string::npos) << o.out;
  EXPECT_NE(o.out.find(" MPa"), std::string::npos) << o.out;
  EXPECT_EQ(query_int(dir.file("powdem.db"), "SELECT COUNT(*) FROM finished_replicas"), 5);
  EXPECT_NE(read_file(dir.file("powdem-job-1/results.json")).find("\"done\""), std::string::npos);
  // One non-empty CSV per finished replica, the same text as the database holds.
  const long long finished = query_int(dir.file("powdem.db"), "SELECT COUNT(*) FROM finished_replicas");
  std::vector<std::string> files;
  for (const auto& f : std::filesystem::directory_iterator(dir.file("powdem-job-1/curves")))
    files.push_back(f.path().filename().string());
  std::sort(files.begin(), files.end());
  ASSERT_EQ(static_cast<long long>(files.size()), finished);
  for (long long i = 0; i < finished; ++i) {
    char name[64];
    std::snprintf(name, sizeof name, "replica-%04lld.csv", i);
    ASSERT_EQ(files[i], name);
    const std::string csv = read_file(dir.file("powdem-job-1/curves/" + files[i]));
    EXPECT_EQ(csv.rfind("strain,stress", 0), 0u) << files[i] << ": " << csv.substr(0, 80);
    EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 2) << files[i];
    EXPECT_EQ(csv, query_text(dir.file("powdem.db"), "SELECT c.csv FROM curves c JOIN replicas r ON r.id = c.replica_id "
                                                     "WHERE r.idx = " + std::to_string(i)));
  }
}

}  // namespace
}  // namespace powdem::test
