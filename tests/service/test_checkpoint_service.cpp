// Checkpoints through the service (docs/SERVICE.md, Checkpoints): a worker sends its
// replica's checkpoints to the coordinator, which keeps the latest of each replica in the
// database; when the worker dies (kill -9) the replica is requeued and the next worker
// resumes it from there, to the curve and result of an uninterrupted run (`powdem sim` of the
// same spec and replica), timings aside. A checkpoint the worker cannot use (corrupt) costs
// nothing: the replica runs from the beginning, once. A checkpoint from a session that lost
// the lease is ignored; the row goes when the replica's result is stored.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <thread>
#include <gtest/gtest.h>
#include "harness.hpp"
#include "powdem/io/spec.hpp"

namespace powdem::test {
namespace {

using nlohmann::json;
using proto::Command;

// The checkpoints table's distinct steps of one replica, as a poll sees them.
struct Seen {
  std::vector<long long> steps;
  void poll(const std::string& db) {
    const std::string s = query_text(db, "SELECT COALESCE(MAX(step), -1) FROM checkpoints");
    const long long step = s.empty() ? -1 : std::stoll(s);
    if (step >= 0 && (steps.empty() || steps.back() != step)) steps.push_back(step);
  }
  long long widest() const {
    long long w = 0;
    for (std::size_t k = 1; k < steps.size(); ++k) w = std::max(w, steps[k] - steps[k - 1]);
    return w;
  }
};

// (io::without_timings, and the index the worker adds: the reference ran without one)
json without_timings(json r) {
  r = io::without_timings(std::move(r));
  r.erase("index");
  return r;
}

// The replica `powdem sim` runs for replica 0 of `spec`: the reference a resumed replica
// must equal. Started in the background (the machine has two cores).
struct Reference {
  std::string out;
  Process process;
  Reference(const TempDir& dir, const json& spec)
      : out(dir.file("reference")),
        process({POWDEM_PATH, "sim", dir.write("reference.json", spec.dump()), "--out", out, "--threads", "1",
                 "--replica", "0"},
                dir.file("reference.log"), {{"POWDEM_CACHE", POWDEM_TEST_CACHE}, {"OMP_NUM_THREADS", "1"}}) {}
  bool finish(double timeout_s) { return process.wait(timeout_s) == 0; }
  json result() const { return json::parse(read_file(out + "/result.json")); }
  std::string curve() const { return read_file(out + "/curve.csv"); }
};

long long worker_steps(const Pool& pool, const std::string& name) {
  const Output o = pool.client({"workers", "--json"});
  if (o.code != 0) return -1;
  for (const auto& w : json::parse(o.out))
    if (w.value("name", std::string()) == name) return w.value("steps", 0LL);
  return -1;
}

// Runs replica 0 of `spec` (checkpoints every `every` s) on worker w1, kills it with SIGKILL
// once the coordinator holds three checkpoints of it, lets w2 finish it, and compares with
// the uninterrupted run.
void kill_and_resume(const json& spec, double every, const char* what) {
  Pool pool;
  Reference ref(pool.dir, spec);
  Process& w1 = pool.add_worker("w1");
  const long long job = pool.submit(spec);
  ASSERT_GT(job, 0);
  const std::string& db = pool.co.db;
  Seen seen;
  ASSERT_TRUE(eventually([&] {
    seen.poll(db);
    return seen.steps.size() >= 3 && seen.steps.back() > 0;
  }, 120)) << pool.logs();
  // Killed once the next checkpoint has reached the coordinator and the worker's progress
  // reports (every heartbeat, 200 ms here) have gone past it, so that something is lost.
  const std::size_t n = seen.steps.size();
  ASSERT_TRUE(eventually([&] {
    seen.poll(db);
    return seen.steps.size() > n;
  }, 60)) << pool.logs();
  EXPECT_TRUE(eventually([&] {
    seen.poll(db);
    return worker_steps(pool, "w1") > seen.steps.back() + 100;
  }, 10)) << "no progress report past the checkpoint";
  // The step the worker had reached: its last PROGRESS before the kill (the coordinator's
  // view, at most a heartbeat and 100 steps old), read just after the kill.
  w1.signal(SIGKILL);
  const auto killed = std::chrono::steady_clock::now();
  w1.wait(5);
  const long long reached = worker_steps(pool, "w1");
  seen.poll(db);
  const long long held = query_int(db, "SELECT step FROM checkpoints");
  const long long size = query_int(db, "SELECT size FROM checkpoints");
  EXPECT_EQ(held, seen.steps.back());
  EXPECT_EQ(query_int(db, "SELECT length(bytes) FROM checkpoints"), size);
  pool.add_worker("w2");
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "120"});
  ASSERT_EQ(w.code, 0) << w.err << pool.logs();
  const double resumed_after = std::chrono::duration<double>(std::chrono::steady_clock::now() - killed).count();

