#pragma once
// What a force pass (forces.cpp) gathers per thread and merges serially afterwards, and the
// storage of it kept from pass to pass.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>
#include "threads.hpp"
#include "powdem/dem/contact_laws.hpp"

namespace powdem::dem {

struct Worst {
  double ratio = 0.0;
  std::size_t pair = std::numeric_limits<std::size_t>::max();
  void offer(double ov, std::size_t k) {  // the largest ratio; ties: the lowest pair
    if (ov > ratio || (ov == ratio && k < pair)) [[unlikely]] { ratio = ov; pair = k; }
  }
};
struct PendingBreak {
  std::size_t pair;
  BreakMode mode;
};
// Per-thread results of a force pass, merged serially in a fixed order afterwards.
struct alignas(64) ThreadResults {  // (a cache line of its own per thread)
  Worst worst;
  std::vector<PendingBreak> breaks;
  static constexpr std::size_t kMaxPlatens = 8;
  double platen_worst[kMaxPlatens] = {};
  std::vector<std::uint32_t> platen_touching[kMaxPlatens];  // owned particles touching platen s, ascending
  std::size_t first_bad = std::numeric_limits<std::size_t>::max();
  int leaving = 0;
  double v_next_max2 = 0.0;  // largest |v + dt/2 f/m|^2 after the second kick: the next kick's (Impl::drift_bound_d2)

  // As a new one, keeping the lists' storage (PassScratch).
  void reset() {
    worst = Worst{};
    breaks.clear();
    for (double& w : platen_worst) w = 0.0;
    for (auto& l : platen_touching) l.clear();
    first_bad = std::numeric_limits<std::size_t>::max();
    leaving = 0;
    v_next_max2 = 0.0;
  }
};
// A pass's per-thread results, drifts and flags, kept from pass to pass (System::Impl::
// pass_scratch) so that a step allocates nothing: a new set each step, and the platen
// lists grown from empty in every finish, cost two threads ~2 us a step (docs/BENCHMARKS.md,
// issue 12 session 19).
struct PassScratch {
  std::vector<ThreadResults> results;
  std::vector<double> drift_max;
  std::unique_ptr<DoneFlag[]> walked, kicked, drifted;
  int flags = 0;  // the flag arrays' length

  // Storage, not state: a copy of a System (checkpoint.cpp decodes into one) starts empty,
  // and an assignment keeps the target's own.
  PassScratch() = default;
  PassScratch(const PassScratch&) {}
  PassScratch& operator=(const PassScratch&) { return *this; }
  PassScratch(PassScratch&&) noexcept = default;
  PassScratch& operator=(PassScratch&&) noexcept = default;

  void start(int nth) {
    const std::size_t n = std::size_t(nth);
    if (results.size() != n) results.resize(n);
    for (ThreadResults& r : results) r.reset();
    drift_max.assign(n, 0.0);
    if (flags < nth) {
      walked.reset(new DoneFlag[n]);
      kicked.reset(new DoneFlag[n]);
      drifted.reset(new DoneFlag[n]);
      flags = nth;
    }
    for (int t = 0; t < nth; ++t) {
      walked[std::size_t(t)].reset();
      kicked[std::size_t(t)].reset();
      drifted[std::size_t(t)].reset();
    }
  }
};

}  // namespace powdem::dem
