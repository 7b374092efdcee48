// Issue 10 against running processes: a seeded fuzz of the wire (a few hundred hostile
// messages and specs to a powdemd with a real worker, and to a real worker from a fake
// coordinator): both stay up and nothing is stored; a coordinator stopped for 7 s (SIGSTOP)
// loses, doubles and burns nothing and registers no phantom workers; a database that is not
// powdem's is refused, named, and left as it was.
#include <csignal>
#include <random>
#include <zmq_addon.hpp>
#include "harness.hpp"
#include "store.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;
using proto::Command;

constexpr std::uint64_t kSeed = 20261215;

std::string random_bytes(std::mt19937_64& rng, std::size_t max_len) {
  std::string s(std::uniform_int_distribution<std::size_t>(0, max_len)(rng), '\0');
  for (auto& c : s) c = static_cast<char>(rng() & 0xFF);
  return s;
}

// JSON texts of every hostile kind of the issue: invalid UTF-8, numbers that overflow,
// duplicate keys, bytes after the value (a NUL and more), NUL in strings, bad syntax, depth.
std::vector<std::string> hostile_bodies() {
  std::vector<std::string> b = {
      "", "1e99999", "{\"a\": 1e99999}", "{\"a\": [1, -1e400]}", "{\"n\": " + std::string(5000, '9') + "}",
      "\"\xff\"", "{\"x\": \"\xc3\x28\"}", "{\"\xfe\": 1}", "{\"x\": \"\xed\xa0\x80\"}", "{\"x\": \"\\ud800\"}",
      std::string("{\"x\": \"a\0b\"}", 12), std::string("\0", 1), std::string("{}\0trailing", 11), "{\"a\":1} {}",
      "{\"a\":1, \"a\":2}", "{\"op\": \"jobs\", \"op\": \"submit\"}", "{\"a\":", "{,}", "{\"a\":nan}", "{\"a\":01}",
      std::string(100000, '['), "null", "[]", "42", "{\"x\": \"\\u0000\"}",
  };
  return b;
}

// Specs a client could send: valid JSON, hostile content (schema-invalid, over the budget,
// NUL, overflowing integers written as text is in hostile_bodies).
json hostile_spec(std::mt19937_64& rng) {
  json s = {{"test", "crush"}, {"bond_state", "agglomerate"}, {"diameter", 1e-7}, {"particles", 60},
            {"sample", {{"packing_particles", 2000}}}};
  const auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  const std::vector<std::pair<std::string, json>> edits = {
      {"/crush/numerics/loading_rate", 1e-320}, {"/numerics/dt_safety", 1e-9}, {"/crush/numerics/inertial_number", 1e-9},
      {"/material/E", 2.0}, {"/diameter", -1}, {"/particles", 1e12}, {"/particles", "sixty"}, {"/replicas", 0},
      {"/timestep", 1}, {"/sample/sample_file", std::string("a\0/etc/passwd", 13)}, {"/name", std::string(300, 'n')},
      {"/material/nu", 0.5}, {"/test", "tumble"}, {"/crush/strain_max", 7}, {"/seed", -1},
      {"/" + std::string(200, 'k'), 1}, {"/material/mu", nullptr}, {"/compact", json::object()},
      {"/particles", 3000}, {"/crush/snapshot_strains", json::array({0.5})}};
  const int n = 1 + static_cast<int>(pick(3));
  for (int k = 0; k < n; ++k) {
    const auto& [pointer, value] = edits[pick(edits.size())];
    s[json::json_pointer(pointer)] = value;
  }
  return s;
}

