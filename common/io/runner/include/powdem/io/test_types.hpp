#pragma once
// The test types the runner knows: one entry per type, in one table (src/test_types.cpp).
// A test type is a scene (common/scene), a block in the job and result schemas, a view in
// the coordinator's database and an entry here; docs/TEST_TYPES.md is the recipe.
#include <cstdint>
#include <functional>
#include <span>
#include <string_view>
#include <vector>
#include <nlohmann/json.hpp>
#include "powdem/io/replica.hpp"

namespace powdem::io {

// What run_replica hands a test type's runner for checkpoints: when one is due (null: never),
// where the scene's bytes go (run_replica wraps them into the checkpoint envelope with the
// spec's hash), and the scene's bytes to resume from (empty: from the beginning).
struct SceneCheckpoints {
  std::function<bool()> due;
  std::function<void(std::vector<std::uint8_t> scene_bytes, long long step, double strain, double strain_max)> write;
  std::span<const std::uint8_t> resume;
};

struct TestType {
  std::string_view name;  // the spec's "test", and the name of the result's block
  // Runs one replica of a spec whose "test" is `name` (validated already): parses it, runs
  // the scene, returns the result (the common core, replica_core.hpp, plus the test's block)
  // and the curve; writes them to options.out_dir if set. Throws SpecError or RunError.
  // `checkpoints`: see SceneCheckpoints (a resume skips what the scene's bytes hold).
  ReplicaOutput (*run)(const nlohmann::json& spec, const ReplicaOptions& options, const ProgressFn& progress,
                       const SceneCheckpoints& checkpoints);
  // The spec JSON of a default-constructed C++ spec (e.g. crush_spec_to_json(CrushSpec{})):
  // what SpecDefaults compares with the schema's defaults, field by field.
  nlohmann::json (*default_spec)();
  // The spec as the runner reads it: every schema default and the numerics preset filled
  // (e.g. crush_spec_to_json(parse_crush_spec(spec))); SpecError for a bad spec. What the
  // example tests round-trip, for every test type alike.
  nlohmann::json (*full_spec)(const nlohmann::json& spec);
};

std::span<const TestType> test_types();
// nullptr when no runner has that name.
const TestType* find_test_type(std::string_view name);

}  // namespace powdem::io
