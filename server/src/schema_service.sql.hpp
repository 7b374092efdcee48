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
//
// checkpoints: the latest checkpoint of a running (or requeued) replica, as its lease holder
// sent it (docs/SERVICE.md, Checkpoints): one row per replica, replaced only by a later step
// from the session that holds the lease, deleted in the transaction that ends the replica
// (result, failure, cancel). The bytes are opaque here (the coordinator never runs the
// engine); the summary columns are what the worker said of them. A dispatch of the replica
// sends them back, and the worker resumes from them.
//
// resumes: per attempt that was offered a checkpoint, what the worker did with it (its
// RESULT or FAILED says): the step it resumed from, or why it refused the checkpoint and ran
// from the beginning. Tables are added to a version-2 database when absent (nothing older
// changes), so the schema version stays 2.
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
CREATE TABLE IF NOT EXISTS checkpoints(
  replica_id INTEGER PRIMARY KEY REFERENCES replicas(id),
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  session TEXT NOT NULL, attempt INTEGER NOT NULL,
  test TEXT NOT NULL, spec_hash TEXT NOT NULL,
  step INTEGER NOT NULL, strain REAL NOT NULL, strain_max REAL NOT NULL,
  size INTEGER NOT NULL, received_at REAL NOT NULL,
  bytes BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS resumes(
  replica_id INTEGER NOT NULL REFERENCES replicas(id),
  attempt INTEGER NOT NULL,
  offered_step INTEGER, resumed_from_step INTEGER, refused TEXT,
  at REAL NOT NULL,
  PRIMARY KEY (replica_id, attempt));
)sql";
}  // namespace powdem::server
