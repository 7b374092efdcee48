#pragma once
// The coordinator's persistent state: jobs, replicas (with their leases and attempts),
// curves and workers in one SQLite database (WAL). Every state change is one transaction,
// so a crash leaves either the old or the new state, never half of one.
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>
#include <nlohmann/json.hpp>
#include "sqlite.hpp"

namespace powdem::server {

// A replica's checkpoint as its worker described it (docs/SERVICE.md, Checkpoints). The
// bytes are opaque to the coordinator (it never runs the engine): the worker that resumes
// from them checks them.
struct StoredCheckpoint {
  std::string test;
  std::string spec_hash;  // decimal, as io::spec_hash gives it
  long long step = 0;
  double strain = 0, strain_max = 0;
  std::string bytes;
  int attempt = 0;           // the attempt that sent it
  double received_at = 0;
};

struct Assignment {
  long long replica = 0, job = 0, index = 0;
  int attempt = 0;              // 1 for the first run
  nlohmann::json spec;          // the job's normalised spec
  std::optional<StoredCheckpoint> checkpoint;  // the latest one of an earlier attempt
};

// What a worker did with the checkpoint its WORK carried (its RESULT or FAILED says).
struct ResumeReport {
  std::optional<long long> from_step;  // resumed from this step
  std::string refused;                 // or: why not (it ran from the beginning)
};

// Refused: the sender does not hold the replica's lease (docs/SERVICE.md, Reliability).
enum class Outcome { Stored, Duplicate, Ignored, Refused };

class Store {
 public:
  explicit Store(const std::string& path);

  // Replicas left running by a previous coordinator go back to the queue.
  int requeue_running(double now);

  long long submit(const nlohmann::json& normalised_spec, double now);
  // A study (docs/SERVICE.md, Studies): one job per point and the study's rows, in one
  // transaction (all or nothing). points: {values (swept path -> value), spec (normalised)}.
  // Returns the study id.
  long long submit_study(const std::string& name, const nlohmann::json& study, const nlohmann::json& points,
                         double now);
  // {study, name, submitted_at, spec, points: [{point, job, values}]} or null.
  nlohmann::json study(long long study);
  // [{study, name, submitted_at, points, jobs_done}] in id order.
  nlohmann::json studies();
  // Mean Rumpf estimate (`$.rumpf` or `$.crush.rumpf` of the result) over the done replicas
  // with one, null if none (the size-scaling table's Rumpf line, docs/STATISTICS.md).
  nlohmann::json mean_rumpf(long long job);
  // Next queued replica, round robin over jobs: the first job after `after_job` that has one.
  std::optional<Assignment> next_queued(long long after_job);
  // Dispatched to `worker`, session `session` (its lease, unconfirmed until the worker names
  // the replica in a HEARTBEAT or PROGRESS: confirm).
  void mark_running(long long replica, const std::string& worker, const std::string& session, double now,
                    double lease_expires);
  void confirm(long long replica, const std::string& session);
  // The session holding the replica's lease, "" if none.
  std::string lease_session(long long replica);
  // The holder is alive: its lease runs until `expires`.
  void renew_lease(long long replica, double expires);
  // A worker that comes back (coordinator restart) says it still computes `replica`: taken
  // only from the session whose lease it was.
  bool adopt(long long replica, const std::string& worker, const std::string& session, double now);

