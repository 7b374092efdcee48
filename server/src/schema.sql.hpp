#pragma once
// The store's schema (docs/DATABASE.md describes it for users of sqlite3 and pandas).
namespace powdem::server {
inline constexpr const char* kSchemaSql = R"sql(
CREATE TABLE IF NOT EXISTS meta(key TEXT PRIMARY KEY, value TEXT);
INSERT OR IGNORE INTO meta VALUES ('schema_version', '1');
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
  started_at REAL, finished_at REAL,
  strength REAL, strain_at_strength REAL, behaviour TEXT, fragments INTEGER,
  D REAL, Z REAL, wall_time REAL, result TEXT, error TEXT,
  UNIQUE (job_id, idx));
CREATE INDEX IF NOT EXISTS replicas_queue ON replicas(state, job_id, idx);
CREATE TABLE IF NOT EXISTS curves(
  replica_id INTEGER PRIMARY KEY REFERENCES replicas(id),
  csv TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS workers(
  name TEXT PRIMARY KEY, host TEXT, threads INTEGER,
  state TEXT NOT NULL, first_seen REAL NOT NULL, last_seen REAL NOT NULL,
  replicas_done INTEGER NOT NULL DEFAULT 0, replicas_lost INTEGER NOT NULL DEFAULT 0);
CREATE VIEW IF NOT EXISTS finished_replicas AS
  SELECT r.job_id, j.name AS job_name, j.test, j.bond_state, j.diameter, j.particles,
         json_extract(j.spec, '$.material.E') AS E, json_extract(j.spec, '$.material.nu') AS nu,
         json_extract(j.spec, '$.material.gamma') AS gamma, json_extract(j.spec, '$.material.mu') AS mu,
         json_extract(j.spec, '$.material.sigma_b') AS sigma_b,
         json_extract(j.spec, '$.material.bond_radius') AS bond_radius,
         json_extract(j.spec, '$.crush.strain_max') AS strain_max,
         json_extract(j.spec, '$.numerics.preset') AS preset,
         r.idx AS replica, r.seed, r.strength, r.strain_at_strength, r.behaviour, r.fragments,
         r.D, r.Z, r.wall_time, r.worker, r.attempts, r.finished_at
  FROM replicas r JOIN jobs j ON j.id = r.job_id WHERE r.state = 'done';
CREATE VIEW IF NOT EXISTS job_summary AS
  SELECT j.id AS job_id, j.name, j.state, j.bond_state, j.diameter, j.particles, j.replicas,
         SUM(r.state = 'queued') AS queued, SUM(r.state = 'running') AS running,
         SUM(r.state = 'done') AS done, SUM(r.state = 'failed') AS failed,
         SUM(r.state = 'cancelled') AS cancelled,
         AVG(CASE WHEN r.state = 'done' THEN r.strength END) AS mean_strength,
         j.submitted_at, j.finished_at
  FROM jobs j LEFT JOIN replicas r ON r.job_id = j.id GROUP BY j.id;
CREATE VIEW IF NOT EXISTS failed_replicas AS
  SELECT r.job_id, r.idx AS replica, r.seed, r.attempts, r.worker, r.error, r.finished_at
  FROM replicas r WHERE r.state = 'failed';
)sql";
}  // namespace powdem::server
