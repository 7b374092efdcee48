#pragma once
// The engine's own synchronisation inside its parallel region (one per step(), or one for
// all the steps of a run_while), and the choice of the thread count.
//
// SpinBarrier: the wait policy is set here, by the program, not by OMP_WAIT_POLICY or
// GOMP_SPINCOUNT (libgomp reads those once, before main): a thread that arrives early
// spins for ~0.1 ms (kSpins; the usual wait on an idle machine is a few us), then sleeps in the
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
#include <limits>
#include <thread>
#include <vector>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace powdem::dem {

// The wait policy of both: spin kSpins pause instructions, then sleep in the kernel until
// `a` no longer holds `value`. On this project's VM (AMD EPYC) a pause takes ~29 ns, so the
// spin lasts ~117 us, and a waiter that went to sleep runs again ~30-65 us after the flag is
// set (`powdem-core-latency --waits`, docs/BENCHMARKS.md issue 12 session 16): the waits
// of an ordinary step (a few us) never sleep; those of a neighbour rebuild's serial parts
// (0.1-1.6 ms) do.
inline constexpr int kSpins = 4000;
inline void spin_pause() {
#if defined(__SSE2__)
  _mm_pause();
#endif
}
inline void spin_pauses(int n) {  // (the spin of wait_while_equal on a flag that does not change: its length)
  for (int s = 0; s < n; ++s) spin_pause();
}
inline void wait_while_equal(const std::atomic<int>& a, int value) {
  for (int s = 0; s < kSpins; ++s) {
    if (a.load(std::memory_order_acquire) != value) return;
    spin_pause();
  }
  while (a.load(std::memory_order_acquire) == value) a.wait(value, std::memory_order_acquire);
}

class SpinBarrier {
 public:
  explicit SpinBarrier(int threads) : threads_(threads) {}
  void wait() {
    if (threads_ == 1) return;  // (nothing to wait for)
    const int gen = generation_.load(std::memory_order_acquire);
    if (arrived_.fetch_add(1, std::memory_order_acq_rel) == threads_ - 1) {
      arrived_.store(0, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_acq_rel);
      generation_.notify_all();
      return;
    }
    wait_while_equal(generation_, gen);
  }

 private:
  const int threads_;
  std::atomic<int> arrived_{0};
  std::atomic<int> generation_{0};
};

// A one-shot signal of a pass: set once by its thread, awaited by others with the
// SpinBarrier's wait policy.
class DoneFlag {
 public:
  void set() {
    done_.store(1, std::memory_order_release);
    done_.notify_all();
  }
  void wait() { wait_while_equal(done_, 0); }
  // For the next pass, before its threads start (their start publishes it).
  void reset() { done_.store(0, std::memory_order_relaxed); }

 private:
  alignas(64) std::atomic<int> done_{0};
};

// The policy, in the tuner's own clock (the sum of the step times it is given, so that
// tests can feed it synthetic times). Step times are compared by their mean over windows
// of at least kMeasureSteps steps and kMeasureSeconds: on a host shared with another busy
// process the scheduler slices the cores by milliseconds, and the step times of two
// threads are bimodal (0.45 ms when both run, 30-40 ms when one waits a slice; a median
// of a few steps may pick either), and those of one thread carry a 20 ms spike every few
// steps: what a run pays is the mean over many slices.
//  - Probe: run each other candidate count (max, max/2, ..., 1), each for a warm-up
//    followed by a measuring window; keep the count with the lowest mean if it beats the
//    current one's mean over its latest window by kMargin. The warm-up is one step, and
//    kWarmSteps steps and kWarmSeconds when the count drops: a thread left idle keeps
//    spinning in the OpenMP runtime for a few milliseconds, and until it sleeps and the
//    scheduler moves our remaining thread off a core shared with another process, fewer
//    threads are no faster (the 6-step probe of 410f763 missed that). A candidate that has
//    already taken kAbort times the current count's mean per step, plus kAbortSlack, is
//    dropped, a higher count from its first step on, a lower one after its warm-up (on a
//    busy host two threads can take 40x as long per step as one: a full window would cost
//    more than it could find); so is one whose mean after kMeasureSteps steps and
//    kWarmSeconds is kLose times the current's; and a lower count whose fastest step of
//    its first kEarlySteps, warm-up included, is already kLose times the current count's
//    mean (one thread on an idle machine: ~1.9x two threads' step from its first one,
//    whereas a core taken by another process makes the current count's steps several times
//    slower than any step of a lower count, even in the warm-up). Without that early drop
//    each probe of an idle machine ran one thread for its whole warm-up and window, ~40 ms
//    (on the shared 5000-particle agglomerate, 314 of 2000 steps on one thread, -10 %;
//    docs/BENCHMARKS.md, issue 12 session 15).
//  - Schedule: the first probe after kMeasureSteps steps, or as soon as the steps measured
//    since the start (after its first kWarmSteps) add up to kPreemptSeconds: on a host with
//    a busy core every step of two threads waits for a scheduler tick or two (8 ms against
//    0.6 ms on one thread for 5000 particles, powdem-bench --background-load), and 12 of
//    them cost a 2000-step run 7 %; then after `period` seconds of
//    steps (and at least kMinSteps steps), the period doubling from kBasePeriod up to
//    kMaxPeriod while probes confirm the choice (so a stable choice costs ever less;
//    quadrupling when every candidate was dropped as hopeless), back
//    to kBasePeriod after a change, and at least kPeriodPerProbe times what the last probe
//    cost beyond running the chosen count (the probes' share of the time stays small).
//  - Preemption: running on more than one thread, a mean over the last kPreemptSteps steps
//    and kPreemptSeconds above kPreempt times the reference (the mean measured when the
//    count was chosen) means another process took a core: probe at once instead of
//    waiting for the period.
// Rebuild steps are not measured (their cost is not the thread count's), but they count in
// the clock. Speed only: results are bitwise identical for every thread count.
class ThreadTuner {
 public:
  bool adaptive = true;