std::vector<std::string> hostile_frames(std::mt19937_64& rng) {
  static const auto bodies = hostile_bodies();
  const auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  const std::string commands = std::string("\x01\x02\x03\x04\x05\x06\x10\x11\x20\x21\x22\x00\x7f\xff", 14);
  switch (pick(5)) {
    case 0: {  // random frames
      std::vector<std::string> f(1 + pick(6));
      for (auto& x : f) x = random_bytes(rng, 64);
      return f;
    }
    case 1:  // a well-formed header and a hostile body
      return {std::string(proto::kProtocol), std::string(1, commands[pick(commands.size())]),
              pick(4) ? "" : std::to_string(pick(100)), bodies[pick(bodies.size())]};
    case 2:  // a request whose spec is hostile
      return {std::string(proto::kProtocol), std::string(1, '\x20'), "",
              json{{"op", pick(2) ? "submit" : "study_submit"}, {"spec", hostile_spec(rng)},
                   {"study", {{"name", "s"}}}, {"points", json::array({{{"values", json::object()}, {"spec", hostile_spec(rng)}}})}}
                  .dump(-1, ' ', false, json::error_handler_t::replace)};
    case 3: {  // a request with a hostile body text spliced into a submit
      std::string body = bodies[pick(bodies.size())];
      return {std::string(proto::kProtocol), std::string(1, '\x20'), "", "{\"op\": \"submit\", \"spec\": " + body + "}"};
    }
    default:  // wrong frame counts, wrong tags
      return {pick(2) ? std::string("POWDEM0") : std::string(proto::kProtocol) + "\0", std::string(1, commands[pick(commands.size())])};
  }
}

TEST(Fuzz, RunningCoordinatorAndWorkerSurviveHostileMessagesAndStoreNothing) {
  const auto t0 = std::chrono::steady_clock::now();
  Pool pool;
  Process& worker = pool.add_worker("fuzzed-pool-worker");
  ASSERT_TRUE(eventually([&] { return query_int(pool.co.db, "SELECT COUNT(*) FROM workers") == 1; }, 10));
  std::mt19937_64 rng(kSeed);
  int sent = 0, answered = 0;
  {
    RawClient raw(pool.co.endpoint);
    for (int i = 0; i < 400; ++i) {
      raw.send_raw(hostile_frames(rng));
      ++sent;
      while (raw.receive(0)) ++answered;
      if (i % 50 == 49) {
        ASSERT_TRUE(pool.co.process.running()) << "powdemd died after " << sent << " messages\n" << pool.logs();
        ASSERT_TRUE(worker.running()) << pool.logs();
      }
    }
    // The spec texts through the client, which must not abort either.
    for (int i = 0; i < 40; ++i) {
      const std::string text = i % 2 ? hostile_bodies()[i % hostile_bodies().size()]
                                     : hostile_spec(rng).dump(-1, ' ', false, json::error_handler_t::replace);
      std::vector<std::string> args;
      if (i % 2 == 0) args.push_back("--json");
      args.insert(args.end(), {"submit", pool.dir.write("h.json", text)});
      const Output o = pool.client(args);
      EXPECT_EQ(o.code, 3) << text.substr(0, 200) << ": " << o.err;
    }
    while (raw.receive(200)) ++answered;
  }
  EXPECT_GT(answered, 100);  // bad requests get an ERROR, not silence
  ASSERT_TRUE(pool.co.process.running()) << pool.logs();
  ASSERT_TRUE(worker.running()) << pool.logs();
  // Nothing stored; the coordinator still answers and the worker is still its worker.
  RawClient check(pool.co.endpoint);
  const auto jobs = check.request({{"op", "jobs"}});
  ASSERT_TRUE(jobs);
  EXPECT_EQ(jobs->body["jobs"], json::array());
  for (const char* table : {"jobs", "replicas", "curves", "leases", "studies", "study_points"})
    EXPECT_EQ(query_int(pool.co.db, std::string("SELECT COUNT(*) FROM ") + table), 0) << table;
  const auto workers = check.request({{"op", "workers"}});
  ASSERT_TRUE(workers);
  bool listed = false;
  for (const auto& w : workers->body["workers"]) listed = listed || w["name"] == "fuzzed-pool-worker";
  EXPECT_TRUE(listed) << workers->body.dump();
  // And it still runs a job.
  const long long job = pool.submit(small_spec(1));
  EXPECT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='done' AND job_id=" + std::to_string(job), 1, 60))
      << pool.logs();
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 120.0);
}

