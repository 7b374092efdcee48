#include "powdem/scene/curve_recorder.hpp"

namespace powdem::scene {

double mean_coordination(const dem::System& sys) {
  const auto z = sys.coordination();
  double s = 0.0;
  for (int v : z) s += v;
  return z.empty() ? 0.0 : s / double(z.size());
}

CurveState read_curve_state(const dem::System& sys, std::size_t& breaks_seen) {
  CurveState c;
  const auto& log = sys.break_log();
  for (; breaks_seen < log.size(); ++breaks_seen)
    (log[breaks_seen].mode == dem::BreakMode::Tensile ? c.breaks_tensile : c.breaks_shear)++;
  c.coordination = mean_coordination(sys);
  const auto e = sys.energies();
  c.energy_ratio = e.elastic > 0.0 ? e.kinetic / e.elastic : 0.0;
  c.step = sys.step_count();
  return c;
}

}  // namespace powdem::scene
