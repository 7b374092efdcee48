// The powdem client binary against a real coordinator: bad input, exit codes, --json,
// security (CURVE + ZAP), and load from several clients at once.
#include <atomic>
#include <csignal>
#include <filesystem>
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
  EXPECT_EQ(w["n"], 3);                            // replica 0 of the scripted worker is excluded:
  EXPECT_EQ(w["excluded"]["not_quasi_static"], 1);  // it flagged itself not quasi-static
  EXPECT_GT(w["mle"]["sigma0"].get<double>(), 1e6);
  EXPECT_GT(w["least_squares"]["r2"].get<double>(), 0.8);
  o = client(co, {"weibull", std::to_string(job)});
  EXPECT_NE(o.out.find("excluded: 1 not_quasi_static"), std::string::npos) << o.out;
  EXPECT_NE(o.out.find(" MPa"), std::string::npos) << o.out;
  o = client(co, {"curves", std::to_string(job), "--out", dir.file("curves")});
  EXPECT_EQ(o.code, 0);
  EXPECT_NE(read_file(dir.file("curves/replica-0003.csv")).find("strain,stress"), std::string::npos);
  o = client(co, {"jobs", "--json"});
  EXPECT_EQ(json::parse(o.out)[0]["state"], "done");
}

// `powdem weibull JOB` asks the coordinator; `--db FILE` reads the file: the same analysis
// (issue-9 format, docs/STATISTICS.md), the same exclusions, the same text, byte for byte.
TEST(Client, CoordinatorWeibullEqualsTheDatabaseFileReading) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  Output o = client(co, {"submit", dir.write("spec.json", small_spec(9).dump()), "--json"});
  ASSERT_EQ(o.code, 0) << o.err;
  const std::string job = std::to_string(json::parse(o.out)["job"].get<long long>());
  ScriptedWorker w(co.endpoint, "w");
  w.ready();
  for (int k = 0; k < 9; ++k) {
    auto work = w.expect(Command::Work, 5);
    ASSERT_TRUE(work);
    if (work->body["index"] == 1) {  // a real failure: excluded as "failed"
      w.send(Command::Failed, work->job, {{"replica", work->body["replica"]}, {"kind", "run"}, {"error", "blow-up"}});
    } else {  // index 0 flags itself not quasi-static (ScriptedWorker::result)
      w.result(*work, 1e6 * (1.0 + 0.1 * work->body["index"].get<double>() * work->body["index"].get<double>()));
    }
    ASSERT_TRUE(w.expect(Command::Reply, 5));
    w.ready();
  }
  ASSERT_TRUE(eventually([&] { return query_text(co.db, "SELECT state FROM jobs") == "done"; }, 10));
  const Output live = client(co, {"weibull", job, "--json"});
  const Output file = run({POWDEM_PATH, "weibull", job, "--db", co.db, "--json"});
  ASSERT_EQ(live.code, 0) << live.err;
  ASSERT_EQ(file.code, 0) << file.err;
  const json a = json::parse(live.out), b = json::parse(file.out);
  EXPECT_EQ(a, b) << live.out << "\n---\n" << file.out;
  EXPECT_EQ(a["n"], 7);
  EXPECT_EQ(a["excluded"]["failed"], 1);
  EXPECT_EQ(a["excluded"]["not_quasi_static"], 1);
  for (const char* key : {"least_squares", "mle", "goodness_of_fit"}) EXPECT_TRUE(a[key].is_object()) << key;
  EXPECT_TRUE(a["mle"]["sigma0_ci"].is_array());
  EXPECT_EQ(client(co, {"weibull", job}).out, run({POWDEM_PATH, "weibull", job, "--db", co.db}).out);
  // Fewer than 2 usable replicas: exit 8 both ways.
  o = client(co, {"submit", dir.write("one.json", small_spec(1).dump()), "--json"});
  const std::string lonely = std::to_string(json::parse(o.out)["job"].get<long long>());
  EXPECT_EQ(client(co, {"weibull", lonely}).code, 8);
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
  // (up to 20 s: it takes well under a second alone, and the suite runs two tests at a
  // time beside simulations; this test failed once in a full `ctest -j2`, not again in 8
  // repeats and 3 full runs, its output lost)
  for (int i = 0; i < 400 && done < 3; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  stop = true;
  worker.join();
  EXPECT_EQ(done, 3);
  EXPECT_FALSE(intruder.expect(Command::Work, 0.2));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE worker='intruder'"), 0);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM workers WHERE name='intruder'"), 0);
  EXPECT_NE(read_file(co.log).find("zap: rejected"), std::string::npos);
}

