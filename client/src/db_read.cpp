#include "db_read.hpp"

#include <algorithm>

#include <filesystem>
#include <map>
#include <sqlite3.h>
#include "client.hpp"

namespace powdem::client {

using nlohmann::json;

namespace {

// RFC 8089 file: URI of a path; '?', '#' and '%' would end or escape the path.
std::string file_uri(const std::string& path) {
  std::string uri = "file:";
  for (char c : std::filesystem::absolute(path).string()) {
    if (c == '?') uri += "%3f";
    else if (c == '#') uri += "%23";
    else if (c == '%') uri += "%25";
    else uri += c;
  }
  return uri + "?mode=ro";
}

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK)
      throw ClientError(kError, std::string("database: ") + sqlite3_errmsg(db) + " in: " + sql);
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement& bind(int i, long long v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  Statement& bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw ClientError(kError, std::string("database: ") + sqlite3_errmsg(db_));
  }
  int columns() const { return sqlite3_column_count(stmt_); }
  std::string name(int i) const { return sqlite3_column_name(stmt_, i); }
  json value(int i) const {
    switch (sqlite3_column_type(stmt_, i)) {
      case SQLITE_INTEGER: return sqlite3_column_int64(stmt_, i);
      case SQLITE_FLOAT: return sqlite3_column_double(stmt_, i);
      case SQLITE_TEXT: return std::string(reinterpret_cast<const char*>(sqlite3_column_text(stmt_, i)));
      default: return nullptr;
    }
  }
  json row() const {
    json r = json::object();
    for (int i = 0; i < columns(); ++i) r[name(i)] = value(i);
    return r;
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

json parse_or_null(const json& text) {
  if (!text.is_string()) return nullptr;
  return json::parse(text.get<std::string>(), nullptr, false).is_discarded() ? json(nullptr)
                                                                            : json::parse(text.get<std::string>());
}

}  // namespace

json result_quasi_static(const json& result) {
  for (const json* r : {&result, result.contains("crush") ? &result["crush"] : nullptr}) {
    if (!r || !r->is_object() || !r->contains("quasi_static")) continue;
    const json& q = (*r)["quasi_static"];
    if (q.is_boolean()) return q;
    if (q.is_object() && q.contains("ok") && q["ok"].is_boolean()) return q["ok"];
  }
  return nullptr;
}

json result_rumpf(const json& result) {
  if (!result.is_object()) return nullptr;
  if (result.contains("rumpf") && result["rumpf"].is_number()) return result["rumpf"];
  if (result.contains("crush") && result["crush"].is_object() && result["crush"].contains("rumpf") &&
      result["crush"]["rumpf"].is_number())
    return result["crush"]["rumpf"];
  return nullptr;
}

DbReader::DbReader(const std::string& path) : path_(path) {
  if (!std::filesystem::exists(path)) throw ClientError(kError, path + ": no such database file");
  const int rc = sqlite3_open_v2(file_uri(path).c_str(), &db_, SQLITE_OPEN_READONLY | SQLITE_OPEN_URI, nullptr);
  if (rc != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw ClientError(kError, path + ": cannot open read-only: " + msg);
  }
  sqlite3_busy_timeout(db_, 5000);
}

DbReader::~DbReader() { sqlite3_close(db_); }

bool DbReader::has_studies() {
  Statement s(db_, "SELECT 1 FROM sqlite_master WHERE type='table' AND name='study_points'");
  return s.step();
}

json DbReader::study(const std::string& id_or_name) {
  if (!has_studies()) return nullptr;
  const bool by_id = !id_or_name.empty() && id_or_name.size() < 19 &&
                     std::all_of(id_or_name.begin(), id_or_name.end(), [](char c) { return c >= '0' && c <= '9'; });
  Statement s(db_, by_id ? "SELECT id, name FROM studies WHERE id = ?"
                         : "SELECT id, name FROM studies WHERE name = ? ORDER BY id DESC LIMIT 1");  // the latest
  if (by_id) s.bind(1, std::stoll(id_or_name));
  else s.bind(1, id_or_name);
  if (!s.step()) return nullptr;
  const long long id = s.value(0).get<long long>();
  json record = {{"study", id}, {"name", s.value(1)}, {"points", json::array()}};
  Statement p(db_, "SELECT job_id, swept FROM study_points WHERE study_id = ? ORDER BY point");
  p.bind(1, id);
  while (p.step()) record["points"].push_back({{"job", p.value(0)}, {"values", parse_or_null(p.value(1))}});
  return record;
}

json DbReader::studies() {
  json out = json::array();
  if (!has_studies()) return out;
  Statement s(db_,
              "SELECT st.id AS study, st.name, st.submitted_at, COUNT(p.point) AS points, "
              "COALESCE(SUM(j.state IN ('done','failed','cancelled')), 0) AS jobs_ended FROM studies st "
              "LEFT JOIN study_points p ON p.study_id = st.id LEFT JOIN jobs j ON j.id = p.job_id "
              "GROUP BY st.id ORDER BY st.id");
  while (s.step()) out.push_back(s.row());
  return out;
}

std::vector<long long> DbReader::job_ids() {
  Statement s(db_, "SELECT job_id FROM job_summary ORDER BY job_id");
  std::vector<long long> ids;
  while (s.step()) ids.push_back(s.value(0).get<long long>());
  return ids;
}

json DbReader::job(long long job) {
  Statement s(db_,
              "SELECT js.job_id AS job, js.name, js.state, j.test, js.bond_state, js.diameter, js.particles, "
              "js.replicas, js.queued, js.running, js.done, js.failed, js.cancelled, js.mean_strength, j.spec "
              "FROM job_summary js JOIN jobs j ON j.id = js.job_id WHERE js.job_id = ?");
  s.bind(1, job);
  if (!s.step()) throw ClientError(kNotFound, "no job " + std::to_string(job) + " in " + path_);
  json r = s.row();
  r["spec"] = parse_or_null(r["spec"]);
  return r;
}

json DbReader::replicas(long long job) {
  Statement s(db_,
              "SELECT r.idx AS \"index\", COALESCE(f.seed, x.seed) AS seed, r.state, "
              "COALESCE(f.attempts, x.attempts) AS attempts, COALESCE(f.worker, x.worker) AS worker, "
              "f.strength, f.strain_at_strength, f.behaviour, f.fragments, f.D, f.Z, f.wall_time, "
              "r.error, r.result "
              "FROM replicas r "
              "LEFT JOIN finished_replicas f ON f.job_id = r.job_id AND f.replica = r.idx "
              "LEFT JOIN failed_replicas x ON x.job_id = r.job_id AND x.replica = r.idx "
              "WHERE r.job_id = ? ORDER BY r.idx");
  s.bind(1, job);
  json out = json::array();
  while (s.step()) {
    json r = s.row();
    const json result = parse_or_null(r["result"]);
    r.erase("result");
    r["quasi_static"] = result_quasi_static(result);
    r["rumpf"] = result_rumpf(result);
    out.push_back(std::move(r));
  }
  return out;
}

json DbReader::sections(long long job, long long index) {
  Statement s(db_, "SELECT json_extract(result, '$.crush.sections') FROM replicas WHERE job_id = ? AND idx = ?");
  s.bind(1, job);
  s.bind(2, index);
  if (!s.step()) return json::array();
  const json v = parse_or_null(s.value(0));
  return v.is_array() ? v : json::array();
}

json DbReader::results(long long job) {
  const std::string test = this->job(job).value("test", std::string());  // not found -> kNotFound
  json columns = json::array();
  // The view of the test (tests are schema enum values: lower-case words), if it exists.
  std::string view;
  if (!test.empty() && test.find_first_not_of("abcdefghijklmnopqrstuvwxyz_") == std::string::npos) {
    Statement v(db_, "SELECT 1 FROM sqlite_master WHERE type = 'view' AND name = ?");
    const std::string name = test + "_replicas";
    v.bind(1, name);
    if (v.step()) view = name;
  }
  constexpr int kViewKeys = 4;  // replica_id, job_id, replica, state
  if (!view.empty()) {
    Statement h(db_, ("SELECT * FROM " + view + " LIMIT 0").c_str());
    for (int c = kViewKeys; c < h.columns(); ++c) columns.push_back(h.name(c));
  }
  Statement s(db_,
              "SELECT id, idx AS \"index\", seed, state, attempts, worker, wall_time, error FROM replicas "
              "WHERE job_id = ? ORDER BY idx");
  s.bind(1, job);
  json replicas = json::array();
  std::map<long long, std::size_t> row_of;  // replica id -> row
  while (s.step()) {
    json r = s.row();
    row_of[r["id"].get<long long>()] = replicas.size();
    r.erase("id");
    // Checkpoints (docs/SERVICE.md): filled below from the service tables, null in a database
    // written before they existed; the coordinator's `results` has the same fields.
    r["checkpoint_step"] = r["resumed_from_step"] = r["resume_refused"] = nullptr;
    replicas.push_back(std::move(r));
  }
  Statement t(db_, "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name IN ('checkpoints', 'resumes')");
  if (t.step() && t.value(0).get<long long>() == 2) {
    Statement c(db_,
                "SELECT r.id, c.step AS checkpoint_step, m.resumed_from_step, m.refused AS resume_refused "
                "FROM replicas r LEFT JOIN checkpoints c ON c.replica_id = r.id "
                "LEFT JOIN resumes m ON m.replica_id = r.id AND m.attempt = r.attempts WHERE r.job_id = ?");
    c.bind(1, job);
    while (c.step()) {
      const auto it = row_of.find(c.value(0).get<long long>());
      if (it == row_of.end()) continue;
      for (int k = 1; k < c.columns(); ++k) replicas[it->second][c.name(k)] = c.value(k);
    }
  }
  if (!columns.empty()) {
    Statement h(db_, ("SELECT * FROM " + view + " WHERE job_id = ?").c_str());
    h.bind(1, job);
    while (h.step()) {
      const auto it = row_of.find(h.value(0).get<long long>());
      if (it == row_of.end()) continue;
      for (int c = kViewKeys; c < h.columns(); ++c) replicas[it->second][h.name(c)] = h.value(c);
    }
  }
  return {{"job", job}, {"test", test}, {"columns", columns}, {"replicas", replicas}};
}

json DbReader::curves(long long job) {
  Statement s(db_,
              "SELECT r.idx AS \"index\", c.csv FROM curves c JOIN replicas r ON r.id = c.replica_id "
              "WHERE r.job_id = ? ORDER BY r.idx");
  s.bind(1, job);
  json out = json::array();
  while (s.step()) out.push_back(s.row());
  return out;
}

}  // namespace powdem::client
