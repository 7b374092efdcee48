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
//
// adaptive_stops: a job with `adaptive` that the coordinator stopped early (docs/SERVICE.md,
// Adaptive replica count): when, why, the interval that decided it, and which replicas it
// was decided on (`used`, a JSON array of replica indices: the set depends on the order in
// which results arrived, so it is recorded rather than recomputed).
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
CREATE TABLE IF NOT EXISTS adaptive_stops(
  job_id INTEGER PRIMARY KEY REFERENCES jobs(id),
  stopped_at REAL NOT NULL, reason TEXT NOT NULL,
  n INTEGER NOT NULL, used TEXT NOT NULL,
  sigma0 REAL NOT NULL, sigma0_ci_low REAL NOT NULL, sigma0_ci_high REAL NOT NULL,
  cancelled INTEGER NOT NULL);
)sql";
}  // namespace powdem::server