  // The second attempt resumed from the step the coordinator held, which is gone now.
  const json rows = json::parse(pool.client({"results", std::to_string(job), "--json"}).out);
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0]["state"], "done");
  EXPECT_EQ(rows[0]["attempts"], 2);
  EXPECT_EQ(rows[0]["worker"], "w2");
  EXPECT_EQ(rows[0]["resumed_from_step"], held) << rows.dump();
  EXPECT_TRUE(rows[0]["resume_refused"].is_null());
  EXPECT_TRUE(rows[0]["checkpoint_step"].is_null());
  EXPECT_GT(held, 0);
  EXPECT_EQ(query_int(db, "SELECT COUNT(*) FROM checkpoints"), 0);
  EXPECT_EQ(query_int(db, "SELECT offered_step FROM resumes WHERE attempt = 2"), held);
  EXPECT_EQ(query_int(db, "SELECT resumed_from_step FROM resumes WHERE attempt = 2"), held);
  EXPECT_NE(read_file(pool.dir.file("w2.log")).find("resuming from its checkpoint at step " + std::to_string(held)),
            std::string::npos);

  // Lost: the steps between the checkpoint held and the kill, less than one interval's steps
  // (plus the 100-step resolution of the progress reports). `reached` is the last progress
  // report, which may predate a checkpoint taken just before the kill (then nothing is lost
  // that the reports can show).
  const long long lost = std::max(0LL, reached - held);
  std::printf("[measured] %s: checkpoints every %.2f s at steps", what, every);
  for (const long long s : seen.steps) std::printf(" %lld", s);
  std::printf("; last progress report at step %lld, resumed from %lld (lost %lld steps, widest interval %lld steps); "
              "checkpoint %lld bytes; kill to result %.1f s\n",
              reached, held, lost, seen.widest(), size, resumed_after);
  EXPECT_LE(lost, seen.widest() + 100) << "more lost than an interval";

  // The same replica as without interruption: the curve byte for byte, the result but its timings.
  ASSERT_TRUE(ref.finish(120)) << read_file(pool.dir.file("reference.log"));
  EXPECT_EQ(query_text(db, "SELECT csv FROM curves"), ref.curve());
  const json got = json::parse(query_text(db, "SELECT result FROM replicas"));
  EXPECT_EQ(without_timings(got).dump(), without_timings(ref.result()).dump());
}

json compact_spec(double every) {
  return {{"name", "compact checkpoint"},
          {"test", "compact"},
          {"bond_state", "agglomerate"},
          {"diameter", 1e-7},
          {"particles", 100},
          {"replicas", 1},
          {"seed", 3},
          {"checkpoint_every_seconds", every},
          {"sample", {{"packing_particles", 2000}}},
          {"numerics", {{"curve_points", 50}}},
          {"compact", {{"samples", 8}, {"final_density", 0.45}, {"numerics", {{"inertial_number", 4e-3}}}}}};
}

