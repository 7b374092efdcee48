#include "store.hpp"
#include <algorithm>
#include <map>
#include "schema.sql.hpp"
#include "schema_service.sql.hpp"

namespace powdem::server {

using nlohmann::json;

namespace {
json opt(const std::optional<double>& v) { return v ? json(*v) : json(nullptr); }
json opt(const std::optional<long long>& v) { return v ? json(*v) : json(nullptr); }
}  // namespace

namespace {
// Table -> columns of a database (user tables only).
std::map<std::string, std::vector<std::string>> tables_of(Database& db) {
  std::map<std::string, std::vector<std::string>> out;
  auto t = db.prepare("SELECT name FROM sqlite_master WHERE type='table' AND name NOT LIKE 'sqlite_%' ORDER BY name");
  while (t.step()) out[t.text(0)];
  for (auto& [name, columns] : out) {
    auto c = db.prepare("SELECT name FROM pragma_table_info(?1)");
    c.bind(1, name);
    while (c.step()) columns.push_back(c.text(0));
  }
  return out;
}

std::string joined(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}
}  // namespace

// A file that is not powdem's is refused before anything in it changes (docs/DATABASE.md):
// empty (new), or a meta table with this schema version and only powdem's tables, each with
// at least the columns this powdemd uses. A foreign file would otherwise get our tables
// added and then fail every request ("no such column").
void Store::check_foreign(const std::string& path) {
  const auto found = tables_of(db_);
  if (found.empty()) return;
  const std::string untouched = "; it is left untouched (give powdemd a new --db)";
  const auto meta = found.find("meta");
  if (meta == found.end())
    throw StoreError(path + ": not a powdem database (no meta table with a schema version; tables: " +
                     [&] { std::vector<std::string> n; for (const auto& [k, v] : found) n.push_back(k); return joined(n); }() +
                     ")" + untouched);
  const auto& mc = meta->second;
  if (std::find(mc.begin(), mc.end(), "key") == mc.end() || std::find(mc.begin(), mc.end(), "value") == mc.end())
    throw StoreError(path + ": not a powdem database (its meta table has columns " + joined(mc) +
                     ", not key and value; no schema version)" + untouched);
  auto v = db_.prepare("SELECT value FROM meta WHERE key='schema_version'");
  const std::string version = v.step() ? v.text(0) : std::string("(none)");
  if (version != kSchemaVersion)
    throw StoreError(path + ": database schema version " + version + ", this powdemd needs version " + kSchemaVersion +
                     " (results stored per test type); it is left untouched: keep it for the "
                     "powdemd that wrote it and give this one a new --db (docs/DATABASE.md)");
  // What ours look like: the schema, created in memory.
  Database reference(":memory:");
  reference.exec(kSchemaSql);
  reference.exec(kServiceSchemaSql);
  const auto ours = tables_of(reference);
  for (const auto& [name, columns] : found) {
    const auto it = ours.find(name);
    if (it == ours.end())
      throw StoreError(path + ": schema version " + version + " but table '" + name +
                       "' is not powdem's (powdem's: " +
                       [&] { std::vector<std::string> n; for (const auto& [k, c] : ours) n.push_back(k); return joined(n); }() +
                       ")" + untouched);
    std::vector<std::string> missing;
    for (const auto& c : it->second)
      if (std::find(columns.begin(), columns.end(), c) == columns.end()) missing.push_back(c);
    if (!missing.empty())
      throw StoreError(path + ": schema version " + version + " but its table '" + name + "' lacks the column(s) " +
                       joined(missing) + untouched);
  }
}

Store::Store(const std::string& path) : db_(path) {
  try {
    check_foreign(path);  // reads only: nothing changes in a refused file, not even its journal mode
    db_.exec("PRAGMA journal_mode=WAL");
    db_.exec("PRAGMA synchronous=NORMAL");
    db_.exec("PRAGMA foreign_keys=ON");
    Transaction t(db_);
    db_.exec(kSchemaSql);
    db_.exec(kServiceSchemaSql);
    t.commit();
  } catch (const StoreError& e) {
    // "file is not a database" and the like: name the file.
    if (std::string(e.what()).rfind(path + ":", 0) == 0) throw;
    throw StoreError(path + ": " + e.what());
  }
}

int Store::requeue_running(double now) {
  Transaction t(db_);
  db_.prepare("UPDATE replicas SET state='queued', worker=NULL, lease_expires=NULL WHERE state='running'").run();
  const int n = db_.changes();
  db_.prepare("UPDATE workers SET state='lost', last_seen=?1 WHERE state IN ('idle','busy')").bind(1, now).run();
  t.commit();
  return n;
}

long long Store::submit(const json& spec, double now) {
  Transaction t(db_);
  const long long job = insert_job(spec, now);
  t.commit();
  return job;
}

long long Store::submit_study(const std::string& name, const json& study, const json& points, double now) {
  Transaction t(db_);
  db_.prepare("INSERT INTO studies(name, spec, submitted_at) VALUES (?1, ?2, ?3)")
      .bind(1, name).bind(2, study.dump()).bind(3, now).run();
  const long long id = db_.last_insert_id();
  long long k = 0;
  for (const auto& p : points) {
    const long long job = insert_job(p.at("spec"), now);
    db_.prepare("INSERT INTO study_points(study_id, point, job_id, swept) VALUES (?1, ?2, ?3, ?4)")
        .bind(1, id).bind(2, ++k).bind(3, job).bind(4, p.at("values").dump()).run();
  }
  t.commit();
  return id;
}

json Store::study(long long study) {
  auto s = db_.prepare("SELECT name, submitted_at, spec FROM studies WHERE id=?1");
  s.bind(1, study);
  if (!s.step()) return nullptr;
  json out = {{"study", study}, {"name", s.text(0)}, {"submitted_at", s.real(1)},
              {"spec", json::parse(s.text(2))}, {"points", json::array()}};
  auto p = db_.prepare("SELECT point, job_id, swept FROM study_points WHERE study_id=?1 ORDER BY point");
  p.bind(1, study);
  while (p.step())
    out["points"].push_back({{"point", p.integer(0)}, {"job", p.integer(1)}, {"values", json::parse(p.text(2))}});
  return out;
}

json Store::studies() {
  auto s = db_.prepare(
      "SELECT st.id, st.name, st.submitted_at, COUNT(p.point), "
      "COALESCE(SUM(j.state IN ('done','failed','cancelled')), 0) FROM studies st "
      "LEFT JOIN study_points p ON p.study_id = st.id LEFT JOIN jobs j ON j.id = p.job_id "
      "GROUP BY st.id ORDER BY st.id");
  json out = json::array();
  while (s.step())
    out.push_back({{"study", s.integer(0)}, {"name", s.text(1)}, {"submitted_at", s.real(2)},
                   {"points", s.integer(3)}, {"jobs_ended", s.integer(4)}});
  return out;
}

json Store::mean_rumpf(long long job) {
  const auto sample = weibull_sample(job);
  return sample && sample->rumpf_count > 0 ? json(sample->rumpf_sum / static_cast<double>(sample->rumpf_count))
                                           : json(nullptr);
}

long long Store::insert_job(const json& spec, double now) {
  const long long replicas = spec.at("replicas").get<long long>();
  db_.prepare(
         "INSERT INTO jobs(name, test, bond_state, diameter, particles, replicas, seed, spec, state, submitted_at) "
         "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, 'queued', ?9)")
      .bind(1, spec.value("name", std::string()))
      .bind(2, spec.at("test").get<std::string>())
      .bind(3, spec.at("bond_state").get<std::string>())
      .bind(4, spec.at("diameter").get<double>())
      .bind(5, spec.at("particles").get<long long>())
      .bind(6, replicas)
      .bind(7, static_cast<long long>(spec.at("seed").get<std::uint64_t>()))
      .bind(8, spec.dump())
      .bind(9, now)
      .run();
  const long long job = db_.last_insert_id();
  auto insert = db_.prepare("INSERT INTO replicas(job_id, idx, state) VALUES (?1, ?2, 'queued')");
  for (long long i = 0; i < replicas; ++i) {
    insert.bind(1, job).bind(2, i).run();
    insert.reset();
  }
  return job;
}

std::optional<Assignment> Store::next_queued(long long after_job) {
  auto pick = [&](const char* sql, long long arg) -> std::optional<Assignment> {
    auto s = db_.prepare(sql);
    s.bind(1, arg);
    if (!s.step()) return std::nullopt;
    Assignment a;
    a.replica = s.integer(0);
    a.job = s.integer(1);
    a.index = s.integer(2);
    a.attempt = static_cast<int>(s.integer(3)) + 1;
    a.spec = json::parse(s.text(4));
    return a;
  };
  // The lowest-index queued replica of the next job (in id order, wrapping) that has one.
  static constexpr const char* kAfter =
      "SELECT r.id, r.job_id, r.idx, r.attempts, j.spec FROM replicas r JOIN jobs j ON j.id = r.job_id "
      "WHERE r.state='queued' AND r.job_id > ?1 ORDER BY r.job_id, r.idx LIMIT 1";
  auto a = pick(kAfter, after_job);
  if (!a) a = pick(kAfter, 0);
  if (a) a->checkpoint = checkpoint(a->replica);
  return a;
}

std::optional<StoredCheckpoint> Store::checkpoint(long long replica) {
  auto s = db_.prepare("SELECT test, spec_hash, step, strain, strain_max, bytes, attempt, received_at "
                       "FROM checkpoints WHERE replica_id=?1");
  s.bind(1, replica);
  if (!s.step()) return std::nullopt;
  StoredCheckpoint c;
  c.test = s.text(0);
  c.spec_hash = s.text(1);
  c.step = s.integer(2);
  c.strain = s.real(3);
  c.strain_max = s.real(4);
  c.bytes = s.blob(5);
  c.attempt = static_cast<int>(s.integer(6));
  c.received_at = s.real(7);
  return c;
}

Outcome Store::store_checkpoint(long long replica, const StoredCheckpoint& c, std::string_view bytes,
                                const std::string& session, double now) {
  Transaction t(db_);
  const std::string state = replica_state(replica);
  if (state != "queued" && state != "running") return Outcome::Ignored;
  if (lease_session(replica) != session || session.empty()) return Outcome::Refused;
  auto held = db_.prepare("SELECT step FROM checkpoints WHERE replica_id=?1");
  held.bind(1, replica);
  if (held.step() && held.integer(0) >= c.step) return Outcome::Duplicate;
  auto a = db_.prepare("SELECT attempts, job_id FROM replicas WHERE id=?1");
  a.bind(1, replica);
  a.step();
  db_.prepare("INSERT OR REPLACE INTO checkpoints(replica_id, job_id, session, attempt, test, spec_hash, step, strain, "
              "strain_max, size, received_at, bytes) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12)")
      .bind(1, replica).bind(2, a.integer(1)).bind(3, session).bind(4, a.integer(0)).bind(5, c.test)
      .bind(6, c.spec_hash).bind(7, c.step).bind(8, c.strain).bind(9, c.strain_max)
      .bind(10, static_cast<long long>(bytes.size())).bind(11, now).bind_blob(12, bytes)
      .run();
  t.commit();
  return Outcome::Stored;
}

void Store::record_resume(long long replica, const ResumeReport& r, double now) {
  if (!r.from_step && r.refused.empty()) return;
  db_.prepare("INSERT INTO resumes(replica_id, attempt, resumed_from_step, refused, at) "
              "SELECT id, attempts, ?2, ?3, ?4 FROM replicas WHERE id=?1 "
              "ON CONFLICT(replica_id, attempt) DO UPDATE SET resumed_from_step=excluded.resumed_from_step, "
              "refused=excluded.refused, at=excluded.at")
      .bind(1, replica).bind(2, r.from_step)
      .bind(3, r.refused.empty() ? std::optional<std::string>() : std::optional<std::string>(r.refused))
      .bind(4, now).run();
}

void Store::mark_running(long long replica, const std::string& worker, const std::string& session, double now,
                         double lease_expires) {
  Transaction t(db_);
  // The checkpoint this dispatch carries (if any) is recorded as offered to the attempt.
  db_.prepare("INSERT OR REPLACE INTO resumes(replica_id, attempt, offered_step, at) "
              "SELECT c.replica_id, r.attempts + 1, c.step, ?2 FROM checkpoints c JOIN replicas r ON r.id = c.replica_id "
              "WHERE c.replica_id=?1")
      .bind(1, replica).bind(2, now).run();
  db_.prepare("INSERT OR REPLACE INTO leases(replica_id, session, confirmed) VALUES (?1, ?2, 0)")
      .bind(1, replica).bind(2, session).run();
  db_.prepare(
         "UPDATE replicas SET state='running', attempts=attempts+1, worker=?2, started_at=?3, lease_expires=?4 "
         "WHERE id=?1")
      .bind(1, replica).bind(2, worker).bind(3, now).bind(4, lease_expires).run();
  db_.prepare(
         "UPDATE jobs SET state='running', started_at=COALESCE(started_at, ?2) "
         "WHERE id=(SELECT job_id FROM replicas WHERE id=?1) AND state='queued'")
      .bind(1, replica).bind(2, now).run();
  db_.prepare("UPDATE workers SET state='busy', last_seen=?2 WHERE name=?1").bind(1, worker).bind(2, now).run();
  t.commit();
}

void Store::renew_lease(long long replica, double expires) {
  Transaction t(db_);
  db_.prepare("UPDATE replicas SET lease_expires=?2 WHERE id=?1 AND state='running'").bind(1, replica).bind(2, expires).run();
  t.commit();
}

void Store::confirm(long long replica, const std::string& session) {
  Transaction t(db_);
  db_.prepare("UPDATE leases SET confirmed=1 WHERE replica_id=?1 AND session=?2 AND confirmed=0")
      .bind(1, replica).bind(2, session).run();
  t.commit();
}

std::string Store::lease_session(long long replica) {
  auto s = db_.prepare("SELECT session FROM leases WHERE replica_id=?1");
  s.bind(1, replica);
  return s.step() ? s.text(0) : std::string();
}

bool Store::adopt(long long replica, const std::string& worker, const std::string& session, double now) {
  (void)now;
  Transaction t(db_);
  db_.prepare("UPDATE replicas SET state='running', worker=?2 WHERE id=?1 AND state='queued' "
              "AND EXISTS (SELECT 1 FROM leases WHERE replica_id=?1 AND session=?3)")
      .bind(1, replica).bind(2, worker).bind(3, session).run();
  const bool adopted = db_.changes() == 1;
  t.commit();
  return adopted;
}

Outcome Store::store_result(long long replica, const json& result, const std::string& curve_csv,
                            const std::string& worker, const std::string& session, double now,
                            const ResumeReport& resume) {
  Transaction t(db_);
  const std::string state = replica_state(replica);
  if (state == "done") return Outcome::Duplicate;
  if (state != "queued" && state != "running") return Outcome::Ignored;
  if (lease_session(replica) != session || session.empty()) return Outcome::Refused;
  db_.prepare("DELETE FROM leases WHERE replica_id=?1").bind(1, replica).run();
  db_.prepare("DELETE FROM checkpoints WHERE replica_id=?1").bind(1, replica).run();  // it has served
  record_resume(replica, resume, now);
  // Only the common core goes into columns; the test's block stays in the result JSON,
  // where its view (<test>_replicas) finds it.
  // NULL without wall_seconds (a double and a flag rather than std::optional<double>: GCC 12
  // warns of an optional's payload "maybe uninitialized" once this function is inlined).
  const bool has_wall = result.contains("wall_seconds") && result["wall_seconds"].is_number();
  const double wall_seconds = has_wall ? result["wall_seconds"].get<double>() : 0.0;
  db_.prepare(
         "UPDATE replicas SET state='done', worker=?2, finished_at=?3, seed=?4, wall_time=?5, result=?6, "
         "error=NULL, lease_expires=NULL WHERE id=?1")
      .bind(1, replica).bind(2, worker).bind(3, now)
      .bind(4, result.contains("seed") ? std::optional<long long>(static_cast<long long>(result["seed"].get<std::uint64_t>()))
                                       : std::nullopt)
      .bind(5, has_wall ? std::optional<double>(wall_seconds) : std::nullopt)
      .bind(6, result.dump())
      .run();
  db_.prepare("INSERT INTO curves(replica_id, csv) VALUES (?1, ?2)").bind(1, replica).bind(2, curve_csv).run();
  db_.prepare("UPDATE workers SET replicas_done=replicas_done+1, last_seen=?2 WHERE name=?1")
      .bind(1, worker).bind(2, now).run();
  finish_job_if_complete(job_of(replica), now);
  t.commit();
  return Outcome::Stored;
}

Outcome Store::store_failure(long long replica, std::optional<long long> seed, const std::string& error,
                             const std::string& session, double now, const ResumeReport& resume) {
  Transaction t(db_);
  const std::string state = replica_state(replica);
  if (state != "queued" && state != "running") return Outcome::Ignored;
  if (lease_session(replica) != session || session.empty()) return Outcome::Refused;
  db_.prepare("DELETE FROM leases WHERE replica_id=?1").bind(1, replica).run();
  db_.prepare("DELETE FROM checkpoints WHERE replica_id=?1").bind(1, replica).run();  // failed for good
  record_resume(replica, resume, now);
  db_.prepare("UPDATE replicas SET state='failed', finished_at=?2, error=?3, seed=COALESCE(?4, seed), "
              "lease_expires=NULL WHERE id=?1")
      .bind(1, replica).bind(2, now).bind(3, error).bind(4, seed).run();
  finish_job_if_complete(job_of(replica), now);
  t.commit();
  return Outcome::Stored;
}

std::string Store::lose(long long replica, const std::string& reason, int max_attempts, double now, bool graceful) {
  Transaction t(db_);
  auto s = db_.prepare(
      "SELECT r.state, r.attempts, r.worker, COALESCE(l.confirmed, 0) FROM replicas r "
      "LEFT JOIN leases l ON l.replica_id = r.id WHERE r.id=?1");
  s.bind(1, replica);
  if (!s.step()) return {};
  if (s.text(0) != "running") return s.text(0);
  const long long attempts = s.integer(1);
  const std::string worker = s.text(2);
  const bool counted = !graceful && s.integer(3) != 0;
  db_.prepare("DELETE FROM leases WHERE replica_id=?1").bind(1, replica).run();
  db_.prepare("UPDATE workers SET replicas_lost=replicas_lost+1 WHERE name=?1").bind(1, worker).run();
  std::string state;
  if (!counted) {
    // Not the replica's doing: the dispatch is taken back (docs/SERVICE.md, Reliability).
    db_.prepare("UPDATE replicas SET state='queued', worker=NULL, lease_expires=NULL, error=?2, "
                "attempts=MAX(attempts-1, 0) WHERE id=?1")
        .bind(1, replica).bind(2, reason + (graceful ? " (returned: not counted)" : " (never confirmed: not counted)"))
        .run();
    state = "queued";
  } else if (attempts >= max_attempts) {
    db_.prepare("DELETE FROM checkpoints WHERE replica_id=?1").bind(1, replica).run();
    db_.prepare("UPDATE replicas SET state='failed', finished_at=?2, error=?3, lease_expires=NULL WHERE id=?1")
        .bind(1, replica).bind(2, now)
        .bind(3, reason + " (attempt " + std::to_string(attempts) + " of " + std::to_string(max_attempts) +
                     ": no attempts left)")
        .run();
    finish_job_if_complete(job_of(replica), now);
    state = "failed";
  } else {
    db_.prepare("UPDATE replicas SET state='queued', worker=NULL, lease_expires=NULL, error=?2 WHERE id=?1")
        .bind(1, replica).bind(2, reason).run();
    state = "queued";
  }
  t.commit();
  return state;
}

std::vector<long long> Store::cancel(long long job, double now) {
  Transaction t(db_);
  std::vector<long long> running;
  auto s = db_.prepare("SELECT id FROM replicas WHERE job_id=?1 AND state='running'");
  s.bind(1, job);
  while (s.step()) running.push_back(s.integer(0));
  db_.prepare("DELETE FROM leases WHERE replica_id IN (SELECT id FROM replicas WHERE job_id=?1 AND state IN "
              "('queued','running'))")
      .bind(1, job).run();
  db_.prepare("DELETE FROM checkpoints WHERE job_id=?1").bind(1, job).run();
  db_.prepare("UPDATE replicas SET state='cancelled', finished_at=?2, lease_expires=NULL "
              "WHERE job_id=?1 AND state IN ('queued','running')")
      .bind(1, job).bind(2, now).run();
  db_.prepare("UPDATE jobs SET state='cancelled', finished_at=?2 WHERE id=?1 AND state IN ('queued','running')")
      .bind(1, job).bind(2, now).run();
  t.commit();
  return running;
}

void Store::worker_seen(const std::string& name, const std::string& host, int threads, const std::string& state,
                        double now) {
  Transaction t(db_);
  db_.prepare(
         "INSERT INTO workers(name, host, threads, state, first_seen, last_seen) VALUES (?1, ?2, ?3, ?4, ?5, ?5) "
         "ON CONFLICT(name) DO UPDATE SET host=excluded.host, threads=excluded.threads, state=excluded.state, "
         "last_seen=excluded.last_seen")
      .bind(1, name).bind(2, host).bind(3, static_cast<long long>(threads)).bind(4, state).bind(5, now).run();
  t.commit();
}

void Store::finish_job_if_complete(long long job, double now) {
  auto s = db_.prepare(
      "SELECT SUM(state IN ('queued','running')), SUM(state='done'), SUM(state='failed'), COUNT(*) "
      "FROM replicas WHERE job_id=?1");
  s.bind(1, job);
  s.step();
  if (s.integer(0) > 0) return;
  const long long done = s.integer(1), failed = s.integer(2), total = s.integer(3);
  const std::optional<std::string> error =
      failed > 0 ? std::optional<std::string>(std::to_string(failed) + " of " + std::to_string(total) +
                                              " replicas failed")
                 : std::nullopt;
  db_.prepare("UPDATE jobs SET state=?2, finished_at=?3, error=?4 WHERE id=?1 AND state IN ('queued','running')")
      .bind(1, job).bind(2, std::string(done > 0 ? "done" : "failed")).bind(3, now).bind(4, error).run();
}

long long Store::stop_adaptive(long long job, const std::string& reason, const std::vector<long long>& used,
                               double sigma0, double ci_low, double ci_high, double now) {
  Transaction t(db_);
  db_.prepare("DELETE FROM leases WHERE replica_id IN (SELECT id FROM replicas WHERE job_id=?1 AND state='queued')")
      .bind(1, job).run();
  db_.prepare("DELETE FROM checkpoints WHERE replica_id IN (SELECT id FROM replicas WHERE job_id=?1 AND state='queued')")
      .bind(1, job).run();
  db_.prepare("UPDATE replicas SET state='cancelled', finished_at=?2, error=?3, lease_expires=NULL "
              "WHERE job_id=?1 AND state='queued'")
      .bind(1, job).bind(2, now).bind(3, "adaptive stop: " + reason).run();
  const long long cancelled = db_.changes();
  db_.prepare("INSERT INTO adaptive_stops(job_id, stopped_at, reason, n, used, sigma0, sigma0_ci_low, sigma0_ci_high, "
              "cancelled) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)")
      .bind(1, job).bind(2, now).bind(3, reason).bind(4, static_cast<long long>(used.size()))
      .bind(5, json(used).dump()).bind(6, sigma0).bind(7, ci_low).bind(8, ci_high).bind(9, cancelled).run();
  finish_job_if_complete(job, now);
  t.commit();
  return cancelled;
}

json Store::adaptive_stop(long long job) {
  auto s = db_.prepare("SELECT stopped_at, reason, n, used, sigma0, sigma0_ci_low, sigma0_ci_high, cancelled "
                       "FROM adaptive_stops WHERE job_id=?1");
  s.bind(1, job);
  if (!s.step()) return nullptr;
  return {{"stopped_early", true}, {"stopped_at", s.real(0)}, {"reason", s.text(1)}, {"n", s.integer(2)},
          {"used", json::parse(s.text(3))}, {"sigma0", s.real(4)}, {"sigma0_ci", {s.real(5), s.real(6)}},
          {"cancelled", s.integer(7)}};
}

long long Store::job_of(long long replica) {
  auto s = db_.prepare("SELECT job_id FROM replicas WHERE id=?1");
  s.bind(1, replica);
  return s.step() ? s.integer(0) : 0;
}

std::string Store::replica_state(long long replica) {
  auto s = db_.prepare("SELECT state FROM replicas WHERE id=?1");
  s.bind(1, replica);
  return s.step() ? s.text(0) : std::string();
}

bool Store::job_exists(long long job) {
  auto s = db_.prepare("SELECT 1 FROM jobs WHERE id=?1");
  s.bind(1, job);
  return s.step();
}

namespace {
constexpr const char* kJobColumns =
    "SELECT s.job_id, s.name, s.state, s.bond_state, s.diameter, s.particles, s.replicas, s.queued, s.running, "
    "s.done, s.failed, s.cancelled, s.mean_strength, s.submitted_at, s.finished_at, j.error, j.spec "
    "FROM job_summary s JOIN jobs j ON j.id = s.job_id ";

json job_row(const Statement& s, bool with_spec) {
  json j = {{"job", s.integer(0)},          {"name", s.text(1)},         {"state", s.text(2)},
            {"bond_state", s.text(3)},      {"diameter", s.real(4)},     {"particles", s.integer(5)},
            {"replicas", s.integer(6)},     {"queued", s.integer(7)},    {"running", s.integer(8)},
            {"done", s.integer(9)},         {"failed", s.integer(10)},   {"cancelled", s.integer(11)},
            {"mean_strength", opt(s.opt_real(12))}, {"submitted_at", s.real(13)},
            {"finished_at", opt(s.opt_real(14))},   {"error", s.null(15) ? json(nullptr) : json(s.text(15))}};
  if (with_spec) j["spec"] = json::parse(s.text(16));
  return j;
}
}  // namespace

json Store::job(long long job) {
  auto s = db_.prepare(std::string(kJobColumns) + "WHERE s.job_id=?1");
  s.bind(1, job);
  return s.step() ? job_row(s, true) : json();
}

json Store::jobs(bool active_only) {
  auto s = db_.prepare(std::string(kJobColumns) +
                       (active_only ? "WHERE s.state IN ('queued','running') " : "") + "ORDER BY s.job_id");
  json out = json::array();
  while (s.step()) out.push_back(job_row(s, false));
  return out;
}

namespace {
// The view of a test type, or "" for a name that cannot be one (tests are schema enum
// values: lower-case words).
std::string test_view(const std::string& test) {
  if (test.empty() || !std::all_of(test.begin(), test.end(), [](char c) { return (c >= 'a' && c <= 'z') || c == '_'; }))
    return {};
  return test + "_replicas";
}
constexpr int kViewKeys = 4;  // replica_id, job_id, replica, state

json cell(const Statement& s, int col) {
  switch (s.column_type(col)) {
    case SQLITE_INTEGER: return s.integer(col);
    case SQLITE_FLOAT: return s.real(col);
    case SQLITE_NULL: return nullptr;
    default: return s.text(col);
  }
}
}  // namespace

std::string Store::job_test(long long job) {
  auto s = db_.prepare("SELECT test FROM jobs WHERE id=?1");
  s.bind(1, job);
  return s.step() ? s.text(0) : std::string();
}

std::vector<std::string> Store::headline_columns(const std::string& test) {
  const std::string view = test_view(test);
  if (view.empty()) return {};
  auto exists = db_.prepare("SELECT 1 FROM sqlite_master WHERE type='view' AND name=?1");
  exists.bind(1, view);
  if (!exists.step()) return {};
  auto s = db_.prepare("SELECT * FROM " + view + " LIMIT 0");
  std::vector<std::string> out;
  for (int c = kViewKeys; c < s.columns(); ++c) out.push_back(s.column_name(c));
  return out;
}

json Store::replicas(long long job) {
  // With the checkpoint kept (its step) and what the latest attempt did with the one it was
  // given (docs/SERVICE.md, Checkpoints).
  auto s = db_.prepare(
      "SELECT r.id, r.idx, r.seed, r.state, r.attempts, r.worker, r.wall_time, r.error, c.step, m.resumed_from_step, "
      "m.refused FROM replicas r LEFT JOIN checkpoints c ON c.replica_id = r.id "
      "LEFT JOIN resumes m ON m.replica_id = r.id AND m.attempt = r.attempts WHERE r.job_id=?1 ORDER BY r.idx");
  s.bind(1, job);
  json out = json::array();
  std::map<long long, std::size_t> row_of;  // replica id -> row
  while (s.step()) {
    row_of[s.integer(0)] = out.size();
    out.push_back({{"index", s.integer(1)}, {"seed", opt(s.opt_integer(2))}, {"state", s.text(3)},
                   {"attempts", s.integer(4)}, {"worker", s.null(5) ? json(nullptr) : json(s.text(5))},
                   {"wall_time", opt(s.opt_real(6))}, {"error", s.null(7) ? json(nullptr) : json(s.text(7))},
                   {"checkpoint_step", opt(s.opt_integer(8))}, {"resumed_from_step", opt(s.opt_integer(9))},
                   {"resume_refused", s.null(10) ? json(nullptr) : json(s.text(10))}});
  }
  // The test's headline fields, from its view (NULL until a replica is done).
  const std::string view = test_view(job_test(job));
  if (!view.empty() && !headline_columns(job_test(job)).empty()) {
    auto h = db_.prepare("SELECT * FROM " + view + " WHERE job_id=?1");
    h.bind(1, job);
    while (h.step()) {
      const auto it = row_of.find(h.integer(0));
      if (it == row_of.end()) continue;
      for (int c = kViewKeys; c < h.columns(); ++c) out[it->second][h.column_name(c)] = cell(h, c);
    }
  }
  return out;
}

json Store::curves(long long job) {
  auto s = db_.prepare(
      "SELECT r.idx, r.seed, c.csv FROM replicas r JOIN curves c ON c.replica_id = r.id WHERE r.job_id=?1 "
      "ORDER BY r.idx");
  s.bind(1, job);
  json out = json::array();
  while (s.step()) out.push_back({{"index", s.integer(0)}, {"seed", opt(s.opt_integer(1))}, {"csv", s.text(2)}});
  return out;
}

std::optional<std::vector<double>> Store::strengths(long long job) {
  const std::string test = job_test(job);
  const auto columns = headline_columns(test);
  if (std::find(columns.begin(), columns.end(), "strength") == columns.end()) return std::nullopt;
  auto s = db_.prepare("SELECT strength FROM " + test_view(test) +
                       " WHERE job_id=?1 AND state='done' AND strength IS NOT NULL");
  s.bind(1, job);
  std::vector<double> out;
  while (s.step()) out.push_back(s.real(0));
  return out;
}

long long Store::not_quasi_static(long long job) {
  const std::string test = job_test(job);
  const auto columns = headline_columns(test);
  if (std::find(columns.begin(), columns.end(), "strength") == columns.end()) return 0;
  auto s = db_.prepare(
      "SELECT COUNT(*) FROM " + test_view(test) + " v JOIN replicas r ON r.id = v.replica_id "
      "WHERE v.job_id=?1 AND v.state='done' AND v.strength IS NOT NULL "
      "AND json_extract(r.result, '$.quasi_static.ok') = 0");
  s.bind(1, job);
  s.step();
  return s.integer(0);
}

namespace {
// A result's quasi-static flag: `quasi_static.ok` (schemas/result.schema.json), or a bare
// boolean `quasi_static`, at the top level or under the test block; null when absent. The
// same reading as the client's `--db` path (client/src/db_read.cpp), so both give one fit.
json quasi_static_flag(const json& result, const std::string& test) {
  for (const json* r : {&result, result.contains(test) ? &result[test] : nullptr}) {
    if (!r || !r->is_object() || !r->contains("quasi_static")) continue;
    const json& q = (*r)["quasi_static"];
    if (q.is_boolean()) return q;
    if (q.is_object() && q.contains("ok") && q["ok"].is_boolean()) return q["ok"];
  }
  return nullptr;
}
}  // namespace

std::optional<Store::WeibullSample> Store::weibull_sample(long long job) {
  const std::string test = job_test(job);
  const auto columns = headline_columns(test);
  if (std::find(columns.begin(), columns.end(), "strength") == columns.end()) return std::nullopt;
  auto s = db_.prepare("SELECT r.state, v.strength, r.result, r.idx FROM replicas r JOIN " + test_view(test) +
                       " v ON v.replica_id = r.id WHERE r.job_id=?1 ORDER BY r.idx");
  s.bind(1, job);
  WeibullSample out;
  out.excluded = {{"failed", 0}, {"not_quasi_static", 0}, {"cancelled", 0}, {"unfinished", 0}};
  while (s.step()) {
    const std::string state = s.text(0);
    if (state == "failed") ++out.excluded["failed"];
    else if (state == "cancelled") ++out.excluded["cancelled"];
    else if (state != "done") ++out.excluded["unfinished"];
    else if (!s.null(2) && quasi_static_flag(json::parse(s.text(2), nullptr, false), test) == false)
      ++out.excluded["not_quasi_static"];
    else if (s.null(1)) ++out.excluded["failed"];
    else {
      out.strengths.push_back(s.real(1));
      out.used_replicas.push_back(s.integer(3));
      // Rumpf's estimate as the client's --db path reads it (client/src/db_read.cpp).
      const json r = s.null(2) ? json() : json::parse(s.text(2), nullptr, false);
      const json* rumpf = r.is_object() && r.contains("rumpf") ? &r["rumpf"]
                          : r.is_object() && r.contains(test) && r[test].is_object() && r[test].contains("rumpf")
                              ? &r[test]["rumpf"] : nullptr;
      if (rumpf && rumpf->is_number()) out.rumpf_sum += rumpf->get<double>(), ++out.rumpf_count;
    }
  }
  std::sort(out.strengths.begin(), out.strengths.end());
  return out;
}

long long Store::queued_count() {
  auto s = db_.prepare("SELECT COUNT(*) FROM replicas WHERE state='queued'");
  s.step();
  return s.integer(0);
}

}  // namespace powdem::server
