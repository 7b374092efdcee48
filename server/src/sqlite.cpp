#include "sqlite.hpp"

namespace powdem::server {

Statement::Statement(sqlite3* db, const std::string& sql) : db_(db) {
  if (sqlite3_prepare_v2(db, sql.c_str(), -1, &stmt_, nullptr) != SQLITE_OK)
    throw StoreError("sqlite prepare: " + std::string(sqlite3_errmsg(db)) + " in: " + sql);
}
Statement::~Statement() { sqlite3_finalize(stmt_); }

static void check_bind(sqlite3* db, int rc) {
  if (rc != SQLITE_OK) throw StoreError("sqlite bind: " + std::string(sqlite3_errmsg(db)));
}
Statement& Statement::bind(int i, long long v) {
  check_bind(db_, sqlite3_bind_int64(stmt_, i, v));
  return *this;
}
Statement& Statement::bind(int i, double v) {
  check_bind(db_, sqlite3_bind_double(stmt_, i, v));
  return *this;
}
Statement& Statement::bind(int i, const std::string& v) {
  check_bind(db_, sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT));
  return *this;
}
Statement& Statement::bind_blob(int i, std::string_view v) {
  // SQLITE_STATIC: no copy of a checkpoint's megabytes; the caller keeps them until run().
  check_bind(db_, sqlite3_bind_blob64(stmt_, i, v.data(), v.size(), SQLITE_STATIC));
  return *this;
}
Statement& Statement::bind(int i, std::nullopt_t) {
  check_bind(db_, sqlite3_bind_null(stmt_, i));
  return *this;
}
bool Statement::step() {
  const int rc = sqlite3_step(stmt_);
  if (rc == SQLITE_ROW) return true;
  if (rc == SQLITE_DONE) return false;
  throw StoreError("sqlite step: " + std::string(sqlite3_errmsg(db_)));
}
void Statement::run() {
  while (step()) {
  }
}
Statement& Statement::reset() {
  sqlite3_reset(stmt_);
  sqlite3_clear_bindings(stmt_);
  return *this;
}
bool Statement::null(int col) const { return sqlite3_column_type(stmt_, col) == SQLITE_NULL; }
long long Statement::integer(int col) const { return sqlite3_column_int64(stmt_, col); }
double Statement::real(int col) const { return sqlite3_column_double(stmt_, col); }
std::string Statement::text(int col) const {
  const auto* p = sqlite3_column_text(stmt_, col);
  return p ? std::string(reinterpret_cast<const char*>(p), sqlite3_column_bytes(stmt_, col)) : std::string();
}
std::string Statement::blob(int col) const {
  const auto* p = sqlite3_column_blob(stmt_, col);
  return p ? std::string(static_cast<const char*>(p), sqlite3_column_bytes(stmt_, col)) : std::string();
}
std::optional<long long> Statement::opt_integer(int col) const {
  if (null(col)) return std::nullopt;
  return integer(col);
}
int Statement::columns() const { return sqlite3_column_count(stmt_); }
std::string Statement::column_name(int col) const {
  const char* n = sqlite3_column_name(stmt_, col);
  return n ? n : "";
}
int Statement::column_type(int col) const { return sqlite3_column_type(stmt_, col); }

std::optional<double> Statement::opt_real(int col) const {
  if (null(col)) return std::nullopt;
  return real(col);
}

Database::Database(const std::string& path) {
  if (sqlite3_open_v2(path.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK) {
    const std::string message = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    throw StoreError(path + ": cannot open database: " + message);
  }
  // Bounded: an outside writer holding the lock makes one store call fail after this (the
  // loop logs it and goes on heartbeating), instead of freezing the loop for seconds so that
  // every worker reconnects (docs/SERVICE.md, Reliability). Readers open the file read-only.
  sqlite3_busy_timeout(db_, 500);
}
Database::~Database() { sqlite3_close(db_); }

void Database::exec(const std::string& sql) {
  char* error = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error) != SQLITE_OK) {
    const std::string message = error ? error : "unknown error";
    sqlite3_free(error);
    throw StoreError("sqlite: " + message);
  }
}

}  // namespace powdem::server