  static constexpr std::size_t kKeep = 256;         // recent step times of the current count
  static constexpr std::size_t kMeasureSteps = 12;  // a window: at least this many steps ...
  static constexpr double kMeasureSeconds = 0.05;   // ... and this long
  static constexpr int kWarmSteps = 2;
  static constexpr long long kEarlySteps = 4;
  static constexpr double kWarmSeconds = 0.02;
  static constexpr double kMargin = 0.05;
  static constexpr double kPreempt = 2.0;
  static constexpr std::size_t kPreemptSteps = 4;
  static constexpr double kPreemptSeconds = 0.02;
  static constexpr double kAbort = 2.0, kAbortSlack = 0.01, kLose = 1.25;
  static constexpr double kBasePeriod = 2.0, kMaxPeriod = 32.0, kPeriodPerProbe = 20.0;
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
    clock_ += seconds;
    if (!adaptive || max_ <= 1) return;
    if (probing_) {
      if (threads != plan_[pos_]) return;
      ++phase_steps_;
      phase_seconds_ += seconds;
      phase_min_ = std::min(phase_min_, seconds);
      spent_[pos_] += seconds;
      ++spent_steps_[pos_];
      const bool warm = slow_warm_ ? phase_steps_ > kWarmSteps && phase_seconds_ - seconds >= kWarmSeconds
                                   : phase_steps_ > 1;
      // Hopeless: already slower than kAbort times the current count, plus the slack (for a
      // lower count, judged after its warm-up only).
      const bool hopeless_warm = !slow_warm_ && phase_seconds_ > kAbort * base_ * double(phase_steps_) + kAbortSlack;
      // A lower count losing from its first steps on (the early drop, above).
      if (slow_warm_ && phase_steps_ == kEarlySteps && phase_min_ > kLose * base_) {
        next_phase(threads);
        return;
      }
      if (!warm) {
        if (hopeless_warm) next_phase(threads);
        return;
      }
      ++measured_steps_;
      Window& w = windows_[pos_];
      if (!rebuilt) w.add(seconds);
      // (after kMeasureSteps steps and kWarmSeconds, a mean kLose times the current's cannot
      // come back under it less the margin: an idle machine's one-thread probe stops there)
      const bool losing = w.n >= kMeasureSteps && w.sum >= kWarmSeconds && w.mean() > kLose * base_;
      const bool hopeless = hopeless_warm || losing || (w.n > 0 && w.sum > kAbort * base_ * double(w.n) + kAbortSlack);
      // (a cap, should most steps rebuild: move on with what was measured)
      if (w.full() || hopeless || measured_steps_ >= 8 * (long(w.n) + long(kMeasureSteps))) next_phase(threads);
      return;
    }
    if (threads != current_) return;
    ++steady_steps_;
    // (rebuilds, the first kWarmSteps steps from the start (the threads' creation, cold
    // caches) and the first kWarmSeconds after a probe, while the threads settle)
    if (rebuilt || steady_steps_ <= start_skip_ || clock_ - last_end_ < kWarmSeconds) return;
    if (recent_.size() == kKeep) recent_.erase(recent_.begin());
    recent_.push_back(seconds);
  }

  int current() const { return current_; }
  long long probes() const { return probes_; }
  double period() const { return period_; }
  bool probing() const { return probing_; }

 private:
  struct Window {
    std::size_t n = 0;
    double sum = 0.0;
    void add(double s) { ++n; sum += s; }
    bool full() const { return n >= kMeasureSteps && sum >= kMeasureSeconds; }
    double mean() const { return n ? sum / double(n) : 0.0; }
  };
  // The mean of the latest recent steps, over one window (or all there are).
  Window latest() const {
    Window w;
    for (auto it = recent_.rbegin(); it != recent_.rend() && !w.full(); ++it) w.add(*it);
    return w;
  }
  void restart(int max_threads) {
    max_ = max_threads;
    candidates_.clear();
    for (int t = max_threads; t >= 1; t /= 2) candidates_.push_back(t);
    if (candidates_.back() != 1) candidates_.push_back(1);
    current_ = max_threads;
    recent_.clear();
    probing_ = false;
    period_ = 0.0;  // first probe: after kMeasureSteps steps (or kPreemptSeconds)
    reference_ = 0.0;
    steady_steps_ = 0;
    start_skip_ = kWarmSteps;
    last_end_ = clock_ - kWarmSeconds;
  }
  bool preempted() const {
    if (current_ <= 1 || reference_ <= 0.0) return false;
    Window w;  // the latest kPreemptSteps steps and kPreemptSeconds
    for (auto it = recent_.rbegin(); it != recent_.rend() && !(w.n >= kPreemptSteps && w.sum >= kPreemptSeconds); ++it)
      w.add(*it);
    return w.n >= kPreemptSteps && w.sum >= kPreemptSeconds && w.mean() > kPreempt * reference_;
  }
  bool probe_due() const {
    if (period_ == 0.0) {
      double sum = 0.0;
      for (const double s : recent_) sum += s;
      return recent_.size() >= kMeasureSteps || (recent_.size() >= 2 && sum >= kPreemptSeconds);
    }
    if (preempted()) return true;
    return steady_steps_ >= kMinSteps && clock_ - last_end_ >= period_ && !recent_.empty();
  }
  void start_probe() {
    base_ = latest().mean();  // the current count, over the latest window
    if (!(base_ > 0.0)) return;
    plan_.clear();
    for (int t : candidates_)
      if (t != current_) plan_.push_back(t);
    windows_.assign(plan_.size(), {});
    spent_.assign(plan_.size(), 0.0);
    spent_steps_.assign(plan_.size(), 0);
    pos_ = 0;
    probing_ = true;
    begin_phase(current_);
  }
  void begin_phase(int previous_threads) {
    phase_steps_ = measured_steps_ = 0;
    phase_seconds_ = 0.0;
    phase_min_ = std::numeric_limits<double>::infinity();
    slow_warm_ = plan_[pos_] < previous_threads;
  }
  void next_phase(int threads) {
    if (++pos_ < plan_.size()) return begin_phase(threads);
    probing_ = false;
    ++probes_;
    int best = current_;
    double best_m = base_;
    for (std::size_t c = 0; c < plan_.size(); ++c) {
      if (!windows_[c].full()) continue;  // (dropped)
      const double m = windows_[c].mean();
      if (m < (1.0 - kMargin) * base_ && m < best_m) { best = plan_[c]; best_m = m; }
    }
    const bool changed = best != current_;
    current_ = best;
    // Every candidate dropped as hopeless: back off faster (each such probe costs a step
    // or two at up to 40x the current step time).
    const bool all_dropped = std::none_of(windows_.begin(), windows_.end(), [](const Window& w) { return w.full(); });
    period_ = changed || period_ == 0.0 ? kBasePeriod : std::min(kMaxPeriod, (all_dropped ? 4.0 : 2.0) * period_);
    // What the probe cost beyond running the chosen count all along.
    double excess = 0.0;
    for (std::size_t c = 0; c < plan_.size(); ++c) excess += spent_[c] - double(spent_steps_[c]) * best_m;
    period_ = std::max(period_, kPeriodPerProbe * excess);
    reference_ = best_m;
    recent_.clear();
    steady_steps_ = 0;
    start_skip_ = 0;
    last_end_ = clock_;
  }

  int max_ = 0, current_ = 1;
  long long probes_ = 0, steady_steps_ = 0, start_skip_ = 0;
  double clock_ = 0.0, last_end_ = 0.0, period_ = 0.0, reference_ = 0.0, base_ = 0.0;
  std::vector<int> candidates_;
  std::vector<double> recent_;
  // a probe: the other counts, measured in order, and their windows
  bool probing_ = false, slow_warm_ = false;
  std::vector<int> plan_;
  std::vector<Window> windows_;
  std::vector<double> spent_;            // time and steps of each candidate, warm-up included
  std::vector<long long> spent_steps_;
  std::size_t pos_ = 0;
  long long phase_steps_ = 0, measured_steps_ = 0;
  double phase_seconds_ = 0.0, phase_min_ = 0.0;
};

}  // namespace powdem::dem
