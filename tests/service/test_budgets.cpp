// Issue 10, budgets and sample files, with real processes: powdemd refuses at submit what its
// budget cannot take, naming the field; `powdem submit --dry-run` prints the estimate; a
// worker fails a replica that breaks its wall-time or memory budget with a clear message and
// takes the next one; sample files are read only from the worker's --sample-dir, regular,
// bounded.
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sys/stat.h>
#include <unistd.h>
#include "harness.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;

json tiny(const std::string& bond = "aggregate", int particles = 60, double strain = 0.004) {
  return {{"name", "tiny"}, {"test", "crush"}, {"bond_state", bond}, {"diameter", 1e-7}, {"particles", particles},
          {"replicas", 1}, {"seed", 3}, {"sample", {{"packing_particles", 2000}}},
          {"crush", {{"strain_max", strain}}}, {"numerics", {{"curve_points", 10}}}};
}

Output submit(const Pool& pool, const json& spec, const std::string& file = "spec.json") {
  return pool.client({"submit", pool.dir.write(file, spec.dump())});
}

// Specs that would run for ever (issue 10) and E = 2 Pa are refused at submit, naming the
// field; nothing is stored. A coordinator with a small --max-particle-steps refuses a
// default job; study points are checked the same way.
TEST(Budget, SubmitRefusesWhatExceedsTheBudgetNamingTheField) {
  Pool pool;
  const std::pair<const char*, json> cases[] = {{"/crush/numerics/loading_rate", 1e-320},
                                                {"/numerics/dt_safety", 1e-9},
                                                {"/crush/numerics/inertial_number", 1e-9},
                                                {"/material/E", 2.0}};
  for (const auto& [pointer, value] : cases) {
    json spec = tiny("agglomerate", 60, 0.2);
    spec[json::json_pointer(pointer)] = value;
    const Output o = submit(pool, spec);
    EXPECT_EQ(o.code, 3) << pointer << ": " << o.err;
    EXPECT_NE(o.err.find(std::string(pointer) + ": "), std::string::npos) << o.err;
    if (std::string(pointer) != "/material/E") {
      EXPECT_NE(o.err.find("--max-particle-steps"), std::string::npos) << o.err;
    }
  }
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM jobs"), 0);
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM replicas"), 0);
  // The dry run prints the estimate without a coordinator.
  json forever = tiny("agglomerate");
  forever["crush"]["numerics"] = {{"loading_rate", 1e-320}};
  Output d = run({POWDEM_PATH, "--server", "tcp://127.0.0.1:1", "--json", "submit", "--dry-run",
                  pool.dir.write("forever.json", forever.dump())});
  ASSERT_EQ(d.code, 0) << d.err;
  const json e = json::parse(d.out);
  EXPECT_EQ(e["replicas"], 1);
  EXPECT_TRUE(e["steps_per_replica"].is_null());  // infinitely many
  EXPECT_FALSE(e["default_budget"]["fits"].get<bool>());
  d = run({POWDEM_PATH, "submit", "--dry-run", pool.dir.write("ok.json", tiny().dump())});
  ASSERT_EQ(d.code, 0) << d.err;
  EXPECT_NE(d.out.find("expected wall time"), std::string::npos) << d.out;
  EXPECT_NE(d.out.find("within the default budget"), std::string::npos) << d.out;
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM jobs"), 0);

  TempDir dir;
  Coordinator small(dir, {"--max-particle-steps", "1e5", "--max-memory", "1GiB"});
  ASSERT_TRUE(wait_ready(small.endpoint, 10));
  const Output o = run({POWDEM_PATH, "--server", small.endpoint, "submit", dir.write("big.json", tiny("aggregate", 500, 0.2).dump())});
  EXPECT_EQ(o.code, 3) << o.err;
  EXPECT_NE(o.err.find("particle-steps, more than this coordinator's limit of 1e+05"), std::string::npos) << o.err;
  const Output ok = run({POWDEM_PATH, "--server", small.endpoint, "submit", dir.write("ok.json", tiny("aggregate", 60, 0.002).dump())});
  EXPECT_EQ(ok.code, 0) << ok.err;
  // A study point over the budget: the whole study refused, the point named.
  json study = {{"name", "too big"}, {"base", tiny("aggregate", 60, 0.002)},
                {"sweep", {{"particles", json::array({60, 500})}}}};
  study["base"].erase("name");
  Output s = run({POWDEM_PATH, "--server", small.endpoint, "study", "submit", dir.write("study.json", study.dump())});
  EXPECT_EQ(s.code, 3) << s.out << s.err;
  EXPECT_NE(s.err.find("/points/1/spec/"), std::string::npos) << s.err;
  EXPECT_EQ(query_int(small.db, "SELECT COUNT(*) FROM jobs"), 1);
  EXPECT_EQ(run({POWDEMD_PATH, "--max-memory", "4 parsecs", "--db", dir.file("x.db")}).code, 2);
}

