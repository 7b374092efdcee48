#pragma once
// The coordinator's persistent state: jobs, replicas (with their leases and attempts),
// curves and workers in one SQLite database (WAL). Every state change is one transaction,
// so a crash leaves either the old or the new state, never half of one.
#include <optional>
#include <string>
#include <vector>
#include <nlohmann/json.hpp>
#include "sqlite.hpp"

namespace powdem::server {

struct Assignment {
  long long replica = 0, job = 0, index = 0;
  int attempt = 0;              // 1 for the first run
  nlohmann::json spec;          // the job's normalised spec
};

enum class Outcome { Stored, Duplicate, Ignored };

class Store {
 public:
  explicit Store(const std::string& path);

  // Replicas left running by a previous coordinator go back to the queue.
  int requeue_running(double now);

  long long submit(const nlohmann::json& normalised_spec, double now);
  // Next queued replica, round robin over jobs: the first job after `after_job` that has one.
  std::optional<Assignment> next_queued(long long after_job);
  void mark_running(long long replica, const std::string& worker, double now, double lease_expires);
  // The holder is alive: its lease runs until `expires`.
  void renew_lease(long long replica, double expires);
  // A worker that comes back (coordinator restart) says it still computes `replica`.
  bool adopt(long long replica, const std::string& worker, double now);

  // Stores a result once: a second copy, or one for a cancelled replica, changes nothing.
  Outcome store_result(long long replica, const nlohmann::json& result, const std::string& curve_csv,
                       const std::string& worker, double now);
  Outcome store_failure(long long replica, std::optional<long long> seed, const std::string& error, double now);
  // The worker went silent: requeue, or fail once attempts reach max_attempts. New state.
  std::string lose(long long replica, const std::string& reason, int max_attempts, double now);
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
  std::string replica_state(long long replica);
  long long queued_count();

 private:
  void finish_job_if_complete(long long job, double now);
  long long job_of(long long replica);
  Database db_;
};

}  // namespace powdem::server
