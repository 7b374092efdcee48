#pragma once
// The arithmetic of the threads' cut (forces.cpp, System::Impl::partition_threads), apart
// from the engine so that tests can feed it synthetic work and busy times: each thread's
// measured speed, the share of the work each thread gets from those speeds, and the cut of
// the particles' work into contiguous ranges by those shares. Speed only: any cut gives
// bitwise the same results.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace powdem::dem {

// One thread's busy time in the ordinary steps of a partition (its waits left out), on a
// line of its own: each thread adds to its own.
struct alignas(64) ThreadBusy {
  double seconds = 0.0;
  long long passes = 0;
};

// A thread's speed from the partition now ending: its range's estimated work per busy
// second (work_of[t] per pass x passes / seconds), averaged with the earlier partitions'
// figure in speed[t] (0: none yet). A thread with fewer than min_passes measured passes
// keeps its figure.
inline void update_speeds(std::vector<double>& speed, const std::vector<ThreadBusy>& busy,
                          const std::vector<double>& work_of, long long min_passes) {
  const std::size_t n = std::min({speed.size(), busy.size(), work_of.size()});
  for (std::size_t t = 0; t < n; ++t) {
    const ThreadBusy& b = busy[t];
    if (b.passes < min_passes || !(b.seconds > 0.0)) continue;
    const double s = work_of[t] * double(b.passes) / b.seconds;
    double& v = speed[t];
    v = v > 0.0 ? 0.5 * (v + s) : s;
  }
}

// The share of the work for each thread: equal unless every thread's speed is measured and
// the fastest exceeds the slowest by more than `band` (a fraction), then in proportion to
// the speeds. (The measurement's scatter between equal cores is a few per cent; within the
// band the cut stays where the cost model alone puts it. The engine's band: forces.cpp.)
inline std::vector<double> work_shares(const std::vector<double>& speed, double band) {
  std::vector<double> share(speed.size(), speed.empty() ? 0.0 : 1.0 / double(speed.size()));
  if (speed.empty()) return share;
  const auto [lo, hi] = std::minmax_element(speed.begin(), speed.end());
  if (*lo > 0.0 && *hi > (1.0 + band) * *lo) {
    double sum = 0.0;
    for (const double v : speed) sum += v;
    for (std::size_t t = 0; t < speed.size(); ++t) share[t] = speed[t] / sum;
  }
  return share;
}

// Cuts the particles [0, N) into share.size() contiguous ranges: particle_begin[t] (t = 1 ..
// threads - 1) is where the running work first reaches the shares of the ranges before t
// times `total` (a particle goes to the range holding more than half of it).
// particle_begin[0] and particle_begin[threads] are left as they are (0 and N).
inline void cut_by_work(const std::vector<double>& work, double total, const std::vector<double>& share,
                        std::vector<std::uint32_t>& particle_begin) {
  const std::size_t N = work.size();
  double acc = 0.0, before = 0.0;  // the work before q; the shares of the ranges before t
  std::size_t q = 0;
  for (std::size_t t = 1; t < share.size(); ++t) {
    before += share[t - 1];
    const double target = total * before;
    while (q < N && acc + 0.5 * work[q] < target) acc += work[q++];
    particle_begin[t] = std::uint32_t(q);
  }
}

}  // namespace powdem::dem
