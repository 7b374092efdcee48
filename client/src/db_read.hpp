#pragma once
// Reading a powdem database file directly, read-only, without a coordinator (docs/REPORTS.md).
// Opened with SQLITE_OPEN_READONLY on a file:...?mode=ro URI, so it is safe while a
// coordinator writes the file in WAL mode. Only the documented views and columns are read
// (docs/DATABASE.md): job_summary, finished_replicas, failed_replicas, the test views
// `<test>_replicas` (docs/TEST_TYPES.md), jobs.{test, spec}, replicas.{id, job_id, idx,
// seed, state, attempts, worker, wall_time, error, result}, curves.csv, studies, study_points.
#include <string>
#include <vector>
#include <nlohmann/json.hpp>

struct sqlite3;

namespace powdem::client {

class DbReader {
 public:
  explicit DbReader(const std::string& path);  // throws ClientError(kError) if it cannot be read
  ~DbReader();
  DbReader(const DbReader&) = delete;
  DbReader& operator=(const DbReader&) = delete;

  const std::string& path() const { return path_; }
  std::vector<long long> job_ids();
  // {job, name, state, test, bond_state, diameter, particles, replicas, queued, running, done,
  //  failed, cancelled, mean_strength, spec}; throws ClientError(kNotFound).
  nlohmann::json job(long long job);
  // One object per replica, by index: index, seed, state, attempts, worker, strength,
  // strain_at_strength, behaviour, fragments, D, Z, wall_time, error (finished ones from
  // finished_replicas, failed ones from failed_replicas), plus from the result JSON
  // quasi_static (true/false/null; `$.quasi_static` boolean or `$.quasi_static.ok`) and
  // rumpf (`$.rumpf` or `$.crush.rumpf`, null if absent).
  nlohmann::json replicas(long long job);
  // `powdem results` as the coordinator answers it (server Store::replicas and
  // headline_columns): {job, test, columns, replicas}, where columns are those of the view
  // `<test>_replicas` after its four key columns (replica_id, job_id, replica, state), in the
  // view's order, and each replica is {index, seed, state, attempts, worker, wall_time, error}
  // plus those columns (NULL until a replica is done). A test without a view has no columns.
  // Throws ClientError(kNotFound).
  nlohmann::json results(long long job);
  // [{index, csv}] of the job's stored curves.
  // The plane sections one replica's result stores (result.json "crush.sections"); an empty
  // array if it has none (another test, an older result).
  nlohmann::json sections(long long job, long long index);
  nlohmann::json curves(long long job);
  // A study stored by a coordinator (`powdem study submit`; tables studies, study_points,
  // docs/DATABASE.md) by id (digits) or name (the latest of that name), as a record
  // {study, name, points: [{job, values}]}; null if absent (or a database without the tables).
  nlohmann::json study(const std::string& id_or_name);
  // [{study, name, submitted_at, points, jobs_ended}].
  nlohmann::json studies();

 private:
  bool has_studies();
  std::string path_;
  sqlite3* db_ = nullptr;
};

// Quasi-static flag of a result JSON: `quasi_static` as a boolean, or `quasi_static.ok`
// (also under `crush`); null when absent.
nlohmann::json result_quasi_static(const nlohmann::json& result);
// Rumpf's estimate of a result JSON (`rumpf` or `crush.rumpf`), null when absent.
nlohmann::json result_rumpf(const nlohmann::json& result);

}  // namespace powdem::client
