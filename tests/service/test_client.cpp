// The powdem client binary against a real coordinator: bad input, exit codes, --json,
// security (CURVE + ZAP), and load from several clients at once.
#include <atomic>
#include <csignal>
#include <thread>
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

// Finishes every replica it is given with strength 1e6 * (1 + index) until stopped.
void serve(const std::string& endpoint, const std::string& name, std::atomic<bool>& stop, std::atomic<int>& done,
           const proto::KeyPair* key = nullptr, const std::string& server_key = {}) {
  ScriptedWorker w(endpoint, name, key, server_key);
  w.ready();
  while (!stop) {
    auto work = w.expect(Command::Work, 0.2);
    if (!work) continue;
    w.result(*work, 1e6 * (1.0 + work->body["index"].get<double>()));
    if (w.expect(Command::Reply, 5)) ++done;
    w.ready();
  }
}

TEST(Client, HelpEverywhere) {
  for (const char* sub : {"submit", "status", "wait", "jobs", "workers", "results", "weibull", "curves", "cancel",
                          "run", "keygen"}) {
    const Output o = run({POWDEM_PATH, sub, "--help"});
    EXPECT_EQ(o.code, 0) << sub;
    EXPECT_NE(o.out.find("Usage"), std::string::npos) << sub;
  }
  EXPECT_EQ(run({POWDEMD_PATH, "--help"}).code, 0);
  EXPECT_EQ(run({POWDEM_PATH, "frobnicate"}).code, 2);
}

TEST(Client, BadInputIsRefusedWithAClearMessageAndNothingStored) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  const auto bad = dir.write("bad.json", R"({"test": "crush", "bond_state": "agglomerate", "diameter": -1e-7})");
  Output o = client(co, {"submit", bad});
  EXPECT_EQ(o.code, 3);
  EXPECT_NE(o.err.find("bad.json: /diameter: must be >= 1e-09 (minimum), got -1e-07"), std::string::npos) << o.err;
  const auto malformed = dir.write("malformed.json", R"({"test": "crush", "bond_state": )");
  o = client(co, {"submit", malformed});
  EXPECT_EQ(o.code, 3);
  EXPECT_NE(o.err.find("malformed.json: malformed JSON at byte"), std::string::npos) << o.err;
  const auto unknown = dir.write("unknown.json", R"({"test": "crush", "bond_state": "agglomerate", "diameter": 1e-7,
                                                     "numerics": {"timestep": 1e-12}})");
  o = client(co, {"submit", unknown});
  EXPECT_EQ(o.code, 3);
  EXPECT_NE(o.err.find("/numerics/timestep: unknown field"), std::string::npos) << o.err;
  o = client(co, {"submit", dir.file("missing.json")});
  EXPECT_EQ(o.code, 3);
  EXPECT_NE(o.err.find("missing.json: cannot open file"), std::string::npos) << o.err;
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM jobs"), 0);
  o = client(co, {"status", "42"});
  EXPECT_EQ(o.code, 4);
  EXPECT_NE(o.err.find("no job 42"), std::string::npos);
  o = run({POWDEM_PATH, "--server", free_tcp_endpoint(), "--timeout-ms", "300", "jobs"});
  EXPECT_EQ(o.code, 5);
  EXPECT_NE(o.err.find("no answer from the coordinator"), std::string::npos);
}

TEST(Client, JsonOutputsForScripts) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  const auto spec = dir.write("spec.json", small_spec(4).dump());
  Output o = client(co, {"submit", spec, "--json"});
  ASSERT_EQ(o.code, 0) << o.err;
  const long long job = json::parse(o.out)["job"].get<long long>();
  std::atomic<bool> stop{false};
  std::atomic<int> done{0};
  std::thread worker(serve, co.endpoint, "w", std::ref(stop), std::ref(done), nullptr, std::string());
  o = client(co, {"wait", std::to_string(job), "--timeout", "30"});
  stop = true;
  worker.join();
  EXPECT_EQ(o.code, 0) << o.err;
  o = client(co, {"results", std::to_string(job), "--json"});
  ASSERT_EQ(o.code, 0);
  const json results = json::parse(o.out);
  ASSERT_EQ(results.size(), 4u);
  for (const auto& r : results) {
    EXPECT_EQ(r["state"], "done");
    EXPECT_TRUE(r["seed"].is_number_integer());
    EXPECT_DOUBLE_EQ(r["strength"].get<double>(), 1e6 * (1 + r["index"].get<double>()));
  }
  // Text: the common columns, then the crush view's headline fields.
  o = client(co, {"results", std::to_string(job)});
  ASSERT_EQ(o.code, 0);
  EXPECT_EQ(o.out.rfind("INDEX", 0), 0u) << o.out;
  const std::string header = o.out.substr(0, o.out.find('\n'));
  std::size_t at = 0;
  for (const char* col : {"SEED", "STATE", "STRENGTH", "STRAIN_AT_STRENGTH", "BEHAVIOUR", "FRAGMENTS", " D ", " Z ",
                          "WALL_TIME", "ERROR"}) {
    const auto found = header.find(col, at);
    EXPECT_NE(found, std::string::npos) << col << " in " << header;
    if (found != std::string::npos) at = found;
  }
  EXPECT_NE(o.out.find("agglomerate"), std::string::npos) << o.out;
  o = client(co, {"weibull", std::to_string(job), "--json"});
  ASSERT_EQ(o.code, 0) << o.err;
  const json w = json::parse(o.out);
  EXPECT_EQ(w["n"], 4);
  EXPECT_GT(w["sigma0"].get<double>(), 1e6);
  EXPECT_GT(w["m"].get<double>(), 0);
  EXPECT_GT(w["r2"].get<double>(), 0.8);
  EXPECT_EQ(w["not_quasi_static"], 1);  // replica 0 of the scripted worker
  o = client(co, {"weibull", std::to_string(job)});
  EXPECT_NE(o.out.find("1 of these replicas flagged themselves not quasi-static"), std::string::npos) << o.out;
  o = client(co, {"curves", std::to_string(job), "--out", dir.file("curves")});
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(read_file(dir.file("curves/replica-0003.csv")).find("strain,stress"), std::string::npos);
  o = client(co, {"jobs", "--json"});
  EXPECT_EQ(json::parse(o.out)[0]["state"], "done");
}

