// run_replica: the spec's "test" picks the runner from the test type table.
#include "powdem/io/replica.hpp"

#include <chrono>
#include <filesystem>
#include <omp.h>
#include "checkpoint_envelope.hpp"
#include "powdem/io/test_types.hpp"
#include "powdem/scene/random.hpp"

namespace powdem::io {

namespace fs = std::filesystem;
using nlohmann::json;

// Kept below 2^53 so the seed is exact as a JSON number in every reader (SQLite, pandas).
std::uint64_t replica_seed(std::uint64_t job_seed, std::uint64_t index) {
  const std::uint64_t h = scene::splitmix64(scene::splitmix64(job_seed) ^ (index * 0x9e3779b97f4a7c15ull + 0x632be59bd9b4e019ull));
  return h >> 11;
}

ReplicaOutput run_replica(const json& spec, const ReplicaOptions& options, const ProgressFn& progress) {
  check_job_spec(spec);  // a bad spec is refused before anything is created
  const std::string test = spec.at("test").get<std::string>();
  const TestType* type = find_test_type(test);
  if (!type) throw SpecError("/test: this runner has no test type '" + test + "'");
  if (options.threads > 0) omp_set_num_threads(options.threads);
  if (!options.out_dir.empty()) {
    std::error_code ec;
    fs::create_directories(options.out_dir, ec);
    if (ec) throw RunError("cannot create output folder " + options.out_dir + ": " + ec.message());
  }

  // Checkpoints: the resume bytes must be a checkpoint of this test and this spec; new ones
  // are wrapped with both (docs/FORMATS.md, "Checkpoints").
  const ReplicaCheckpoints& ck = options.checkpoints;
  const bool writing = ck.write && (ck.due || ck.every_seconds > 0.0);
  const bool resuming = !ck.resume.empty();
  std::uint64_t hash = 0;
  if (writing || resuming) hash = spec_hash(spec);
  SceneCheckpoints scene;
  if (resuming) {
    CheckpointSummary got;
    scene.resume = detail::unwrap_checkpoint(ck.resume, got);
    if (got.test != test)
      throw CheckpointError("checkpoint of a '" + got.test + "' replica, the spec is a '" + test + "' test");
    if (got.spec_hash != hash)
      throw CheckpointError("checkpoint of another spec (its spec hash " + std::to_string(got.spec_hash) +
                            ", this spec's " + std::to_string(hash) + ")");
  }
  if (writing) {
    if (ck.due) {
      scene.due = ck.due;
    } else {
      using Clock = std::chrono::steady_clock;
      const auto every = std::chrono::duration<double>(ck.every_seconds);
      scene.due = [every, last = Clock::now()]() mutable {
        const auto now = Clock::now();
        if (now - last < every) return false;
        last = now;
        return true;
      };
    }
    scene.write = [&ck, &test, hash](std::vector<std::uint8_t> bytes, long long step, double strain, double strain_max) {
      CheckpointSummary s{test, hash, step, strain, strain_max, 0};
      std::vector<std::uint8_t> env = detail::wrap_checkpoint(s, bytes);
      s.bytes = env.size();
      ck.write(std::move(env), s);
    };
  }
  return type->run(spec, options, progress, scene);
}

}  // namespace powdem::io
