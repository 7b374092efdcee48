// run_replica: the spec's "test" picks the runner from the test type table.
#include "powdem/io/replica.hpp"

#include <filesystem>
#include <omp.h>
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
  return type->run(spec, options, progress);
}

}  // namespace powdem::io
