#pragma once
// One replica of a job: the bridge between a JSON spec and the engine's scenes. The spec's
// "test" picks the runner (test_types.hpp). This is what `powdem sim` and `powdem-worker`
// call; neither knows any contact law, nor any test type.
#include <cstdint>
#include <functional>
#include <string>
#include <stdexcept>
#include <nlohmann/json.hpp>
#include "powdem/io/spec.hpp"  // SpecError

namespace powdem::io {

// A run that failed (numerical guard, blow-up, I/O); what() says why.
struct RunError : std::runtime_error { using std::runtime_error::runtime_error; };

struct ReplicaProgress {
  double strain = 0.0;      // axial strain reached
  double strain_max = 0.0;  // final strain of this replica
  long long steps = 0;
};
// Called every few hundred steps from the computing thread; return false to cancel.
using ProgressFn = std::function<bool(const ReplicaProgress&)>;

struct ReplicaOutput {
  nlohmann::json result;   // the content of result.json (schemas/result.schema.json)
  std::string curve_csv;   // the content of curve.csv (header row, then one row per point)
};

struct ReplicaOptions {
  std::string out_dir;     // if not empty: write result.json, curve.csv and snapshots here
  int threads = 0;         // OpenMP threads (0 = leave as is)
};

// Runs one replica of `spec` (a job spec whose "seed" is the replica's own seed).
// Throws SpecError or RunError; never returns a result for a failed run.
ReplicaOutput run_replica(const nlohmann::json& spec, const ReplicaOptions& options,
                          const ProgressFn& progress = {});

// Replica seed from the job seed and the replica index (splitmix64 of both): results do
// not depend on which worker ran a replica, or when.
std::uint64_t replica_seed(std::uint64_t job_seed, std::uint64_t index);

}  // namespace powdem::io
