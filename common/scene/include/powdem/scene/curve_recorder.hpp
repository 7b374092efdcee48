#pragma once
// The curve recorder of a loading scene. Every step the scene hands it the values of its own
// load channels (the crushing scene: the axial forces on its two platens; a closed-die
// compaction: its stresses); each curve point carries their means over the steps since the
// previous point, as a load cell of finite bandwidth does (instantaneous values carry the
// contact vibrations, docs/CRUSHING.md "Stress and strain"), together with the columns every
// scene's curve shares (CurveState). The scene turns the means into its own columns.
#include <algorithm>
#include <array>
#include <cstddef>
#include "powdem/dem/system.hpp"

namespace powdem::scene {

// The columns every loading curve shares.
struct CurveState {
  double strain = 0.0;          // the scene's loading strain at the point
  int breaks_tensile = 0;       // bridge breaks since the previous point, by mode (Eq. 7)
  int breaks_shear = 0;
  double coordination = 0.0;    // mean contacts (touching or bonded) per particle
  double energy_ratio = 0.0;    // kinetic / elastic energy at the point
  double max_overlap = 0.0;     // largest overlap / smaller radius over the interval
  long long step = 0;
};

// Mean contacts (touching or bonded) per particle.
double mean_coordination(const dem::System& sys);

// Reads the shared columns at a point: the breaks logged since `breaks_seen` (advanced past
// them), coordination, energy ratio and step; strain and max_overlap are the caller's.
CurveState read_curve_state(const dem::System& sys, std::size_t& breaks_seen);

// K load channels, averaged over each interval between curve points.
template <std::size_t K>
class CurveRecorder {
 public:
  using Channels = std::array<double, K>;
  struct Point {
    Channels mean{};   // channel means over the interval's steps
    CurveState state;
  };

  // Once per step, after the step: the channels' values and the step's largest overlap.
  void sample(const dem::System& sys, const Channels& values) {
    for (std::size_t k = 0; k < K; ++k) sums_[k] += values[k];
    interval_overlap_ = std::max(interval_overlap_, sys.max_overlap_ratio());
    ++steps_;
  }

  // Closes the interval at `strain`: the means over its steps (none: the sums themselves,
  // zero) and the shared columns; the next interval starts empty.
  Point close(const dem::System& sys, double strain) {
    Point p;
    const double n = double(std::max(1LL, steps_));
    for (std::size_t k = 0; k < K; ++k) p.mean[k] = sums_[k] / n;
    p.state = read_curve_state(sys, breaks_seen_);
    p.state.strain = strain;
    p.state.max_overlap = interval_overlap_;
    run_overlap_ = std::max(run_overlap_, interval_overlap_);
    sums_.fill(0.0);
    interval_overlap_ = 0.0;
    steps_ = 0;
    return p;
  }

  // Largest overlap / smaller radius over the closed intervals.
  double max_overlap() const { return run_overlap_; }

 private:
  Channels sums_{};
  double interval_overlap_ = 0.0, run_overlap_ = 0.0;
  long long steps_ = 0;
  std::size_t breaks_seen_ = 0;
};

}  // namespace powdem::scene