json crush_spec(double every) {
  return {{"name", "crush checkpoint"},
          {"test", "crush"},
          {"bond_state", "agglomerate"},
          {"diameter", 1e-7},
          {"particles", 500},
          {"replicas", 1},
          {"seed", 4},
          {"checkpoint_every_seconds", every},
          {"sample", {{"packing_particles", 2000}}},
          {"numerics", {{"curve_points", 100}}},  // the default preset: ~4x the steps of "fast", so
          {"crush", {{"strain_max", 0.2}}}};        // that a fast machine still takes 5+ checkpoints
}

TEST(CheckpointService, KilledCompactionWorkerIsResumedByTheNextToTheSameCurve) {
  kill_and_resume(compact_spec(0.25), 0.25, "compact 8 x 100");
}

TEST(CheckpointService, KilledCrushWorkerIsResumedByTheNextToTheSameCurve) {
  kill_and_resume(crush_spec(0.15), 0.15, "crush 500");
}

// A real checkpoint of another spec (another seed): `powdem sim --checkpoint-every`, killed
// once it has written one.
std::string foreign_checkpoint(const TempDir& dir) {
  json spec = small_spec(1, "donor");
  spec["seed"] = 77;
  spec["crush"] = {{"strain_max", 0.2}};
  const std::string out = dir.file("donor");
  Process sim({POWDEM_PATH, "sim", dir.write("donor.json", spec.dump()), "--out", out, "--threads", "1",
               "--checkpoint-every", "0.05"},
              dir.file("donor.log"), {{"POWDEM_CACHE", POWDEM_TEST_CACHE}, {"OMP_NUM_THREADS", "1"}});
  const bool written = eventually([&] { return std::filesystem::exists(out + "/checkpoint.bin"); }, 60);
  sim.signal(SIGKILL);
  sim.wait(5);
  EXPECT_TRUE(written) << read_file(dir.file("donor.log"));
  return written ? read_file(out + "/checkpoint.bin") : std::string();
}