// Keys have roles (powdemd --clients / --workers; --authorized: both): a client key cannot
// act as a worker, a worker key cannot submit; refused, logged, nothing stored.
TEST(Security, ClientAndWorkerKeysHaveRoles) {
  TempDir dir;
  for (const char* k : {"server", "client", "worker", "both"}) ASSERT_EQ(run({POWDEM_PATH, "keygen", dir.file(k)}).code, 0);
  dir.write("both.keys", read_file(dir.file("both.pub")));
  Coordinator co(dir, {"--curve-key", dir.file("server.key"), "--clients", dir.file("client.pub"), "--workers",
                       dir.file("worker.pub"), "--authorized", dir.file("both.keys")});
  const auto server_pub = proto::read_public_key(dir.file("server.pub"));
  const auto client_key = proto::read_keypair(dir.file("client.key")), worker_key = proto::read_keypair(dir.file("worker.key"));
  const auto both_key = proto::read_keypair(dir.file("both.key"));
  const auto spec = dir.write("spec.json", small_spec(2).dump());
  auto as = [&](const char* key) {
    return std::vector<std::string>{"--key", dir.file(std::string(key) + ".key"), "--server-key", dir.file("server.pub")};
  };
  // A worker key cannot submit.
  std::vector<std::string> args = as("worker");
  args.insert(args.end(), {"submit", spec});
  Output o = client(co, args);
  EXPECT_NE(o.code, 0);
  EXPECT_NE(o.err.find("a worker key cannot send requests"), std::string::npos) << o.err;
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM jobs"), 0);
  args = as("client");
  args.insert(args.end(), {"submit", spec});
  ASSERT_EQ(client(co, args).code, 0);
  // A client key cannot take work, nor deliver a result.
  ScriptedWorker impostor(co.endpoint, "impostor", &client_key, server_pub);
  impostor.ready();
  EXPECT_FALSE(impostor.expect(Command::Work, 1.0));
  proto::Envelope fake;
  fake.job = "1";
  fake.body = {{"index", 0}, {"replica", 1}};
  impostor.result(fake, 1.0);
  impostor.send(Command::Failed, "1", {{"replica", 2}, {"kind", "run"}, {"error", "forged"}});
  ScriptedWorker worker(co.endpoint, "worker", &worker_key, server_pub);
  worker.ready();
  auto work = worker.expect(Command::Work, 5);
  ASSERT_TRUE(work);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state IN ('done','failed')"), 0);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM workers WHERE name='impostor'"), 0);
  const std::string log = read_file(co.log);
  EXPECT_NE(log.find("refused READY from impostor"), std::string::npos) << log;
  EXPECT_NE(log.find("refused RESULT from impostor"), std::string::npos) << log;
  EXPECT_NE(log.find("a client key cannot act as a worker"), std::string::npos) << log;
  // A key in --authorized may do both.
  RawClient both(co.endpoint, &both_key, server_pub);
  auto reply = both.request({{"op", "jobs"}});
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->command, Command::Reply);
  ScriptedWorker second(co.endpoint, "both", &both_key, server_pub);
  second.ready();
  EXPECT_TRUE(second.expect(Command::Work, 5));
}

// Issue 10, "smaller things": keygen never overwrites a key pair silently; the secret file is
// created 0600.
TEST(Security, KeygenRefusesToOverwriteWithoutForce) {
  TempDir dir;
  ASSERT_EQ(run({POWDEM_PATH, "keygen", dir.file("k")}).code, 0);
  const std::string before = read_file(dir.file("k.key"));
  const Output again = run({POWDEM_PATH, "keygen", dir.file("k")});
  EXPECT_EQ(again.code, 1);
  EXPECT_NE(again.err.find("k.key: exists"), std::string::npos) << again.err;
  EXPECT_NE(again.err.find("--force"), std::string::npos) << again.err;
  EXPECT_EQ(read_file(dir.file("k.key")), before);
  ASSERT_EQ(run({POWDEM_PATH, "keygen", dir.file("k"), "--force"}).code, 0);
  EXPECT_NE(read_file(dir.file("k.key")), before);
  EXPECT_EQ(proto::read_public_key(dir.file("k.key")), proto::read_public_key(dir.file("k.pub")));
  EXPECT_EQ(std::filesystem::status(dir.file("k.key")).permissions() & std::filesystem::perms::all,
            std::filesystem::perms::owner_read | std::filesystem::perms::owner_write);
}

// The worker, like the coordinator, refuses a non-private endpoint without keys (exit 2).
TEST(Security, WorkerRefusesAPublicEndpointWithoutKeys) {
  TempDir dir;
  const Output o = run({POWDEM_WORKER_PATH, "--connect", "tcp://192.0.2.1:5555"});
  EXPECT_EQ(o.code, 2) << o.out << o.err;
  EXPECT_NE((o.out + o.err).find("refusing to connect to tcp://192.0.2.1:5555"), std::string::npos) << o.out << o.err;
  EXPECT_EQ(run({POWDEM_WORKER_PATH, "--connect", "ipc://@powdem-abstract"}).code, 2);
}

