#pragma once
// The curve recorder of a loading scene. Every step the scene hands it the values of its own
// load channels (the crushing scene: the axial forces on its two platens; a closed-die
// compaction: its stresses); each curve point carries their means over the steps since the
// previous point, as a load cell of finite bandwidth does (instantaneous values carry the
// contact vibrations, docs/CRUSHING.md "Stress and strain"), together with the columns every
// scene's curve shares (CurveState). The scene turns the means into its own columns.
#include <algorithm>
#include <cstddef>
#include <span>
#include <string>
#include <vector>
#include "powdem/dem/bytes.hpp"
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

static_assert(sizeof(CurveState) == 48, "CurveState is saved as bytes in checkpoints: no padding");

// A numerical guard that ended a run after its result was established (docs/CRUSHING.md,
// "Numerical guards after the strength"; docs/COMPACTION.md): the run returns the curve so
// far with this record instead of failing.
struct StoppedBy {
  std::string guard;     // dem::guard_name: "pair_overlap", "platen_overlap", ...
  std::string message;   // the engine's message
  long long step = 0;    // the step at which it fired
  double strain = 0.0;   // the scene's loading strain at that step
};

// Mean contacts (touching or bonded) per particle.
double mean_coordination(const dem::System& sys);

// Reads the shared columns at a point: the breaks logged since `breaks_seen` (advanced past
// them), coordination, energy ratio and step; strain and max_overlap are the caller's.
CurveState read_curve_state(const dem::System& sys, std::size_t& breaks_seen);

// A fixed number of load channels (the crushing scene: 2 platen forces; the compaction:
// axial and lateral stress and the axial force below each imbalance plane), averaged over
// each interval between curve points.
class CurveRecorder {
 public:
  struct Point {
    std::vector<double> mean;  // channel means over the interval's samples
    CurveState state;
  };

  explicit CurveRecorder(std::size_t channels) : sums_(channels, 0.0) {}

  // Once per step, after the step: the step's largest overlap.
  void watch(const dem::System& sys) { interval_overlap_ = std::max(interval_overlap_, sys.max_overlap_ratio()); }
  // One sample of the channels (every step, or every k-th step: the means are over the
  // samples taken). `values` has one value per channel.
  void add(std::span<const double> values) {
    for (std::size_t k = 0; k < sums_.size(); ++k) sums_[k] += values[k];
    ++samples_;
  }
  // Both, for a scene that samples its channels every step.
  void sample(const dem::System& sys, std::span<const double> values) {
    watch(sys);
    add(values);
  }
  // Samples taken since the last close().
  long long samples() const { return samples_; }

  // Closes the interval at `strain`: the means over its samples (none: the sums themselves,
  // zero) and the shared columns; the next interval starts empty.
  Point close(const dem::System& sys, double strain) {
    Point p;
    const double n = double(std::max(1LL, samples_));
    p.mean.resize(sums_.size());
    for (std::size_t k = 0; k < sums_.size(); ++k) p.mean[k] = sums_[k] / n;
    p.state = read_curve_state(sys, breaks_seen_);
    p.state.strain = strain;
    p.state.max_overlap = interval_overlap_;
    run_overlap_ = std::max(run_overlap_, interval_overlap_);
    std::fill(sums_.begin(), sums_.end(), 0.0);
    interval_overlap_ = 0.0;
    samples_ = 0;
    return p;
  }

  // Largest overlap / smaller radius over the closed intervals.
  double max_overlap() const { return run_overlap_; }

  // Checkpoints: the open interval's sums and counts, bit for bit.
  void save(dem::ByteWriter& w) const {
    w.put_vector(sums_);
    w.put(interval_overlap_);
    w.put(run_overlap_);
    w.put(samples_);
    w.put<std::uint64_t>(breaks_seen_);
  }
  void restore(dem::ByteReader& r) {
    std::vector<double> sums;
    r.get_vector(sums);
    if (sums.size() != sums_.size()) r.fail("curve recorder with another number of channels");
    sums_ = std::move(sums);
    r.get(interval_overlap_);
    r.get(run_overlap_);
    r.get(samples_);
    breaks_seen_ = std::size_t(r.get<std::uint64_t>());
  }

 private:
  std::vector<double> sums_;
  double interval_overlap_ = 0.0, run_overlap_ = 0.0;
  long long samples_ = 0;
  std::size_t breaks_seen_ = 0;
};

}  // namespace powdem::scene
