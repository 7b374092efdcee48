#pragma once
// A thin RAII layer over the SQLite C API: a connection, prepared statements with typed
// binds and columns, and a transaction guard. Errors throw StoreError with SQLite's text.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <sqlite3.h>

namespace powdem::server {

struct StoreError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Statement {
 public:
  Statement(sqlite3* db, const std::string& sql);
  ~Statement();
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, long long v);
  Statement& bind(int i, double v);
  Statement& bind(int i, const std::string& v);
  Statement& bind(int i, std::nullopt_t);
  // A BLOB (bytes as they are); the bytes must stay alive until the statement has run.
  Statement& bind_blob(int i, std::string_view bytes);
  template <class T>
  Statement& bind(int i, const std::optional<T>& v) {
    return v ? bind(i, *v) : bind(i, std::nullopt);
  }
  bool step();        // true while a row is available
  void run();         // step to completion
  Statement& reset();  // ready to bind and run again
  bool null(int col) const;
  long long integer(int col) const;
  double real(int col) const;
  std::string text(int col) const;
  std::string blob(int col) const;  // a BLOB column's bytes
  std::optional<long long> opt_integer(int col) const;
  std::optional<double> opt_real(int col) const;
  // The result columns (for views whose columns the caller does not know in advance).
  int columns() const;
  std::string column_name(int col) const;
  int column_type(int col) const;  // SQLITE_INTEGER, SQLITE_FLOAT, SQLITE_TEXT, SQLITE_BLOB, SQLITE_NULL

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

class Database {
 public:
  explicit Database(const std::string& path);
  ~Database();
  Database(const Database&) = delete;
  Database& operator=(const Database&) = delete;
  void exec(const std::string& sql);
  Statement prepare(const std::string& sql) { return Statement(db_, sql); }
  long long last_insert_id() const { return sqlite3_last_insert_rowid(db_); }
  int changes() const { return sqlite3_changes(db_); }

 private:
  sqlite3* db_ = nullptr;
};

// BEGIN IMMEDIATE ... COMMIT, rolled back if not committed (exception).
class Transaction {
 public:
  explicit Transaction(Database& db) : db_(db) { db_.exec("BEGIN IMMEDIATE"); }
  ~Transaction() {
    if (!done_) try { db_.exec("ROLLBACK"); } catch (...) {}
  }
  void commit() {
    db_.exec("COMMIT");
    done_ = true;
  }

 private:
  Database& db_;
  bool done_ = false;
};

}  // namespace powdem::server
