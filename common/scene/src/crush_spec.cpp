#include "powdem/scene/crush_spec.hpp"

#include <stdexcept>

namespace powdem::scene {

// Values from the speed-against-error study (docs/NUMERICS.md, `powdem-numerics-study`).
void apply_preset(Numerics& n, const std::string& name) {
  Numerics d;  // "default": the struct's own defaults
  if (name == "default") {
  } else if (name == "fast") {
    d.loading_rate = 1e-4;
    d.dt_safety = 0.3;
    d.adaptive_boost = 1.0;
  } else if (name == "reference") {
    d.loading_rate = 0.25 * Numerics{}.loading_rate;
    d.dt_safety = 0.25 * Numerics{}.dt_safety;
    d.adaptive_boost = 1.0;
  } else {
    throw std::invalid_argument("unknown numerics preset '" + name + "' (default, fast, reference)");
  }
  d.preset = name;
  n = d;
}

}  // namespace powdem::scene
