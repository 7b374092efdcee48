#pragma once
// Tables of the service itself, kept apart from the results schema (schema.sql.hpp) and
// created after it, if absent (docs/DATABASE.md describes them).
//
// leases: the worker session that holds a replica (docs/SERVICE.md, Reliability). A worker
// names a random session id, fresh per process, in every message; RESULT and FAILED are
// taken only from the session whose lease this is. The row outlives a coordinator restart
// (the replica is requeued, its lease kept), so that the same worker, coming back, can adopt
// its replica or deliver its result, and nobody else can.
//
// studies / study_points: `powdem study submit` (docs/SERVICE.md, Studies): a study's
// name and spec, and the job of each point with its swept values.
namespace powdem::server {

inline constexpr const char* kServiceSchemaSql = R"sql(
CREATE TABLE IF NOT EXISTS leases(
  replica_id INTEGER PRIMARY KEY REFERENCES replicas(id),
  session TEXT NOT NULL,
  confirmed INTEGER NOT NULL DEFAULT 0);
CREATE TABLE IF NOT EXISTS studies(
  id INTEGER PRIMARY KEY,
  name TEXT NOT NULL, spec TEXT NOT NULL, submitted_at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS study_points(
  study_id INTEGER NOT NULL REFERENCES studies(id),
  point INTEGER NOT NULL, job_id INTEGER NOT NULL REFERENCES jobs(id),
  swept TEXT NOT NULL,
  PRIMARY KEY (study_id, point));
)sql";
}  // namespace powdem::server
