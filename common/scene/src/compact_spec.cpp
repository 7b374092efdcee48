#include "powdem/scene/compact_spec.hpp"

#include <stdexcept>
#include "powdem/scene/random.hpp"

namespace powdem::scene {

void apply_compact_preset(CompactNumerics& n, const std::string& name) {
  CompactNumerics d;  // "default": the struct's own defaults
  if (name == "default") {
  } else if (name == "fast") {
    d.inertial_number = 2.0 * CompactNumerics{}.inertial_number;
    d.pack_rate = 2.0 * CompactNumerics{}.pack_rate;
  } else if (name == "reference") {
    d.inertial_number = 0.25 * CompactNumerics{}.inertial_number;
    d.pack_rate = 0.5 * CompactNumerics{}.pack_rate;
  } else {
    throw std::invalid_argument("unknown numerics preset '" + name + "' (default, fast, reference)");
  }
  n = d;
}

std::uint64_t sample_seed(std::uint64_t replica_seed, int k) {
  return splitmix64(replica_seed ^ splitmix64(0x636f6d70ull + std::uint64_t(k)));
}

}  // namespace powdem::scene
