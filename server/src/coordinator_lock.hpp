#pragma once
// One coordinator per database (docs/SERVICE.md, Reliability): powdemd holds an exclusive
// flock() on DB + "-coordinator.lock" for its whole life, with its pid written in the file.
// Two coordinators on one file would both dispatch the same queued replicas. The kernel
// drops the lock when the process ends, however it ends (kill -9 included), so a stale file
// never blocks a restart. Read-only readers (`powdem results|weibull|report --db`) never
// take it. flock() is advisory and per host: a database on a network file system shared by
// two hosts is not protected (docs/DATABASE.md).
#include <stdexcept>
#include <string>

namespace powdem::server {

class CoordinatorLock {
 public:
  // Throws LockRefused (another coordinator holds it: its pid in the message) or
  // std::runtime_error (the lock file cannot be created), both naming the lock file.
  explicit CoordinatorLock(const std::string& db_path);
  ~CoordinatorLock();
  CoordinatorLock(const CoordinatorLock&) = delete;
  CoordinatorLock& operator=(const CoordinatorLock&) = delete;
  const std::string& path() const { return path_; }

  // The lock file of a database: DB + "-coordinator.lock", DB with its symlinks resolved
  // (two names of one file share one lock).
  static std::string lock_path(const std::string& db_path);

 private:
  std::string path_;
  int fd_ = -1;
};

struct LockRefused : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace powdem::server
