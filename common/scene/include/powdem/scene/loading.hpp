#pragma once
// The loading controller of a strain-driven scene (crushing between platens; closed-die
// compaction by a punch): the axial strain rate, constant or energy-adaptive, and the strain
// reached. The scene turns the closing speed into the velocities of its moving walls (the
// crushing scene splits it equally between its two platens). docs/CRUSHING.md, "The scene".
#include "powdem/dem/bytes.hpp"
#include "powdem/dem/system.hpp"

namespace powdem::scene {

// The time a particle of diameter d and (mass-scaled) density rho needs to rearrange under
// a stress sigma, d sqrt(rho / sigma); the inertial number of a strain rate is
// rate x inertial_time (docs/CRUSHING.md, "Quasi-static proof").
double inertial_time(double d, double rho, double sigma);

// The base axial strain rate: loading_rate / t_c (loading_rate per contact time), or, when
// inertial_number > 0 and a strength scale sigma_ref > 0 is known before loading,
// inertial_number / inertial_time(d, rho, sigma_ref): every size is then loaded equally far
// from inertia.
struct RateChoice {
  double loading_rate = 0.0;     // strain rate x t_c
  double inertial_number = 0.0;  // > 0: target inertial number
  double contact_time = 0.0;     // t_c, s
  double diameter = 0.0;         // d, m
  double density = 0.0;          // rho, mass-scaled, kg/m^3
  double sigma_ref = 0.0;        // Pa (e.g. the Rumpf estimate); 0: none known
};
double base_strain_rate(const RateChoice& c);

// Axial loading at the base strain rate, optionally boosted (up to adaptive_boost) while the
// kinetic/elastic energy ratio stays below energy_ratio_target: x1.05 per check below half
// the target, /1.5 above it, never below the base rate.
class LoadingController {
 public:
  // H0: the initial height along the loading axis; dt: the time step.
  LoadingController(double base_rate, double adaptive_boost, double energy_ratio_target, double H0, double dt);
  LoadingController() = default;  // to be restored from a checkpoint

  // The speed at which the two ends approach each other during the next step, m/s.
  double closing_speed() const { return base_rate_ * boost_ * H0_; }
  // After a step taken at `speed` (the value closing_speed() returned before it).
  void advance(double speed) {
    approach_ += speed * dt_;
    strain_ = approach_ / H0_;
  }
  // Adaptive loading asked for (adaptive_boost > 1): the scene then calls adapt() at its
  // energy checks with the current energies.
  bool adaptive() const { return max_boost_ > 1.0; }
  void adapt(const dem::Energies& e);

  double strain() const { return strain_; }
  double base_rate() const { return base_rate_; }
  double boost() const { return boost_; }
  double height() const { return H0_; }

  // Checkpoints: every member, bit for bit.
  void save(dem::ByteWriter& w) const;
  void restore(dem::ByteReader& r);

 private:
  double base_rate_ = 0.0, max_boost_ = 1.0, target_ = 0.0, H0_ = 1.0, dt_ = 0.0;
  double boost_ = 1.0;
  double approach_ = 0.0, strain_ = 0.0;
};

// crush.numerics.stop_at_strength: the strength is certain once the stress has fallen below
// 3/4 of the maximum so far, at least 0.02 strain after it. A small first drop (plastic
// aggregates) does not stop the run. The same rule says when a guard may end a run with
// its result (docs/CRUSHING.md, "Numerical guards after the strength").
class StrengthWatch {
 public:
  // Each recorded curve point, in order; returns true while the strength is certain at it.
  bool certain_after(double strain, double stress);
  // Whether it has been certain at some recorded point.
  bool certain() const { return certain_; }

  void save(dem::ByteWriter& w) const {
    w.put(run_max_);
    w.put(strain_at_run_max_);
    w.put<std::uint8_t>(certain_);
  }
  void restore(dem::ByteReader& r) {
    r.get(run_max_);
    r.get(strain_at_run_max_);
    certain_ = r.get<std::uint8_t>() != 0;
  }

 private:
  double run_max_ = 0.0, strain_at_run_max_ = 0.0;
  bool certain_ = false;
};

}  // namespace powdem::scene