// The worker's side: a fake coordinator (a ROUTER the worker connects to) sends it hostile
// frames and WORK with hostile bodies; it stays up, answers bad WORK with FAILED, and keeps
// heartbeating.
TEST(Fuzz, RunningWorkerSurvivesAHostileCoordinator) {
  TempDir dir;
  zmq::context_t ctx;
  zmq::socket_t router(ctx, zmq::socket_type::router);
  router.set(zmq::sockopt::linger, 0);
  const std::string endpoint = free_tcp_endpoint();
  router.bind(endpoint);
  Process worker({POWDEM_WORKER_PATH, "--connect", endpoint, "--threads", "1", "--heartbeat-ms", "200", "--name", "target"},
                 dir.file("worker.log"), {{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  auto next = [&](double timeout_s) -> std::optional<proto::Routed> {
    zmq::pollitem_t items[] = {{router.handle(), 0, ZMQ_POLLIN, 0}};
    zmq::poll(items, 1, std::chrono::milliseconds(static_cast<long>(timeout_s * 1000)));
    if (!(items[0].revents & ZMQ_POLLIN)) return std::nullopt;
    return proto::receive_routed(router);
  };
  std::optional<proto::Routed> hello;
  for (int k = 0; k < 50 && !(hello && hello->envelope && hello->envelope->command == Command::Ready); ++k) hello = next(0.2);
  ASSERT_TRUE(hello && hello->envelope) << read_file(dir.file("worker.log"));
  const std::string peer = hello->peer;
  std::mt19937_64 rng(kSeed + 1);
  const auto bodies = hostile_bodies();
  const auto pick = [&](std::size_t n) { return std::uniform_int_distribution<std::size_t>(0, n - 1)(rng); };
  int failed = 0;
  for (int i = 0; i < 300; ++i) {
    std::vector<std::string> frames = {peer};
    if (i % 3 == 0) {
      for (auto& f : hostile_frames(rng)) frames.push_back(f);
    } else {
      // WORK with fields missing, of the wrong type, or a spec that cannot run.
      json work = {{"replica", pick(2) ? json(i) : json("x")}, {"index", pick(3) ? json(0) : json(-1)},
                   {"job_seed", pick(3) ? json(1) : json(1e300)}, {"attempt", 1}, {"spec", hostile_spec(rng)}};
      work["spec"].erase("diameter");  // never a runnable spec
      if (pick(4) == 0) work.erase("spec");
      const bool raw_body = pick(3) == 0;
      frames.insert(frames.end(), {std::string(proto::kProtocol), std::string(1, '\x10'),
                                   pick(5) ? std::to_string(i) : random_bytes(rng, 8),
                                   raw_body ? bodies[pick(bodies.size())]
                                            : work.dump(-1, ' ', false, json::error_handler_t::replace)});
    }
    for (std::size_t k = 0; k < frames.size(); ++k)
      router.send(zmq::buffer(frames[k]), k + 1 < frames.size() ? zmq::send_flags::sndmore : zmq::send_flags::none);
    while (auto m = next(0.0))
      if (m->envelope && m->envelope->command == Command::Failed) {
        ++failed;
        const auto ack = proto::Envelope{Command::Reply, m->envelope->job, {{"ack", m->envelope->body.value("replica", 0LL)}, {"stored", false}}};
        proto::send_to(router, peer, ack);
      }
    if (i % 50 == 49) { ASSERT_TRUE(worker.running()) << read_file(dir.file("worker.log")); }
  }
  // Still alive and still speaking the protocol: a well-formed WORK whose spec cannot run is
  // answered with its FAILED, then READY.
  bool answered = false, ready = false;
  for (int k = 0; k < 100 && !(answered && ready); ++k) {
    if (k % 20 == 0)
      proto::send_to(router, peer, {Command::Work, "7", {{"replica", 777}, {"index", 0}, {"job_seed", 1}, {"attempt", 1},
                                                          {"spec", {{"test", "crush"}, {"bond_state", "agglomerate"}}}}});
    auto m = next(0.2);
    if (!m || !m->envelope) continue;
    if (m->envelope->command == Command::Failed) {
      ++failed;
      proto::send_to(router, peer, {Command::Reply, m->envelope->job, {{"ack", m->envelope->body.value("replica", 0LL)}, {"stored", false}}});
      if (m->envelope->body.value("replica", 0LL) == 777) {
        answered = true;
        EXPECT_NE(m->envelope->body.value("error", "").find("bad spec: "), std::string::npos) << m->envelope->body.dump();
      }
    }
    ready = ready || (answered && m->envelope->command == Command::Ready);
  }
  EXPECT_TRUE(answered && ready) << read_file(dir.file("worker.log"));
  EXPECT_TRUE(worker.running()) << read_file(dir.file("worker.log"));
  EXPECT_GE(failed, 2);  // hostile WORK that parsed was answered with FAILED too
}

// Issue 10, "Phantom workers": the coordinator stopped for 7 s (SIGSTOP) while two workers
// compute, then continued: every replica is stored once, no attempt is burnt, no worker is
// registered twice.
TEST(Stall, CoordinatorStoppedSevenSecondsLosesDoublesAndBurnsNothing) {
  Pool pool;
  pool.add_worker("stall-a");
  pool.add_worker("stall-b");
  const long long job = pool.submit(small_spec(6, "stall"));
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='running'", 2, 30)) << pool.logs();
  pool.co.process.signal(SIGSTOP);
  std::this_thread::sleep_for(std::chrono::seconds(7));
  pool.co.process.signal(SIGCONT);
  ASSERT_TRUE(eventually([&] { return query_text(pool.co.db, "SELECT state FROM jobs WHERE id=" + std::to_string(job)) == "done"; }, 120))
      << pool.logs();
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas WHERE state='done'"), 6);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM curves"), 6);
  EXPECT_EQ(query_int(pool.co.db, "SELECT MAX(attempts) FROM replicas"), 1) << pool.logs();
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM workers"), 2);
  // (A WORK sent just before a worker replaced its socket may be lost and requeued: counted
  // in workers.replicas_lost, never as an attempt.)
  RawClient c(pool.co.endpoint);
  const auto workers = c.request({{"op", "workers"}});
  ASSERT_TRUE(workers);
  EXPECT_EQ(workers->body["workers"].size(), 2u) << workers->body.dump();
  const std::string log = read_file(pool.co.log);
  EXPECT_EQ(log.find("restarted"), std::string::npos) << log;
  EXPECT_EQ(log.find("lost replica"), std::string::npos) << log;
}

// Issue 10, "smaller things": a database file that is not powdem's is refused before anything
// in it changes, naming the file and the version found.
TEST(Store, RefusesAForeignDatabaseNamingTheFileAndLeavesItUntouched) {
  TempDir dir;
  struct Case {
    std::string name, sql, expected;
  };
  const Case cases[] = {
      {"other.db", "CREATE TABLE users(id INTEGER PRIMARY KEY, name TEXT); INSERT INTO users VALUES (1, 'a');",
       "not a powdem database (no meta table with a schema version; tables: users)"},
      {"meta-kv.db", "CREATE TABLE meta(k TEXT, v TEXT);", "its meta table has columns k, v"},
      {"v7.db", "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT); INSERT INTO meta VALUES ('schema_version', '7');",
       "database schema version 7, this powdemd needs version 2"},
      {"v2-foreign.db",
       "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT); INSERT INTO meta VALUES ('schema_version', '2');"
       "CREATE TABLE users(id INTEGER);",
       "schema version 2 but table 'users' is not powdem's"},
      {"v2-columns.db",
       "CREATE TABLE meta(key TEXT PRIMARY KEY, value TEXT); INSERT INTO meta VALUES ('schema_version', '2');"
       "CREATE TABLE jobs(id INTEGER PRIMARY KEY, name TEXT);",
       "schema version 2 but its table 'jobs' lacks the column(s) test, bond_state"},
  };
  for (const auto& c : cases) {
    const std::string path = dir.file(c.name);
    { server::Database db(path); db.exec(c.sql); }
    const std::string before = query_text(path, "SELECT group_concat(name) FROM sqlite_master");
    try {
      server::Store store(path);
      ADD_FAILURE() << c.name << " was opened";
    } catch (const server::StoreError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.rfind(path + ": ", 0), 0u) << what;
      EXPECT_NE(what.find(c.expected), std::string::npos) << what;
    }
    EXPECT_EQ(query_text(path, "SELECT group_concat(name) FROM sqlite_master"), before) << c.name;
    EXPECT_EQ(query_text(path, "PRAGMA journal_mode"), "delete") << c.name;  // not even WAL was set
  }
  // Not SQLite at all: named.
  const std::string junk = dir.write("junk.db", std::string(4096, 'j'));
  try {
    server::Store store(junk);
    ADD_FAILURE() << "a junk file was opened";
  } catch (const server::StoreError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(junk + ": ", 0), 0u) << e.what();
  }
  EXPECT_EQ(read_file(junk), std::string(4096, 'j'));
  // powdemd says so and exits 1; an empty file is a new database.
  Process p({POWDEMD_PATH, "--bind", free_tcp_endpoint(), "--db", dir.file("other.db")}, dir.file("log"));
  EXPECT_EQ(p.wait(10), 1);
  EXPECT_NE(read_file(dir.file("log")).find(dir.file("other.db") + ": not a powdem database"), std::string::npos)
      << read_file(dir.file("log"));
  dir.write("empty.db", "");
  EXPECT_NO_THROW(server::Store{dir.file("empty.db")});
}