// A replica over the worker's wall-time budget fails with the budget in its message, is not
// a result, and the worker takes the next replica.
TEST(Budget, WorkerFailsAReplicaOverItsWallTimeAndTakesTheNext) {
  Pool pool;
  pool.workers.emplace_back(std::vector<std::string>{POWDEM_WORKER_PATH, "--connect", pool.co.endpoint, "--threads", "1",
                                                     "--heartbeat-ms", kPoolBeat, "--name", "w", "--max-replica-seconds", "1.5"},
                            pool.dir.file("w.log"), std::map<std::string, std::string>{{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  // Loaded 4x slower than the default: ~40 M particle-steps, 5-20 s at 2-8 M particle-steps/s.
  // (At the default rate, ~10 M particle-steps, it once finished within the 1.5 s budget
  // when the kernel ran AVX2: the test must not hang on the engine's speed.)
  json slow_spec = tiny("aggregate", 300, 0.2);
  slow_spec["crush"]["numerics"] = {{"loading_rate", 5e-6}};
  const long long slow = pool.submit(slow_spec);
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='failed'", 1, 60)) << pool.logs();
  const std::string error = query_text(pool.co.db, "SELECT error FROM replicas WHERE job_id=" + std::to_string(slow));
  EXPECT_NE(error.find("wall-time budget exceeded: "), std::string::npos) << error;
  EXPECT_NE(error.find(" > 1.5 s at step "), std::string::npos) << error;
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM curves"), 0);
  EXPECT_EQ(query_int(pool.co.db, "SELECT attempts FROM replicas WHERE job_id=" + std::to_string(slow)), 1);
  const long long quick = pool.submit(tiny("aggregate", 60, 0.002));
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='done' AND job_id=" + std::to_string(quick), 1, 60))
      << pool.logs();
  EXPECT_TRUE(pool.workers[0].running());
}

// Memory: over --max-replica-memory at a progress check, a clear failure; in a stage without
// progress checks (a packing of a million particles to cut the sample from, admitted by a
// coordinator without a budget: its generation holds ~90 MB before the replica's first
// progress call, while a 60-particle replica cut from the cached 20000-particle packing needs
// far less than the 64 MiB budget), the worker reports the breach and replaces itself.
TEST(Budget, WorkerFailsAReplicaOverItsMemoryAndSurvives) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", kPoolBeat, "--liveness", "5", "--max-particle-steps", "0", "--max-memory", "0"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  Process worker({POWDEM_WORKER_PATH, "--connect", co.endpoint, "--threads", "1", "--heartbeat-ms", kPoolBeat, "--name",
                  "m", "--max-replica-memory", "64MiB"},
                 dir.file("m.log"), {{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  auto client = [&](const json& spec) {
    const Output o = run({POWDEM_PATH, "--server", co.endpoint, "submit", "--json", dir.write("s.json", spec.dump())});
    EXPECT_EQ(o.code, 0) << o.err;
    return o.code == 0 ? json::parse(o.out)["job"].get<long long>() : -1;
  };
  json big = tiny("agglomerate");
  big["sample"] = {{"packing_particles", 1000000}};
  const long long job = client(big);
  const std::string state = "SELECT COUNT(*) FROM replicas WHERE state='failed' AND job_id=" + std::to_string(job);
  ASSERT_TRUE(eventually([&] { return query_int(co.db, state) == 1; }, 90)) << read_file(dir.file("m.log"));
  const std::string error = query_text(co.db, "SELECT error FROM replicas WHERE job_id=" + std::to_string(job));
  EXPECT_NE(error.find("memory budget exceeded: "), std::string::npos) << error;
  EXPECT_NE(error.find(" > 64 MiB"), std::string::npos) << error;
  EXPECT_NE(error.find("restarts"), std::string::npos) << error;
  EXPECT_TRUE(worker.running());
  // The same process (pid), a new session: it takes the next replica.
  const long long next = client(tiny("aggregate", 60, 0.002));
  ASSERT_TRUE(eventually([&] { return query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='done' AND job_id=" +
                                                       std::to_string(next)) == 1; }, 60))
      << read_file(dir.file("m.log"));
  EXPECT_EQ(query_text(co.db, "SELECT worker FROM replicas WHERE job_id=" + std::to_string(next)), "m");
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM curves"), 1);
  // A budget the replica's own memory breaks at its first progress check.
  Process tight({POWDEM_WORKER_PATH, "--connect", co.endpoint, "--threads", "1", "--heartbeat-ms", kPoolBeat, "--name",
                 "tight", "--max-replica-memory", "1MiB"},
                dir.file("tight.log"), {{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  worker.signal(SIGTERM);
  EXPECT_EQ(worker.wait(20), 0);
  const long long third = client(tiny("aggregate", 60, 0.002));
  ASSERT_TRUE(eventually([&] { return query_int(co.db, "SELECT COUNT(*) FROM replicas WHERE state='failed' AND job_id=" +
                                                       std::to_string(third)) == 1; }, 60))
      << read_file(dir.file("tight.log"));
  const std::string e3 = query_text(co.db, "SELECT error FROM replicas WHERE job_id=" + std::to_string(third));
  EXPECT_NE(e3.find("memory budget exceeded: "), std::string::npos) << e3;
  EXPECT_NE(e3.find(" > 1 MiB at step "), std::string::npos) << e3;
  EXPECT_TRUE(tight.running());
}

// Sample files (issue 10): no NUL (refused at submit), read only inside the worker's
// --sample-dir (none: refused), regular files only, symlinks resolved, lines bounded.
TEST(SampleFiles, ReadOnlyFromTheSampleFolderAndRegularAndBounded) {
  Pool pool;
  const std::string samples = pool.dir.path() + "/samples";
  ::mkdir(samples.c_str(), 0755);
  // A prepared sample, as `powdem sim --out` exports it (sample-initial.xyzr).
  const Output sim = run({POWDEM_PATH, "sim", pool.dir.write("export.json", tiny("aggregate", 64, 0.002).dump()), "--out",
                          pool.dir.file("export"), "--threads", "1"},
                         {{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  ASSERT_EQ(sim.code, 0) << sim.err;
  const std::string lattice = read_file(pool.dir.file("export/sample-initial.xyzr"));
  ASSERT_FALSE(lattice.empty());
  pool.dir.write("samples/lattice.xyzr", lattice);
  pool.dir.write("outside.xyzr", lattice);
  pool.dir.write("samples/long-line.xyzr", "# " + std::string(5000, 'x') + "\n" + lattice);
  ASSERT_EQ(::symlink((pool.dir.path() + "/outside.xyzr").c_str(), (samples + "/escape.xyzr").c_str()), 0);
  ASSERT_EQ(::mkfifo((samples + "/fifo.xyzr").c_str(), 0644), 0);
  char real_dir[PATH_MAX];
  ASSERT_TRUE(::realpath(pool.dir.path().c_str(), real_dir));
  auto with_file = [&](const std::string& path) {
    json s = tiny("aggregate", 64, 0.002);
    s["sample"] = {{"packing_particles", 2000}, {"sample_file", path}};
    return s;
  };
  // NUL: refused at submit, naming the field.
  const std::string nul_spec = R"({"test": "crush", "bond_state": "aggregate", "diameter": 1e-7, "particles": 64,)"
                               R"( "sample": {"sample_file": "a\u0000/etc/passwd"}})";
  Output o = pool.client({"submit", pool.dir.write("nul.json", nul_spec)});
  EXPECT_EQ(o.code, 3) << o.err;
  EXPECT_NE(o.err.find("/sample/sample_file"), std::string::npos) << o.err;
  EXPECT_NE(o.err.find("NUL"), std::string::npos) << o.err;
  RawClient raw(pool.co.endpoint);
  const auto reply = raw.request({{"op", "submit"}, {"spec", json::parse(nul_spec)}});
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->body.value("code", ""), "bad_spec");
  EXPECT_NE(reply->body.value("error", "").find("/sample/sample_file"), std::string::npos) << reply->body.dump();
  EXPECT_EQ(query_int(pool.co.db, "SELECT COUNT(*) FROM jobs"), 0);

  // A worker without --sample-dir refuses every sample file.
  pool.add_worker("no-dir");
  long long job = pool.submit(with_file(samples + "/lattice.xyzr"));
  ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='failed'", 1, 30)) << pool.logs();
  EXPECT_NE(query_text(pool.co.db, "SELECT error FROM replicas WHERE job_id=" + std::to_string(job))
                .find("/sample/sample_file: this worker reads no sample files (start powdem-worker with --sample-dir DIR)"),
            std::string::npos);
  pool.workers.back().signal(SIGTERM);
  ASSERT_EQ(pool.workers.back().wait(20), 0);

  pool.workers.emplace_back(std::vector<std::string>{POWDEM_WORKER_PATH, "--connect", pool.co.endpoint, "--threads", "1",
                                                     "--heartbeat-ms", kPoolBeat, "--name", "with-dir", "--sample-dir", samples},
                            pool.dir.file("with-dir.log"), std::map<std::string, std::string>{{"POWDEM_CACHE", POWDEM_TEST_CACHE}});
  struct Case {
    std::string path, expected;  // "" expected: done
  };
  const Case cases[] = {
      {samples + "/lattice.xyzr", ""},
      {"lattice.xyzr", ""},  // relative to the folder
      {"/dev/zero", "/sample/sample_file: /dev/zero is outside the worker's sample folder"},
      {samples + "/../outside.xyzr", "is outside the worker's sample folder"},
      {"escape.xyzr", "(it resolves to " + std::string(real_dir) + "/outside.xyzr)"},
      {"fifo.xyzr", "/sample/sample_file: fifo.xyzr is not a regular file"},
      {"missing.xyzr", "/sample/sample_file: missing.xyzr: No such file or directory"},
      {"long-line.xyzr", "long-line.xyzr:1: line of 5002 bytes, at most 4096"},
  };
  for (const auto& c : cases) {
    job = pool.submit(with_file(c.path));
    const std::string where = " WHERE job_id=" + std::to_string(job);
    ASSERT_TRUE(eventually([&] {
      const std::string s = query_text(pool.co.db, "SELECT state FROM replicas" + where);
      return s == "done" || s == "failed";
    }, 60)) << c.path << pool.logs();
    const std::string state = query_text(pool.co.db, "SELECT state FROM replicas" + where);
    const std::string error = query_text(pool.co.db, "SELECT COALESCE(error, '') FROM replicas" + where);
    if (c.expected.empty()) {
      EXPECT_EQ(state, "done") << c.path << ": " << error;
    } else {
      EXPECT_EQ(state, "failed") << c.path;
      EXPECT_NE(error.find(c.expected), std::string::npos) << c.path << ": " << error;
    }
  }
  EXPECT_TRUE(pool.workers.back().running());
}

}  // namespace
}  // namespace powdem::test
