#pragma once
// The store's schema (docs/DATABASE.md describes it for users of sqlite3 and pandas).
//
// Replicas keep the columns every test type shares; a result's test-specific block stays
// in the result JSON (under $.<test>). Each test type has one view, <test>_replicas, over
// all replicas of its jobs: four key columns (replica_id, job_id, replica, state), then its
// headline fields extracted from the result. The coordinator takes the `results` columns
// from that view and answers `weibull` only for a view with a `strength` column: a new test
// type adds its view here and nothing in the coordinator changes (docs/TEST_TYPES.md).
// Tables are created if absent; views are derived data and are dropped and created again at
// every start (one transaction), so a database always has the views of the binary that
// opens it, e.g. a finished_replicas that includes a test type added since.
namespace powdem::server {

inline constexpr const char* kSchemaVersion = "2";

inline constexpr const char* kSchemaSql = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT);
INSERT OR IGNORE INTO meta VALUES ('schema_version', '2');
CREATE TABLE IF NOT EXISTS jobs(
  id INTEGER PRIMARY KEY,
  name TEXT, test TEXT NOT NULL, bond_state TEXT NOT NULL, diameter REAL NOT NULL,
  particles INTEGER NOT NULL, replicas INTEGER NOT NULL, seed INTEGER NOT NULL,
  spec TEXT NOT NULL,
  state TEXT NOT NULL CHECK (state IN ('queued','running','done','failed','cancelled')),
  submitted_at REAL NOT NULL, started_at REAL, finished_at REAL, error TEXT);
CREATE TABLE IF NOT EXISTS replicas(
  id INTEGER PRIMARY KEY,
  job_id INTEGER NOT NULL REFERENCES jobs(id),
  idx INTEGER NOT NULL, seed INTEGER,
  state TEXT NOT NULL CHECK (state IN ('queued','running','done','failed','cancelled')),
  attempts INTEGER NOT NULL DEFAULT 0, worker TEXT, lease_expires REAL,
  started_at REAL, finished_at REAL, wall_time REAL, result TEXT, error TEXT,
  UNIQUE (job_id, idx));
CREATE INDEX IF NOT EXISTS replicas_queue ON replicas(state, job_id, idx);
CREATE TABLE IF NOT EXISTS curves(
  replica_id INTEGER PRIMARY KEY REFERENCES replicas(id),
  csv TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS workers(
  name TEXT PRIMARY KEY, host TEXT, threads INTEGER,
  state TEXT NOT NULL, first_seen REAL NOT NULL, last_seen REAL NOT NULL,
  replicas_done INTEGER NOT NULL DEFAULT 0, replicas_lost INTEGER NOT NULL DEFAULT 0);

-- One view per test type: the key columns, then the headline fields of its result block.
DROP VIEW IF EXISTS crush_replicas;
CREATE VIEW crush_replicas AS
  SELECT r.id AS replica_id, r.job_id, r.idx AS replica, r.state,
         json_extract(r.result, '$.crush.strength') AS strength,
         json_extract(r.result, '$.crush.strain_at_strength') AS strain_at_strength,
         json_extract(r.result, '$.crush.behaviour') AS behaviour,
         json_extract(r.result, '$.crush.fragments') AS fragments,
         json_extract(r.result, '$.crush.relative_density') AS D,
         json_extract(r.result, '$.crush.coordination') AS Z
  FROM replicas r JOIN jobs j ON j.id = r.job_id WHERE j.test = 'crush';

-- Finished replicas with their job's parameters (a UNION over the test views once there
-- are several; columns a test does not have are NULL).
DROP VIEW IF EXISTS finished_replicas;
CREATE VIEW finished_replicas AS
  SELECT r.job_id, j.name AS job_name, j.test, j.bond_state, j.diameter, j.particles,
         json_extract(j.spec, '$.material.E') AS E, json_extract(j.spec, '$.material.nu') AS nu,
         json_extract(j.spec, '$.material.gamma') AS gamma, json_extract(j.spec, '$.material.mu') AS mu,
         json_extract(j.spec, '$.material.sigma_b') AS sigma_b,
         json_extract(j.spec, '$.material.bond_radius') AS bond_radius,
         json_extract(j.spec, '$.crush.strain_max') AS strain_max,
         json_extract(j.spec, '$.numerics.preset') AS preset,
         r.idx AS replica, r.seed, c.strength, c.strain_at_strength, c.behaviour, c.fragments,
         c.D, c.Z, r.wall_time, r.worker, r.attempts, r.finished_at
  FROM crush_replicas c JOIN replicas r ON r.id = c.replica_id JOIN jobs j ON j.id = r.job_id
  WHERE r.state = 'done';
DROP VIEW IF EXISTS job_summary;
CREATE VIEW job_summary AS
  SELECT j.id AS job_id, j.name, j.state, j.bond_state, j.diameter, j.particles, j.replicas,
         SUM(r.state = 'queued') AS queued, SUM(r.state = 'running') AS running,
         SUM(r.state = 'done') AS done, SUM(r.state = 'failed') AS failed,
         SUM(r.state = 'cancelled') AS cancelled,
         AVG(CASE WHEN r.state = 'done' THEN json_extract(r.result, '$.' || j.test || '.strength') END) AS mean_strength,
         j.submitted_at, j.finished_at
  FROM jobs j LEFT JOIN replicas r ON r.job_id = j.id GROUP BY j.id;
DROP VIEW IF EXISTS failed_replicas;
CREATE VIEW failed_replicas AS
  SELECT r.job_id, r.idx AS replica, r.seed, r.attempts, r.worker, r.error, r.finished_at
  FROM replicas r WHERE r.state = 'failed';
)sql";
}  // namespace powdem::server
