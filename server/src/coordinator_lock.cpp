#include "coordinator_lock.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

namespace powdem::server {

namespace fs = std::filesystem;

std::string CoordinatorLock::lock_path(const std::string& db_path) {
  std::error_code ec;
  const fs::path resolved = fs::weakly_canonical(fs::path(db_path), ec);
  return (ec ? db_path : resolved.string()) + "-coordinator.lock";
}

CoordinatorLock::CoordinatorLock(const std::string& db_path) : path_(lock_path(db_path)) {
  fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0)
    throw std::runtime_error(path_ + ": cannot create the coordinator lock file of " + db_path + ": " +
                             std::strerror(errno));
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    std::string holder;
    if (err == EWOULDBLOCK) {
      char buffer[32] = {};
      const ssize_t n = ::pread(fd_, buffer, sizeof buffer - 1, 0);
      for (ssize_t i = 0; i < n && buffer[i] >= '0' && buffer[i] <= '9'; ++i) holder += buffer[i];
    }
    ::close(fd_);
    fd_ = -1;
    if (err == EWOULDBLOCK)
      throw LockRefused(db_path + ": another coordinator (pid " + (holder.empty() ? std::string("unknown") : holder) +
                        ") holds this database (lock " + path_ +
                        "); one coordinator per database. Stop it, or give this one another --db; readers "
                        "(powdem results|weibull|report --db) need no lock");
    throw std::runtime_error(path_ + ": cannot lock: " + std::strerror(err));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    // The lock holds regardless; only the pid shown to a refused coordinator is missing.
  }
}

CoordinatorLock::~CoordinatorLock() {
  if (fd_ >= 0) ::close(fd_);  // releases the lock; the file stays (removing it would race a newcomer)
}

}  // namespace powdem::server
