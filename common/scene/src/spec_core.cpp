#include "powdem/scene/spec_core.hpp"

#include <stdexcept>

namespace powdem::scene {

// Values from the speed-against-error study (docs/NUMERICS.md, `powdem-numerics-study`).
void apply_preset(Numerics& n, const std::string& name) {
  Numerics d;  // "default": the struct's own defaults
  if (name == "default" || name == "fast") {
    // fast halves the steps through the loading rate only (CrushNumerics); dt_safety 0.4
    // is not safe: 10 nm agglomerates trip the overlap guard.
  } else if (name == "reference") {
    d.dt_safety = 0.25 * Numerics{}.dt_safety;
  } else {
    throw std::invalid_argument("unknown numerics preset '" + name + "' (default, fast, reference)");
  }
  d.preset = name;
  n = d;
}

}  // namespace powdem::scene
