#pragma once
// Shared pieces of the regression tier: the one 4000-particle packing every test cuts its
// samples from (cached under the build tree, the same entry run_replica uses through
// $POWDEM_CACHE), the base crushing spec, and a one-line summary for the logs.
#include <string>
#include <nlohmann/json.hpp>
#include "powdem/scene/crush.hpp"
#include "powdem/scene/packing.hpp"

namespace powdem::regression {

inline constexpr int kPackingParticles = 4000;
inline constexpr std::uint64_t kSeed = 3;  // the replica seed of the measured numbers

// The test packing spec: the defaults of PackingSpec (seed 1, friction 0.003) at 4000.
scene::PackingSpec packing_spec();
// Loaded from (or made into) the test cache, once per process.
const scene::Packing& packing();
std::string cache_dir();

// 500 particles, seed kSeed, MODEL.md defaults, from the test packing.
scene::CrushSpec crush_spec(scene::BondState state, double diameter, double strain_max = 0.2);

// The compaction job spec of the regression tier: `samples` agglomerates of `particles`
// (100 nm, seed kSeed) cut from the test packing, 50 curve points, inertial number 4e-3, to
// `final_density`. Points $POWDEM_CACHE at the test cache, where run_replica reads the packing.
nlohmann::json compact_spec_json(int samples, int particles, double final_density);

// Mean stress of the last `fraction` of the curve.
double end_stress(const scene::CrushResult& r, double fraction = 0.05);
// "name: strength ... at ..., max ..., behaviour ..., ..." (printed by the tests: the
// measured numbers of docs/CRUSHING.md come from these lines).
std::string summary(const std::string& name, const scene::CrushResult& r);
// One replica of `spec` cut from the test packing, its summary line printed under `name`.
scene::CrushResult run(const std::string& name, const scene::CrushSpec& spec);

}  // namespace powdem::regression