// Issue 10, "smaller things": abstract ipc (no file, no permissions) needs keys like a public
// address; a peer refused by ZAP is logged by powdemd, and the refused worker never says
// "connected".
TEST(Security, AbstractIpcNeedsKeysAndARefusedWorkerNeverSaysConnected) {
  TempDir dir;
  const Output o = run({POWDEMD_PATH, "--bind", "ipc://@powdem-test-" + std::to_string(::getpid()), "--db", dir.file("a.db")});
  EXPECT_EQ(o.code, 2) << o.out << o.err;
  EXPECT_NE((o.out + o.err).find("needs CURVE keys"), std::string::npos) << o.out << o.err;
  for (const char* name : {"server", "good", "rogue"}) ASSERT_EQ(run({POWDEM_PATH, "keygen", dir.file(name)}).code, 0);
  Coordinator co(dir, {"--heartbeat-ms", "200", "--curve-key", dir.file("server.key"), "--workers", dir.file("good.pub")});
  Process rogue({POWDEM_WORKER_PATH, "--connect", co.endpoint, "--heartbeat-ms", "200", "--name", "rogue", "--key",
                 dir.file("rogue.key"), "--server-key", dir.file("server.pub")},
                dir.file("rogue.log"));
  EXPECT_TRUE(eventually([&] { return read_file(dir.file("rogue.log")).find("never answered") != std::string::npos; }, 15))
      << read_file(dir.file("rogue.log"));
  EXPECT_NE(read_file(co.log).find("zap: rejected CURVE key"), std::string::npos) << read_file(co.log);
  EXPECT_EQ(read_file(dir.file("rogue.log")).find("connected to"), std::string::npos) << read_file(dir.file("rogue.log"));
  EXPECT_NE(read_file(dir.file("rogue.log")).find("is this worker's key authorised"), std::string::npos);
}

}  // namespace
}  // namespace powdem::test