TEST(Security, PublicAddressNeedsKeys) {
  TempDir dir;
  Process p({POWDEMD_PATH, "--bind", "tcp://0.0.0.0:0", "--db", dir.file("x.db")}, dir.file("log"));
  EXPECT_EQ(p.wait(10), 2);
  EXPECT_NE(read_file(dir.file("log")).find("refusing to bind tcp://0.0.0.0:0"), std::string::npos);
}

TEST(Security, WorkerWithWrongKeyIsNeverGivenWork) {
  TempDir dir;
  ASSERT_EQ(run({POWDEM_PATH, "keygen", dir.file("server")}).code, 0);
  ASSERT_EQ(run({POWDEM_PATH, "keygen", dir.file("good")}).code, 0);
  ASSERT_EQ(run({POWDEM_PATH, "keygen", dir.file("rogue")}).code, 0);
  dir.write("authorized", read_file(dir.file("good.pub")));
  Coordinator co(dir, {"--curve-key", dir.file("server.key"), "--authorized", dir.file("authorized")});
  const auto server_pub = proto::read_public_key(dir.file("server.pub"));
  const auto good = proto::read_keypair(dir.file("good.key")), rogue = proto::read_keypair(dir.file("rogue.key"));
  const auto spec = dir.write("spec.json", small_spec(3).dump());
  // A client without a key, or with a rogue key, gets no answer.
  Output o = client(co, {"--timeout-ms", "500", "submit", spec});
  EXPECT_EQ(o.code, 5) << o.err;
  o = client(co, {"--timeout-ms", "500", "--key", dir.file("rogue.key"), "--server-key", dir.file("server.pub"),
                  "submit", spec});
  EXPECT_EQ(o.code, 5) << o.err;
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM jobs"), 0);
  o = client(co, {"--key", dir.file("good.key"), "--server-key", dir.file("server.pub"), "submit", spec});
  ASSERT_EQ(o.code, 0) << o.err;
  ScriptedWorker intruder(co.endpoint, "intruder", &rogue, server_pub);
  intruder.ready();
  EXPECT_FALSE(intruder.expect(Command::Work, 1.5));
  std::atomic<bool> stop{false};
  std::atomic<int> done{0};
  std::thread worker(serve, co.endpoint, "trusted", std::ref(stop), std::ref(done), &good, server_pub);
  for (int i = 0; i < 100 && done < 3; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  stop = true;
  worker.join();
  EXPECT_EQ(done, 3);
  EXPECT_FALSE(intruder.expect(Command::Work, 0.2));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE worker='intruder'"), 0);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM workers WHERE name='intruder'"), 0);
  EXPECT_NE(read_file(co.log).find("zap: rejected"), std::string::npos);
}

TEST(Load, DozensOfJobsFromSeveralClientsAllComplete) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  constexpr int kClients = 4, kJobsEach = 10, kReplicas = 5;
  const auto spec = dir.write("spec.json", small_spec(kReplicas).dump());
  std::atomic<bool> stop{false};
  std::atomic<int> done{0};
  std::vector<std::thread> workers;
  for (int i = 0; i < 3; ++i)
    workers.emplace_back(serve, co.endpoint, "load-" + std::to_string(i), std::ref(stop), std::ref(done), nullptr,
                         std::string());
  const auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> clients;
  std::atomic<int> submitted{0};
  for (int c = 0; c < kClients; ++c)
    clients.emplace_back([&] {
      for (int j = 0; j < kJobsEach; ++j)
        if (client(co, {"submit", spec}).code == 0) ++submitted;
    });
  for (auto& t : clients) t.join();
  const int total = kClients * kJobsEach * kReplicas;
  for (int i = 0; i < 600 && done < total; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  stop = true;
  for (auto& t : workers) t.join();
  EXPECT_EQ(submitted, kClients * kJobsEach);
  EXPECT_EQ(done, total);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM jobs WHERE state='done'"), kClients * kJobsEach);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM finished_replicas"), total);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM curves"), total);
  // Benchmark: replicas of zero compute, so this is the coordinator's cost per replica
  // (dispatch, result storage, two transactions) plus the client processes' start-up.
  std::printf("[ load ] %d jobs, %d replicas in %.2f s: %.2f ms per replica end to end\n", kClients * kJobsEach,
              total, seconds, 1000 * seconds / total);
}

}  // namespace
}  // namespace powdem::test
