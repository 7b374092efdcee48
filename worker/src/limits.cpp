#include "limits.hpp"

#include <cerrno>
#include <climits>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sys/stat.h>
#include <unistd.h>
#include "powdem/io/cost_estimate.hpp"  // format_bytes

namespace powdem::worker {

double resident_bytes() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (!f) return 0.0;
  long size = 0, resident = 0;
  const int n = std::fscanf(f, "%ld %ld", &size, &resident);
  std::fclose(f);
  return n == 2 ? double(resident) * double(::sysconf(_SC_PAGESIZE)) : 0.0;
}

namespace {
std::string duration(double s) {
  char b[64];
  if (s < 120) std::snprintf(b, sizeof b, "%.1f s", s);
  else if (s < 7200) std::snprintf(b, sizeof b, "%.1f min", s / 60);
  else std::snprintf(b, sizeof b, "%.2f h", s / 3600);
  return b;
}

std::string realpath_of(const std::string& path, std::string& error) {
  char buffer[PATH_MAX];
  if (!::realpath(path.c_str(), buffer)) {
    error = std::strerror(errno);
    return {};
  }
  return buffer;
}
}  // namespace

std::string budget_breach(const ReplicaLimits& limits, double seconds, double bytes, long long step) {
  const std::string at = step >= 0 ? " at step " + std::to_string(step) : std::string(" before the first step");
  if (limits.max_bytes > 0 && bytes > limits.max_bytes)
    return "memory budget exceeded: " + io::format_bytes(bytes) + " > " + io::format_bytes(limits.max_bytes) + at +
           " (powdem-worker --max-replica-memory)";
  if (limits.max_seconds > 0 && seconds > limits.max_seconds)
    return "wall-time budget exceeded: " + duration(seconds) + " > " + duration(limits.max_seconds) + at +
           " (powdem-worker --max-replica-seconds)";
  return {};
}

std::string check_sample_file(nlohmann::json& spec, const std::string& sample_dir) {
  const auto ptr = nlohmann::json::json_pointer("/sample/sample_file");
  if (!spec.contains(ptr)) return {};
  if (!spec[ptr].is_string()) return "/sample/sample_file: must be a string";
  const std::string given = spec[ptr].get<std::string>();
  if (given.find('\0') != std::string::npos) return "/sample/sample_file: holds U+0000 (NUL)";
  if (sample_dir.empty())
    return "/sample/sample_file: this worker reads no sample files (start powdem-worker with --sample-dir DIR)";
  std::string error;
  const std::string dir = realpath_of(sample_dir, error);
  if (dir.empty()) return "/sample/sample_file: the worker's --sample-dir " + sample_dir + ": " + error;
  // A relative path is taken inside the folder; an absolute one must lead into it.
  const std::string path = !given.empty() && given[0] == '/' ? given : dir + "/" + given;
  const std::string real = realpath_of(path, error);
  if (real.empty()) return "/sample/sample_file: " + given + ": " + error;
  if (real.compare(0, dir.size() + 1, dir + "/") != 0)
    return "/sample/sample_file: " + given + " is outside the worker's sample folder " + dir +
           (real != path ? " (it resolves to " + real + ")" : std::string());
  struct stat st {};
  if (::stat(real.c_str(), &st) != 0 || !S_ISREG(st.st_mode))
    return "/sample/sample_file: " + given + " is not a regular file";
  spec[ptr] = real;
  return {};
}

}  // namespace powdem::worker
