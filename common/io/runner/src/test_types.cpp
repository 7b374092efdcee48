// The test type table: the one place run_replica looks up a runner by the spec's "test".
#include "powdem/io/test_types.hpp"

#include <algorithm>
#include "powdem/io/scene_spec.hpp"

namespace powdem::io {

// One runner per test type, each in its own file (crush_runner.cpp, ...).
ReplicaOutput run_crush(const nlohmann::json& spec, const ReplicaOptions& options, const ProgressFn& progress,
                        const SceneCheckpoints& checkpoints);
nlohmann::json crush_default_spec();
ReplicaOutput run_compact(const nlohmann::json& spec, const ReplicaOptions& options, const ProgressFn& progress,
                          const SceneCheckpoints& checkpoints);
nlohmann::json compact_default_spec();

namespace {
nlohmann::json crush_full_spec(const nlohmann::json& spec) { return crush_spec_to_json(parse_crush_spec(spec)); }
nlohmann::json compact_full_spec(const nlohmann::json& spec) { return compact_spec_to_json(parse_compact_spec(spec)); }

constexpr TestType kTestTypes[] = {
    {"crush", run_crush, crush_default_spec, crush_full_spec},
    {"compact", run_compact, compact_default_spec, compact_full_spec},
};
}  // namespace

std::span<const TestType> test_types() { return kTestTypes; }

const TestType* find_test_type(std::string_view name) {
  const auto it = std::find_if(std::begin(kTestTypes), std::end(kTestTypes), [&](const TestType& t) { return t.name == name; });
  return it == std::end(kTestTypes) ? nullptr : &*it;
}

}  // namespace powdem::io
