#pragma once
// What a worker lets one replica use (docs/SERVICE.md, "Budgets" and "Sample files"): a
// wall-time and a memory budget, checked from the replica's progress callback (every few
// hundred steps) and by the network thread, and the one folder sample files are read from.
#include <string>
#include <nlohmann/json.hpp>

namespace powdem::worker {

struct ReplicaLimits {
  double max_seconds = 48 * 3600.0;                 // wall time of one replica; 0: none
  double max_bytes = 4.0 * 1024 * 1024 * 1024;      // resident memory of the worker; 0: none
  std::string sample_dir;                           // "": sample files refused
};

// The worker process's resident memory now (/proc/self/statm), bytes.
double resident_bytes();

// "" while within the budget, else the breach: "memory budget exceeded: 4.1 GiB > 4 GiB at
// step N", "wall-time budget exceeded: 3.0 h > 2 h at step N".
std::string budget_breach(const ReplicaLimits& limits, double seconds, double bytes, long long step);

// The spec's /sample/sample_file checked against the sample folder: inside it once symlinks
// are resolved, a regular file. Rewrites the field to the resolved path and returns "", or
// returns the refusal naming the field (the replica then fails as a bad spec).
std::string check_sample_file(nlohmann::json& spec, const std::string& sample_dir);

}  // namespace powdem::worker
