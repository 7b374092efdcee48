#pragma once
// The engine's own synchronisation inside its one parallel region per step, and the
// choice of the thread count.
//
// SpinBarrier: the wait policy is set here, by the program, not by OMP_WAIT_POLICY or
// GOMP_SPINCOUNT (libgomp reads those once, before main): a thread that arrives early
// spins for a few microseconds (the usual wait on an idle machine), then sleeps in the
// kernel (futex, through std::atomic::wait) so that a thread of ours that was descheduled
// can run on the core it frees.
//
// ThreadTuner: results are bitwise identical for every thread count (forces.cpp), so the
// engine may run a step with fewer threads than allowed when that is measured to be
// faster, e.g. on a host where another process keeps a core busy. It times steps and,
// now and then, probes the other candidate counts for a few steps.
#include <algorithm>
#include <atomic>
#include <thread>
#include <vector>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace powdem::dem {

class SpinBarrier {
 public:
  explicit SpinBarrier(int threads) : threads_(threads) {}
  void wait() {
    const int gen = generation_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) == threads_ - 1) {
      arrived_.store(0, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_acq_rel);
      generation_.notify_all();
      return;
    }
    for (int s = 0; s < kSpins; ++s) {
      if (generation_.load(std::memory_order_acquire) != gen) return;
#if defined(__SSE2__)
      _mm_pause();
#endif
    }
    while (generation_.load(std::memory_order_acquire) == gen) generation_.wait(gen, std::memory_order_acquire);
  }

 private:
  static constexpr int kSpins = 4000;  // ~10-50 us of pause instructions
  const int threads_;
  std::atomic<int> arrived_{0};
  std::atomic<int> generation_{0};
};

class ThreadTuner {
 public:
  bool adaptive = true;

  // Threads for the next step, at most max_threads.
  int choose(int max_threads) {
    if (!adaptive || max_threads <= 1) return current_ = std::max(1, max_threads);
    if (max_threads != max_) {  // (re)start
      max_ = max_threads;
      candidates_.clear();
      for (int t = max_threads; t >= 1; t /= 2) candidates_.push_back(t);
      if (candidates_.back() != 1) candidates_.push_back(1);
      current_ = max_threads;
      recent_.clear();
      next_probe_ = steps_ + kFirstProbe;
      period_ = kPeriod;
      probe_index_ = -1;
    }
    if (probe_index_ < 0 && steps_ >= next_probe_ && recent_.size() >= kRecent / 2) {
      probe_index_ = 0;
      probe_times_.assign(candidates_.size(), {});
    }
    if (probe_index_ >= 0) {
      while (probe_index_ < int(candidates_.size()) && candidates_[std::size_t(probe_index_)] == current_) ++probe_index_;
      if (probe_index_ < int(candidates_.size())) return candidates_[std::size_t(probe_index_)];
      finish_probe();
    }
    return current_;
  }

  // The step just run with `threads` took `seconds` (rebuild steps are not comparable).
  void record(int threads, double seconds, bool rebuilt) {
    ++steps_;
    if (!adaptive || max_ <= 1 || rebuilt) return;
    if (probe_index_ >= 0 && probe_index_ < int(candidates_.size()) && threads == candidates_[std::size_t(probe_index_)]) {
      auto& v = probe_times_[std::size_t(probe_index_)];
      v.push_back(seconds);
      if (int(v.size()) >= kProbeSteps) ++probe_index_;
      return;
    }
    if (threads != current_) return;
    if (recent_.size() == kRecent) recent_.erase(recent_.begin());
    recent_.push_back(seconds);
  }

  int current() const { return current_; }

 private:
  static constexpr std::size_t kRecent = 32;
  static constexpr int kProbeSteps = 6;      // the first two are warm-up
  static constexpr long long kFirstProbe = 32, kPeriod = 512, kMaxPeriod = 8192;

  static double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    return v[v.size() / 2];
  }
  void finish_probe() {
    double best = median(recent_);
    int best_t = current_;
    for (std::size_t c = 0; c < candidates_.size(); ++c) {
      auto& v = probe_times_[c];
      if (int(v.size()) < kProbeSteps) continue;
      const double m = median(std::vector<double>(v.begin() + 2, v.end()));
      if (m < 0.95 * best) { best = m; best_t = candidates_[c]; }
    }
    if (best_t != current_) {
      current_ = best_t;
      recent_.clear();
      period_ = kPeriod;
    } else {
      period_ = std::min(kMaxPeriod, 2 * period_);
    }
    next_probe_ = steps_ + period_;
    probe_index_ = -1;
  }

  int max_ = 0, current_ = 1;
  long long steps_ = 0, next_probe_ = 0, period_ = kPeriod;
  int probe_index_ = -1;
  std::vector<int> candidates_;
  std::vector<double> recent_;
  std::vector<std::vector<double>> probe_times_;
};

}  // namespace powdem::dem