// A checkpoint the worker cannot resume from makes it run the replica from the beginning:
// bytes that are no checkpoint (as a corrupt row would hold) for replica 0, a real checkpoint
// of another spec (as a foreign writer would leave) for replica 1. Each result is the
// uninterrupted one, stored once, and the refusal is recorded with the runner's reason.
TEST(CheckpointService, CorruptOrForeignCheckpointIsRefusedAndTheReplicaRunsFromScratchOnce) {
  Pool pool;
  json spec = small_spec(2, "corrupt checkpoint");
  Reference ref(pool.dir, spec);
  const std::string foreign = foreign_checkpoint(pool.dir);
  ASSERT_GT(foreign.size(), 1000u);
  const long long job = pool.submit(spec);
  ASSERT_GT(job, 0);
  const std::string& db = pool.co.db;
  // Scripted holders send them as their checkpoints, then return the replicas.
  {
    ScriptedWorker ghosts[] = {{pool.co.endpoint, "ghost0"}, {pool.co.endpoint, "ghost1"}};
    for (int k = 0; k < 2; ++k) {
      ScriptedWorker& ghost = ghosts[k];
      ghost.ready();
      const auto work = ghost.expect(Command::Work, 10);
      ASSERT_TRUE(work);
      EXPECT_EQ(work->body["index"], k);
      const long long replica = work->body["replica"].get<long long>();
      ghost.send(Command::Heartbeat, work->job, {{"replica", replica}});
      ghost.send(Command::Checkpoint, work->job,
                 {{"replica", replica}, {"test", "crush"}, {"spec_hash", "12345"}, {"step", 700 + k},
                  {"strain", 0.01}, {"strain_max", 0.05}},
                 k == 0 ? std::string("PDMCKPT1 this is not a checkpoint") : foreign);
      const auto reply = ghost.expect(Command::Reply, 5);
      ASSERT_TRUE(reply);
      EXPECT_EQ(reply->body.value("stored", false), true) << reply->body.dump();
    }
    EXPECT_EQ(query_int(db, "SELECT COUNT(*) FROM checkpoints"), 2);
    ghosts[0].send(Command::Disconnect, {}, {{"name", "ghost0"}});
    ghosts[1].send(Command::Disconnect, {}, {{"name", "ghost1"}});
    ASSERT_TRUE(pool.wait_for("SELECT COUNT(*) FROM replicas WHERE state='queued'", 2, 10)) << pool.logs();
  }
  pool.add_worker("w");
  const Output w = pool.client({"wait", std::to_string(job), "--timeout", "120"});
  ASSERT_EQ(w.code, 0) << w.err << pool.logs();
  const json rows = json::parse(pool.client({"results", std::to_string(job), "--json"}).out);
  ASSERT_EQ(rows.size(), 2u);
  const char* reasons[] = {"checkpoint", "checkpoint of another spec"};
  for (int k = 0; k < 2; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(rows[k]["state"], "done");
    EXPECT_EQ(rows[k]["attempts"], 1);  // the returned dispatch was not counted
    EXPECT_TRUE(rows[k]["resumed_from_step"].is_null());
    ASSERT_TRUE(rows[k]["resume_refused"].is_string()) << rows.dump();
    EXPECT_NE(rows[k]["resume_refused"].get<std::string>().find(reasons[k]), std::string::npos) << rows.dump();
  }
  EXPECT_EQ(query_int(db, "SELECT COUNT(*) FROM checkpoints"), 0);
  EXPECT_EQ(query_int(db, "SELECT SUM(offered_step) FROM resumes"), 700 + 701);
  EXPECT_EQ(query_int(db, "SELECT COUNT(*) FROM resumes WHERE refused IS NOT NULL AND resumed_from_step IS NULL"), 2);
  EXPECT_EQ(query_int(db, "SELECT COUNT(*) FROM curves"), 2);
  EXPECT_EQ(query_int(db, "SELECT replicas_done FROM workers WHERE name='w'"), 2);
  EXPECT_EQ(query_text(db, "SELECT state FROM jobs"), "done");
  EXPECT_NE(read_file(pool.dir.file("w.log")).find("running it from the beginning"), std::string::npos);
  // Replica 0 as `powdem sim` runs it without any checkpoint.
  ASSERT_TRUE(ref.finish(120)) << read_file(pool.dir.file("reference.log"));
  const std::string where = " FROM replicas r JOIN curves c ON c.replica_id = r.id WHERE r.idx = 0";
  EXPECT_EQ(query_text(db, "SELECT c.csv" + where), ref.curve());
  EXPECT_EQ(without_timings(json::parse(query_text(db, "SELECT r.result" + where))).dump(),
            without_timings(ref.result()).dump());
}

