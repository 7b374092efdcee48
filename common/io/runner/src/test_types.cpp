// The test type table: the one place run_replica looks up a runner by the spec's "test".
#include "powdem/io/test_types.hpp"

#include <algorithm>

namespace powdem::io {

// One runner per test type, each in its own file (crush_runner.cpp, ...).
ReplicaOutput run_crush(const nlohmann::json& spec, const ReplicaOptions& options, const ProgressFn& progress);
nlohmann::json crush_default_spec();

namespace {
constexpr TestType kTestTypes[] = {
    {"crush", run_crush, crush_default_spec},
};
}  // namespace

std::span<const TestType> test_types() { return kTestTypes; }

const TestType* find_test_type(std::string_view name) {
  const auto it = std::find_if(std::begin(kTestTypes), std::end(kTestTypes), [&](const TestType& t) { return t.name == name; });
  return it == std::end(kTestTypes) ? nullptr : &*it;
}

}  // namespace powdem::io
