#include "powdem/scene/loading.hpp"

#include <algorithm>
#include <cmath>

namespace powdem::scene {

double inertial_time(double d, double rho, double sigma) { return d * std::sqrt(rho / sigma); }

double base_strain_rate(const RateChoice& c) {
  if (c.inertial_number > 0.0 && c.sigma_ref > 0.0)
    return c.inertial_number / inertial_time(c.diameter, c.density, c.sigma_ref);
  return c.loading_rate / c.contact_time;
}

LoadingController::LoadingController(double base_rate, double adaptive_boost, double energy_ratio_target, double H0,
                                     double dt)
    : base_rate_(base_rate), max_boost_(adaptive_boost), target_(energy_ratio_target), H0_(H0), dt_(dt) {}

void LoadingController::adapt(const dem::Energies& e) {
  if (!adaptive()) return;
  const double ratio = e.elastic > 0.0 ? e.kinetic / e.elastic : 0.0;
  if (ratio < 0.5 * target_) boost_ = std::min(max_boost_, boost_ * 1.05);
  else if (ratio > target_) boost_ = std::max(1.0, boost_ / 1.5);
}

void LoadingController::save(dem::ByteWriter& w) const {
  for (double v : {base_rate_, max_boost_, target_, H0_, dt_, boost_, approach_, strain_}) w.put(v);
}
void LoadingController::restore(dem::ByteReader& r) {
  for (double* v : {&base_rate_, &max_boost_, &target_, &H0_, &dt_, &boost_, &approach_, &strain_}) r.get(*v);
}

bool StrengthWatch::certain_after(double strain, double stress) {
  if (stress > run_max_) {
    run_max_ = stress;
    strain_at_run_max_ = strain;
  }
  const bool now = run_max_ > 0.0 && stress < 0.75 * run_max_ && strain > strain_at_run_max_ + 0.02;
  certain_ = certain_ || now;
  return now;
}

}  // namespace powdem::scene