// The lease decides: a checkpoint from a session that lost the replica (silent, requeued,
// given to another) is ignored, with a log line; the new holder's is kept and sent back on a
// dispatch; a step not later than the one kept is ignored; the row goes with the result.
TEST(CheckpointService, StaleCheckpointFromALostLeaseIsIgnoredAndTheRowGoesWithTheResult) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", "100", "--liveness", "3", "--max-checkpoint-bytes", "4KiB"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  RawClient client(co.endpoint);
  auto sub = client.request({{"op", "submit"}, {"spec", small_spec(1)}});
  ASSERT_TRUE(sub && sub->command == Command::Reply) << (sub ? sub->body.dump() : "no answer");
  const auto body = [](const proto::Envelope& work, long long step) {
    return json{{"replica", work.body["replica"]}, {"test", "crush"}, {"spec_hash", "99"}, {"step", step},
                {"strain", 0.001 * double(step)}, {"strain_max", 0.05}};
  };
  ScriptedWorker a(co.endpoint, "a");
  a.ready();
  const auto work_a = a.expect(Command::Work, 5);
  ASSERT_TRUE(work_a);
  EXPECT_EQ(work_a->payload, "");  // nothing to resume from yet
  EXPECT_FALSE(work_a->body.contains("checkpoint"));
  a.send(Command::Heartbeat, work_a->job, {{"replica", work_a->body["replica"]}});
  a.send(Command::Checkpoint, work_a->job, body(*work_a, 10), "bytes of step 10");
  auto reply = a.expect(Command::Reply, 5);
  ASSERT_TRUE(reply);
  EXPECT_TRUE(reply->body.value("stored", false));
  // Too large for this coordinator (--max-checkpoint-bytes 4KiB): refused, the row unchanged.
  a.send(Command::Checkpoint, work_a->job, body(*work_a, 11), std::string(5000, 'x'));
  reply = a.expect(Command::Reply, 5);
  ASSERT_TRUE(reply);
  EXPECT_FALSE(reply->body.value("stored", true));
  EXPECT_EQ(query_int(co.db, "SELECT step FROM checkpoints"), 10);

  // a falls silent: its lease expires, the replica is requeued and goes to b with a's
  // checkpoint.
  ScriptedWorker b(co.endpoint, "b");
  b.ready();
  const auto work_b = b.expect(Command::Work, 10);
  ASSERT_TRUE(work_b);
  EXPECT_EQ(work_b->body["replica"], work_a->body["replica"]);
  EXPECT_EQ(work_b->body["attempt"], 2);
  EXPECT_EQ(work_b->payload, "bytes of step 10");
  EXPECT_EQ(work_b->body["checkpoint"]["step"], 10);
  EXPECT_EQ(work_b->body["checkpoint"]["bytes"], 16);
  EXPECT_EQ(work_b->body["checkpoint"]["spec_hash"], "99");
  EXPECT_EQ(query_int(co.db, "SELECT offered_step FROM resumes WHERE attempt = 2"), 10);
  b.send(Command::Heartbeat, work_b->job, {{"replica", work_b->body["replica"]}});

  // a comes back with a later checkpoint: not the lease holder, ignored.
  a.send(Command::Checkpoint, work_a->job, body(*work_a, 50), "bytes of step 50 from a");
  reply = a.expect(Command::Reply, 5);
  ASSERT_TRUE(reply);
  EXPECT_FALSE(reply->body.value("stored", true));
  EXPECT_EQ(query_int(co.db, "SELECT step FROM checkpoints"), 10);
  // b's is kept; an earlier one from b is not.
  b.send(Command::Checkpoint, work_b->job, body(*work_b, 30), "bytes of step 30");
  reply = b.expect(Command::Reply, 5);
  ASSERT_TRUE(reply && reply->body.value("stored", false));
  b.send(Command::Checkpoint, work_b->job, body(*work_b, 20), "bytes of step 20");
  reply = b.expect(Command::Reply, 5);
  ASSERT_TRUE(reply);
  EXPECT_FALSE(reply->body.value("stored", true));
  EXPECT_EQ(query_int(co.db, "SELECT step FROM checkpoints"), 30);
  EXPECT_EQ(query_text(co.db, "SELECT CAST(bytes AS TEXT) FROM checkpoints"), "bytes of step 30");
  auto status = client.request({{"op", "results"}, {"job", 1}});
  ASSERT_TRUE(status);
  EXPECT_EQ(status->body["replicas"][0]["checkpoint_step"], 30) << status->body.dump();

  // The result, with the resume it reports: the row is gone in the same transaction.
  json result = fake_result(1005, 2e6);
  b.send(Command::Result, work_b->job,
         {{"replica", work_b->body["replica"]}, {"result", result}, {"curve_csv", "strain,stress\n0,0\n"},
          {"resumed_from_step", 10}});
  reply = b.expect(Command::Reply, 5);
  ASSERT_TRUE(reply && reply->body.value("stored", false)) << (reply ? reply->body.dump() : "");
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM checkpoints"), 0);
  EXPECT_EQ(query_int(co.db, "SELECT resumed_from_step FROM resumes WHERE attempt = 2"), 10);
  // After the result, a checkpoint of the ended replica is ignored.
  b.send(Command::Checkpoint, work_b->job, body(*work_b, 40), "late");
  reply = b.expect(Command::Reply, 5);
  ASSERT_TRUE(reply);
  EXPECT_FALSE(reply->body.value("stored", true));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM checkpoints"), 0);
  status = client.request({{"op", "results"}, {"job", 1}});
  ASSERT_TRUE(status);
  EXPECT_EQ(status->body["replicas"][0]["resumed_from_step"], 10);
  EXPECT_TRUE(status->body["replicas"][0]["checkpoint_step"].is_null());

  const std::string log = read_file(co.log);
  EXPECT_NE(log.find("checkpoint at step 50 (23 bytes) from a"), std::string::npos) << log;
  EXPECT_NE(log.find("ignored: that session does not hold the replica's lease"), std::string::npos) << log;
  EXPECT_NE(log.find("above the limit of 4096 (powdemd --max-checkpoint-bytes)"), std::string::npos) << log;
  EXPECT_NE(log.find("ignored: not later than the one kept"), std::string::npos) << log;
  EXPECT_NE(log.find("ignored: the replica is done"), std::string::npos) << log;
}

