#include "powdem/scene/crush_spec.hpp"

#include <stdexcept>

namespace powdem::scene {

// Values from the speed-against-error study (docs/NUMERICS.md, `powdem-numerics-study`).
void apply_crush_preset(CrushNumerics& n, const std::string& name) {
  CrushNumerics d;  // "default": the struct's own defaults
  if (name == "default") {
  } else if (name == "fast") {
    // Half the default's steps. The former fast preset (1e-4, 0.3) gave strengths 7-17 %
    // low on every 100 nm replica measured; this one is within the chaotic replica floor
    // there.
    d.loading_rate = 4e-5;
    d.adaptive_boost = 1.0;
  } else if (name == "reference") {
    d.loading_rate = 0.25 * CrushNumerics{}.loading_rate;
    d.adaptive_boost = 1.0;
  } else {
    throw std::invalid_argument("unknown numerics preset '" + name + "' (default, fast, reference)");
  }
  n = d;
}

}  // namespace powdem::scene