// tcp://localhost:P is loopback (docs/SERVICE.md): powdemd binds it, clients and workers reach it.
TEST(Client, LocalhostEndpointBindsAndConnects) {
  TempDir dir;
  const std::string port = free_tcp_endpoint().substr(std::string("tcp://127.0.0.1:").size());
  Process p({POWDEMD_PATH, "--bind", "tcp://localhost:" + port, "--db", dir.file("x.db")}, dir.file("log"));
  ASSERT_TRUE(wait_ready("tcp://127.0.0.1:" + port, 10)) << read_file(dir.file("log"));
  const Output o = run({POWDEM_PATH, "--server", "tcp://localhost:" + port, "jobs", "--json"});
  EXPECT_EQ(o.code, 0) << o.err << read_file(dir.file("log"));
  EXPECT_EQ(o.out, "[]\n");
}

// Whatever bytes a spec file holds, the client answers with an exit code and a message,
// never an abort; with --json the error is valid JSON on stdout.
TEST(Client, NeverAbortsOnBadInputWithOrWithoutJson) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  const std::vector<std::string> bad = {
      std::string("{\"test\": \"crush\", \"bond_state\": \"agglomerate\", \"diameter\": 1e-7, \"\xff\xfe\": 1}"),
      std::string("{\"test\": \"crush\", \"n\xc3\": 1}"),
      "{\"test\": \"crush\", \"bond_state\": \"agglomerate\", \"diameter\": 1e-7, \"diameter\": 2e-7}",
      "{\"test\": \"crush\", \"bond_state\": \"agglomerate\", \"diameter\": 1e-7, \"x\\u0000y\": 1}",
      "{\"diameter\": 1e99999}",
      std::string(5000, '['),
      std::string("{\"a\":1}\0garbage", 16),
      "\xff",
      "",
  };
  int k = 0;
  for (const auto& text : bad) {
    const std::string file = dir.write("bad" + std::to_string(k++) + ".json", text);
    for (bool as_json : {false, true}) {
      std::vector<std::string> args = {"submit", file};
      if (as_json) args.insert(args.begin(), "--json");
      const Output o = client(co, args);
      EXPECT_EQ(o.code, 3) << file << (as_json ? " --json" : "") << ": " << o.err;  // a refused spec, never 1 or 134
      // The file is named once (read_json_file names it; the client adds nothing).
      EXPECT_EQ(o.err.find(file), o.err.rfind(file)) << o.err;
      if (as_json) {
        const json j = json::parse(o.out, nullptr, false);
        ASSERT_FALSE(j.is_discarded()) << o.out;
        EXPECT_EQ(j["exit"], o.code);
        EXPECT_TRUE(j["error"].is_string());
      }
    }
  }
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM jobs"), 0);
  // The refusals name what is wrong.
  EXPECT_NE(client(co, {"submit", dir.file("bad2.json")}).err.find("duplicate key \"diameter\""), std::string::npos);
  EXPECT_NE(client(co, {"submit", dir.file("bad3.json")}).err.find("x\\u0000y"), std::string::npos);
  EXPECT_NE(client(co, {"submit", dir.file("bad4.json")}).err.find("overflow"), std::string::npos);
  // An integer written 60.0 or 1e1 is an integer (JSON Schema draft 7).
  json ok = small_spec(1);
  ok.erase("particles");
  const std::string file = dir.write("floats.json", ok.dump().substr(0, ok.dump().size() - 1) + ", \"particles\": 60.0}");
  const Output o = client(co, {"submit", file});
  EXPECT_EQ(o.code, 0) << o.err;
  EXPECT_EQ(query_int(co.db, "SELECT particles FROM jobs"), 60);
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

namespace powdem::test {
namespace {
// Byte limits of keys and strings (issue 10; common/proto limits.hpp): refused before the
// schema, by the client and by the coordinator, naming the field, never echoing it whole.
TEST(Client, OversizedKeysAndStringsAreRefusedNamingTheField) {
  TempDir dir;
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  nlohmann::json spec = small_spec(1);
  spec["crush"][std::string(1000, 'k')] = 1;
  Output o = client(co, {"submit", dir.write("key.json", spec.dump())});
  EXPECT_EQ(o.code, 3) << o.err;
  EXPECT_NE(o.err.find("key.json: /crush/kkkk"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("key of 1000 bytes, at most 128"), std::string::npos) << o.err;
  EXPECT_LT(o.err.size(), 400u);
  spec = small_spec(1);
  spec["sample"]["sample_file"] = std::string(5000, '/');
  o = client(co, {"submit", dir.write("string.json", spec.dump())});
  EXPECT_EQ(o.code, 3) << o.err;
  EXPECT_NE(o.err.find("/sample/sample_file: string of 5000 bytes, at most 4096"), std::string::npos) << o.err;
  // The coordinator applies the same limits to what reaches it raw.
  RawClient raw(co.endpoint);
  const auto reply = raw.request({{"op", "submit"}, {"spec", spec}});
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->body["code"], "bad_spec");
  EXPECT_NE(reply->body["error"].get<std::string>().find("/sample/sample_file: string of 5000 bytes"), std::string::npos);
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM jobs"), 0);
}
}  // namespace
}  // namespace powdem::test
