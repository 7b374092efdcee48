#pragma once
// The test types the runner knows: one entry per type, in one table (src/test_types.cpp).
// A test type is a scene (common/scene), a block in the job and result schemas, a view in
// the coordinator's database and an entry here; docs/TEST_TYPES.md is the recipe.
#include <span>
#include <string_view>
#include <nlohmann/json.hpp>
#include "powdem/io/replica.hpp"

namespace powdem::io {

struct TestType {
  std::string_view name;  // the spec's "test", and the name of the result's block
  // Runs one replica of a spec whose "test" is `name` (validated already): parses it, runs
  // the scene, returns the result (the common core, replica_core.hpp, plus the test's block)
  // and the curve; writes them to options.out_dir if set. Throws SpecError or RunError.
  ReplicaOutput (*run)(const nlohmann::json& spec, const ReplicaOptions& options, const ProgressFn& progress);
  // The spec JSON of a default-constructed C++ spec (e.g. crush_spec_to_json(CrushSpec{})):
  // what SpecDefaults compares with the schema's defaults, field by field.
  nlohmann::json (*default_spec)();
};

std::span<const TestType> test_types();
// nullptr when no runner has that name.
const TestType* find_test_type(std::string_view name);

}  // namespace powdem::io
