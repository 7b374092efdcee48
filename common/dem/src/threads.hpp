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
// now and then, probes the other candidate counts (policy below).
#include <algorithm>
#include <array>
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

// The policy, in the tuner's own clock (the sum of the step times it is given, so that
// tests can feed it synthetic times):
//  - Probe: run each other candidate count (max, max/2, ..., 1), then the current one again,
//    each for a warm-up followed by kProbeSteps measured steps; keep the count with the
//    lowest median step time if it beats the current one's fresh median by kMargin. The
//    warm-up is one step, and kWarmSteps steps and kWarmSeconds when the count drops: a thread
//    left idle keeps spinning in the OpenMP runtime for a few milliseconds, and until it
//    sleeps and the scheduler moves our remaining thread off a core shared with another
//    process, fewer threads are no faster (the 6-step probe of 410f763 missed that). A
//    candidate whose first kAbortAfter measured steps are all kAbort times slower than the
//    current count's recent median is dropped early (on a busy host, two threads can take
//    20x as long per step as one: a full probe would cost more than it could find).
//  - Schedule: the first probe after kWindow / 2 steps; then after `period` seconds of
//    steps (and at least kMinSteps steps), the period doubling from kBasePeriod up to
//    kMaxPeriod while probes confirm the choice (so a stable choice costs ever less), back
//    to kBasePeriod after a change, and at least kPeriodPerProbe times the last probe's
//    duration (the probes' share of the time stays small for any step cost).
//  - Preemption: running on more than one thread, a median of the last kShort steps above
//    kPreempt times the reference (the median measured when the count was chosen) means
//    another process took a core: probe at once instead of waiting for the period.
// Rebuild steps are not measured (their cost is not the thread count's), but they count in
// the clock. Speed only: results are bitwise identical for every thread count.
class ThreadTuner {
 public:
  bool adaptive = true;

  static constexpr std::size_t kWindow = 32;      // recent steps of the current count kept
  static constexpr std::size_t kShort = 8;        // steps of the preemption check
  static constexpr std::size_t kProbeSteps = 12;  // measured steps per probed count
  static constexpr int kWarmSteps = 2;
  static constexpr double kWarmSeconds = 0.02;
  static constexpr double kMargin = 0.05;
  static constexpr double kPreempt = 1.5;
  static constexpr std::size_t kAbortAfter = 3;
  static constexpr double kAbort = 1.5;
  static constexpr double kBasePeriod = 0.5, kMaxPeriod = 32.0, kPeriodPerProbe = 20.0;
  static constexpr long long kMinSteps = 256;

  // Threads for the next step, at most max_threads.
  int choose(int max_threads) {
    if (!adaptive || max_threads <= 1) return current_ = std::max(1, max_threads);
    if (max_threads != max_) restart(max_threads);
    if (!probing_ && probe_due()) start_probe();
    return probing_ ? plan_[pos_] : current_;
  }

  // The step just run with `threads` took `seconds` (rebuild steps are not comparable).
  void record(int threads, double seconds, bool rebuilt) {
    ++steps_;
    clock_ += seconds;
    if (!adaptive || max_ <= 1) return;
    if (probing_) {
      if (threads != plan_[pos_]) return;
      ++phase_steps_;
      phase_seconds_ += seconds;
      const bool warm = slow_warm_ ? phase_steps_ > kWarmSteps && phase_seconds_ - seconds >= kWarmSeconds
                                   : phase_steps_ > 1;
      if (!warm) return;
      ++measured_steps_;
      auto& v = times_[pos_];
      if (!rebuilt) v.push_back(seconds);
      // A candidate whose first kAbortAfter steps are all far slower than the current
      // count cannot win: stop probing it (on a busy host two threads can be 20x slower).
      const bool hopeless = pos_ + 1 < plan_.size() && v.size() == kAbortAfter && base_ > 0.0 &&
                            *std::min_element(v.begin(), v.end()) > kAbort * base_;
      // (a cap, should most steps rebuild: move on with what was measured)
      if (v.size() >= kProbeSteps || hopeless || measured_steps_ >= 8 * long(kProbeSteps)) next_phase(threads);
      return;
    }
    if (threads != current_) return;
    ++steady_steps_;
    if (rebuilt) return;
    if (recent_.size() == kWindow) recent_.erase(recent_.begin());
    recent_.push_back(seconds);
  }