  // Stores a result once, and only from the session holding the replica's lease (Refused
  // otherwise): a second copy, or one for a cancelled replica, changes nothing.
  // Either one ends the replica: its checkpoint row goes in the same transaction, and what
  // the worker did with a checkpoint it was given is recorded (table resumes).
  Outcome store_result(long long replica, const nlohmann::json& result, const std::string& curve_csv,
                       const std::string& worker, const std::string& session, double now,
                       const ResumeReport& resume = {});
  Outcome store_failure(long long replica, std::optional<long long> seed, const std::string& error,
                        const std::string& session, double now, const ResumeReport& resume = {});
  // Keeps `checkpoint` as the replica's latest, in one transaction, only from the session
  // holding the lease (Refused otherwise), while the replica is queued or running (Ignored
  // otherwise) and when its step is later than the one kept (Duplicate otherwise).
  // `bytes` are the checkpoint's (checkpoint.bytes is not read: no copy of megabytes).
  Outcome store_checkpoint(long long replica, const StoredCheckpoint& checkpoint, std::string_view bytes,
                           const std::string& session, double now);
  std::optional<StoredCheckpoint> checkpoint(long long replica);
  // The holder went away: requeue, or fail for good. A loss counts as an attempt only when the
  // holder had confirmed the replica and then went silent or restarted (`graceful` false):
  // after max_attempts such losses the replica fails. A holder that never confirmed it (a
  // phantom, a peer that took WORK and vanished, a WORK lost in a reconnect) or that returned
  // it (DISCONNECT) costs nothing: attempts is set back. Returns the new state.
  std::string lose(long long replica, const std::string& reason, int max_attempts, double now, bool graceful = false);
  // Cancels a job; returns the replicas that were running (their workers must be told).
  std::vector<long long> cancel(long long job, double now);

  void worker_seen(const std::string& name, const std::string& host, int threads, const std::string& state,
                   double now);

  bool job_exists(long long job);
  nlohmann::json job(long long job);              // one row of job_summary with the spec
  nlohmann::json jobs(bool active_only);
  std::string job_test(long long job);           // the job's test type ("" if no such job)
  // The headline fields of a test type: the columns of its view <test>_replicas after the
  // key columns (crush: strength, strain_at_strength, behaviour, fragments, D, Z); empty
  // for a test without a view.
  std::vector<std::string> headline_columns(const std::string& test);
  // One row per replica: index, seed, state, attempts, worker, wall_time, error, then the
  // headline fields of the job's test (null until the replica is done).
  nlohmann::json replicas(long long job);
  nlohmann::json curves(long long job);           // index, seed, csv of finished replicas
  // Strengths of the finished replicas, or std::nullopt when the job's test declares no
  // scalar strength (its view has no `strength` column).
  std::optional<std::vector<double>> strengths(long long job);
  // Of those, the replicas whose result says quasi_static.ok = false (result.schema.json).
  long long not_quasi_static(long long job);
  // The sample of the job's Weibull fit and what was left out, by the rules of
  // `powdem weibull --db` (docs/STATISTICS.md): used = done, quasi-static, with a strength;
  // excluded: failed (a done replica without a strength counts as failed), not_quasi_static,
  // cancelled, unfinished (queued or running). std::nullopt as strengths() does.
  struct WeibullSample {
    std::vector<double> strengths;  // ascending, Pa
    std::vector<long long> used_replicas;  // their indices, ascending
    double rumpf_sum = 0;                   // over the used replicas that carry one
    long long rumpf_count = 0;
    std::map<std::string, long long> excluded;
  };
  std::optional<WeibullSample> weibull_sample(long long job);
  std::string replica_state(long long replica);
  long long job_of(long long replica);
  // Stops an adaptive job (docs/SERVICE.md, Adaptive replica count), in one transaction: its
  // queued replicas become 'cancelled' with `reason`, running ones are left to finish, the
  // decision is recorded in adaptive_stops, and the job ends 'done' if nothing runs.
  // Returns the number of replicas cancelled.
  long long stop_adaptive(long long job, const std::string& reason, const std::vector<long long>& used, double sigma0,
                          double ci_low, double ci_high, double now);
  // The recorded stop: {stopped_early: true, stopped_at, reason, n, used, sigma0, sigma0_ci,
  // cancelled}, or null.
  nlohmann::json adaptive_stop(long long job);
  long long queued_count();

 private:
  void check_foreign(const std::string& path);  // refuses a database that is not powdem's
  void finish_job_if_complete(long long job, double now);
  void record_resume(long long replica, const ResumeReport& resume, double now);  // inside a transaction
  long long insert_job(const nlohmann::json& spec, double now);  // inside a transaction
  Database db_;
};

}  // namespace powdem::server
