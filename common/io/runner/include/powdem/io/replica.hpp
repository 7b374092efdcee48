#pragma once
// One replica of a job: the bridge between a JSON spec and the engine's scenes. The spec's
// "test" picks the runner (test_types.hpp). This is what `powdem sim` and `powdem-worker`
// call; neither knows any contact law, nor any test type.
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <stdexcept>
#include <vector>
#include <nlohmann/json.hpp>
#include "powdem/io/spec.hpp"  // SpecError

namespace powdem::io {

// A run that failed (numerical guard, blow-up, I/O); what() says why.
struct RunError : std::runtime_error { using std::runtime_error::runtime_error; };
// A checkpoint that cannot be resumed from: not a checkpoint, truncated or corrupt, of
// another format version, another test type or another spec (its hash), or not matching the
// replica it is restored into. what() says which.
struct CheckpointError : RunError { using RunError::RunError; };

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

// What a checkpoint says about itself (checkpoint_summary): enough for a coordinator to
// store it beside its replica and for a person to see how far it got.
struct CheckpointSummary {
  std::string test;            // the spec's test type
  std::uint64_t spec_hash = 0; // spec_hash() of the replica's spec
  long long step = 0;          // engine steps of the scene's loading stage done
  double strain = 0.0;         // the replica's progress strain (as ReplicaProgress::strain)
  double strain_max = 0.0;
  std::size_t bytes = 0;
};

// Checkpoints of a replica (docs/FORMATS.md, "Checkpoints"). A checkpoint is written between
// two steps when it is due and changes nothing in the run: continued with `resume`, the
// replica gives the same result.json (timings aside) and curve.csv, byte for byte, as
// without interruption, with any thread count.
struct ReplicaCheckpoints {
  // Wall time between checkpoints, from the start of the run or the previous checkpoint;
  // 0: none (unless `due` is set). A compaction writes one more when its compaction stage
  // starts (the packed volume element).
  double every_seconds = 0.0;
  // Replaces the wall-time rule when set: polled after every step of the loading stage
  // (tests: a deterministic trigger such as "after step N").
  std::function<bool()> due;
  // Receives every checkpoint (the bytes that `resume` takes back, self-describing:
  // checkpoint_summary), on the computing thread between two steps: keep it short (write a
  // file, hand the bytes to another thread that sends them to the coordinator). An exception
  // it throws ends the run as a RunError.
  std::function<void(std::vector<std::uint8_t> bytes, const CheckpointSummary& summary)> write;
  // Not empty: continue the replica from these bytes (a checkpoint of this very spec)
  // instead of from the beginning.
  std::vector<std::uint8_t> resume;
};

struct ReplicaOptions {
  std::string out_dir;     // if not empty: write result.json, curve.csv and snapshots here
  int threads = 0;         // OpenMP threads (0 = leave as is)
  ReplicaCheckpoints checkpoints{};
};

// Runs one replica of `spec` (a job spec whose "seed" is the replica's own seed).
// Throws SpecError or RunError; never returns a result for a failed run.
ReplicaOutput run_replica(const nlohmann::json& spec, const ReplicaOptions& options,
                          const ProgressFn& progress = {});

// The hash a checkpoint of `spec` carries: FNV-1a of the spec with every default filled and
// the numerics preset layered (TestType::full_spec, seed included): two specs that run the
// same replica have the same hash. SpecError for a bad spec.
std::uint64_t spec_hash(const nlohmann::json& spec);
// The header of a checkpoint (CheckpointError if it is not a readable checkpoint).
CheckpointSummary checkpoint_summary(std::span<const std::uint8_t> bytes);
// Checkpoint files: written to PATH.tmp-PID, fsync'ed, renamed over PATH and the folder
// fsync'ed, so that PATH is always a whole checkpoint (the previous one until the rename).
// A failed write throws RunError naming the file; reading a missing or unreadable file
// throws CheckpointError naming it.
void write_checkpoint_file(const std::string& path, std::span<const std::uint8_t> bytes);
std::vector<std::uint8_t> read_checkpoint_file(const std::string& path);

// Replica seed from the job seed and the replica index (splitmix64 of both): results do
// not depend on which worker ran a replica, or when.
std::uint64_t replica_seed(std::uint64_t job_seed, std::uint64_t index);

}  // namespace powdem::io