// A checkpoint of the size of a 50000-particle compaction's (~18 MB; 24 MB here) goes through:
// kept in the database, and sent back whole with the replica's next dispatch.
TEST(CheckpointService, ALargeCheckpointIsKeptAndSentBackWhole) {
  TempDir dir;
  // Liveness 10 s: the scripted worker answers no heartbeat while it builds and sends 24 MB
  // (seconds on a loaded machine); it returns the replica (DISCONNECT) instead of going silent.
  Coordinator co(dir, {"--heartbeat-ms", "100", "--liveness", "100"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  RawClient client(co.endpoint);
  ASSERT_TRUE(client.request({{"op", "submit"}, {"spec", small_spec(1)}}));
  std::string bytes(24u << 20, '\0');
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<char>((i * 2654435761u) >> 13);
  ScriptedWorker a(co.endpoint, "a");
  a.ready();
  const auto work = a.expect(Command::Work, 5);
  ASSERT_TRUE(work);
  a.send(Command::Heartbeat, work->job, {{"replica", work->body["replica"]}});
  const auto t0 = std::chrono::steady_clock::now();
  a.send(Command::Checkpoint, work->job,
         {{"replica", work->body["replica"]}, {"test", "crush"}, {"spec_hash", "7"}, {"step", 123}}, bytes);
  const auto reply = a.expect(Command::Reply, 30);
  const double kept_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(reply && reply->body.value("stored", false)) << read_file(co.log);
  EXPECT_EQ(query_int(co.db, "SELECT length(bytes) FROM checkpoints"), static_cast<long long>(bytes.size()));
  // a returns the replica; b gets it with the bytes.
  ScriptedWorker b(co.endpoint, "b");
  b.ready();
  const auto t1 = std::chrono::steady_clock::now();
  a.send(Command::Disconnect, {}, {{"name", "a"}});
  const auto again = b.expect(Command::Work, 30);
  const double back_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
  ASSERT_TRUE(again);
  EXPECT_EQ(again->body["checkpoint"]["step"], 123);
  EXPECT_TRUE(again->payload == bytes) << again->payload.size();
  const std::string log = read_file(co.log);
  const auto at = log.find("; stored in ");
  std::printf("[measured] a %zu-byte checkpoint: sent and kept (reply) in %.0f ms (the coordinator's transaction: %s); "
              "dispatched back in %.0f ms\n", bytes.size(), 1e3 * kept_s,
              at == std::string::npos ? "?" : log.substr(at + 12, log.find(')', at) - at - 12).c_str(), 1e3 * back_s);
}

// Cancelling a job deletes its replicas' checkpoints in the same transaction.
TEST(CheckpointService, CancelDeletesTheCheckpoints) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", "100", "--liveness", "3"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  RawClient client(co.endpoint);
  ASSERT_TRUE(client.request({{"op", "submit"}, {"spec", small_spec(2)}}));
  ScriptedWorker a(co.endpoint, "a");
  a.ready();
  const auto work = a.expect(Command::Work, 5);
  ASSERT_TRUE(work);
  a.send(Command::Checkpoint, work->job,
         {{"replica", work->body["replica"]}, {"test", "crush"}, {"spec_hash", "1"}, {"step", 5}}, "x");
  ASSERT_TRUE(a.expect(Command::Reply, 5));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM checkpoints"), 1);
  ASSERT_TRUE(client.request({{"op", "cancel"}, {"job", 1}}));
  EXPECT_EQ(query_int(co.db, "SELECT COUNT(*) FROM checkpoints"), 0);
}

// A coordinator killed with SIGKILL keeps the checkpoint (it is in the database): after the
// restart the requeued replica goes out with it.
TEST(CheckpointService, ACoordinatorRestartKeepsTheCheckpoint) {
  TempDir dir;
  Coordinator co(dir, {"--heartbeat-ms", "100", "--liveness", "3"});
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  {
    RawClient client(co.endpoint);
    ASSERT_TRUE(client.request({{"op", "submit"}, {"spec", small_spec(1)}}));
    ScriptedWorker a(co.endpoint, "a");
    a.ready();
    const auto work = a.expect(Command::Work, 5);
    ASSERT_TRUE(work);
    a.send(Command::Checkpoint, work->job,
           {{"replica", work->body["replica"]}, {"test", "crush"}, {"spec_hash", "5"}, {"step", 77}},
           "the state at step 77");
    const auto reply = a.expect(Command::Reply, 5);
    ASSERT_TRUE(reply && reply->body.value("stored", false));
  }
  co.kill9();
  co.start();
  ASSERT_TRUE(wait_ready(co.endpoint, 10)) << read_file(co.log);
  ScriptedWorker b(co.endpoint, "b");
  b.ready();
  const auto work = b.expect(Command::Work, 10);
  ASSERT_TRUE(work) << read_file(co.log);
  EXPECT_EQ(work->body["checkpoint"]["step"], 77);
  EXPECT_EQ(work->payload, "the state at step 77");
}

// The job's interval is validated as every field: a number > 0 (seconds), named in the error,
// at the client and at the coordinator; a valid one is stored with the spec.
TEST(CheckpointService, TheIntervalFieldIsValidatedNamingIt) {
  TempDir dir;
  for (const json& bad : {json(0), json(-1.5), json("60"), json(1e9)}) {
    SCOPED_TRACE(bad.dump());
    json spec = small_spec(1);
    spec["checkpoint_every_seconds"] = bad;
    const Output o = run({POWDEM_PATH, "submit", "--dry-run", dir.write("bad.json", spec.dump())});
    EXPECT_EQ(o.code, 3) << o.out << o.err;
    EXPECT_NE(o.err.find("/checkpoint_every_seconds: must be"), std::string::npos) << o.err;
  }
  Coordinator co(dir);
  ASSERT_TRUE(wait_ready(co.endpoint, 10));
  RawClient client(co.endpoint);
  json spec = small_spec(1);
  spec["checkpoint_every_seconds"] = 0;
  auto answer = client.request({{"op", "submit"}, {"spec", spec}});
  ASSERT_TRUE(answer);
  EXPECT_EQ(answer->command, Command::Error);
  EXPECT_EQ(answer->body.value("code", ""), "bad_spec");
  EXPECT_NE(answer->body.value("error", "").find("/checkpoint_every_seconds: must be > 0"), std::string::npos)
      << answer->body.dump();
  spec["checkpoint_every_seconds"] = 30;
  answer = client.request({{"op", "submit"}, {"spec", spec}});
  ASSERT_TRUE(answer && answer->command == Command::Reply) << (answer ? answer->body.dump() : "");
  EXPECT_EQ(query_int(co.db, "SELECT json_extract(spec, '$.checkpoint_every_seconds') FROM jobs"), 30);
}

}  // namespace
}  // namespace powdem::test