  int current() const { return current_; }
  long long probes() const { return probes_; }
  double period() const { return period_; }
  bool probing() const { return probing_; }

 private:
  static double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
    return v[v.size() / 2];
  }
  void restart(int max_threads) {
    max_ = max_threads;
    candidates_.clear();
    for (int t = max_threads; t >= 1; t /= 2) candidates_.push_back(t);
    if (candidates_.back() != 1) candidates_.push_back(1);
    current_ = max_threads;
    recent_.clear();
    probing_ = false;
    period_ = 0.0;  // first probe: after kWindow / 2 steps
    reference_ = 0.0;
    steady_steps_ = 0;
    last_end_ = clock_;
  }
  bool preempted() const {
    if (current_ <= 1 || reference_ <= 0.0 || recent_.size() < kShort) return false;
    std::array<double, kShort> last{};
    std::copy(recent_.end() - long(kShort), recent_.end(), last.begin());
    std::nth_element(last.begin(), last.begin() + kShort / 2, last.end());
    return last[kShort / 2] > kPreempt * reference_;
  }
  bool probe_due() const {
    if (period_ == 0.0) return recent_.size() >= kWindow / 2;
    if (preempted()) return true;
    return steady_steps_ >= kMinSteps && clock_ - last_end_ >= period_ && recent_.size() >= kShort;
  }
  void start_probe() {
    plan_.clear();
    for (int t : candidates_)
      if (t != current_) plan_.push_back(t);
    plan_.push_back(current_);
    times_.assign(plan_.size(), {});
    pos_ = 0;
    probing_ = true;
    start_ = clock_;
    base_ = median(recent_);
    begin_phase(current_);
  }
  void begin_phase(int previous_threads) {
    phase_steps_ = measured_steps_ = 0;
    phase_seconds_ = 0.0;
    slow_warm_ = plan_[pos_] < previous_threads;
  }
  void next_phase(int threads) {
    if (++pos_ < plan_.size()) return begin_phase(threads);
    probing_ = false;
    ++probes_;
    const double now = median(times_.back().empty() ? recent_ : times_.back());
    std::size_t best = plan_.size() - 1;
    double best_m = now;
    for (std::size_t c = 0; c + 1 < plan_.size(); ++c) {
      if (times_[c].size() < kProbeSteps / 2) continue;  // (aborted)
      const double m = median(times_[c]);
      if (m < (1.0 - kMargin) * now && m < best_m) { best = c; best_m = m; }
    }
    const bool changed = plan_[best] != current_;
    current_ = plan_[best];
    period_ = changed || period_ == 0.0 ? kBasePeriod : std::min(kMaxPeriod, 2.0 * period_);
    period_ = std::max(period_, kPeriodPerProbe * (clock_ - start_));
    reference_ = best_m;
    recent_.clear();
    steady_steps_ = 0;
    last_end_ = clock_;
  }

  int max_ = 0, current_ = 1;
  long long steps_ = 0, probes_ = 0, steady_steps_ = 0;
  double clock_ = 0.0, last_end_ = 0.0, period_ = 0.0, reference_ = 0.0, start_ = 0.0, base_ = 0.0;
  std::vector<int> candidates_;
  std::vector<double> recent_;
  // a probe: the counts to measure in order (the current one last) and their step times
  bool probing_ = false, slow_warm_ = false;
  std::vector<int> plan_;
  std::vector<std::vector<double>> times_;
  std::size_t pos_ = 0;
  long long phase_steps_ = 0, measured_steps_ = 0;
  double phase_seconds_ = 0.0;
};

}  // namespace powdem::dem
