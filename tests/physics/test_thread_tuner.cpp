// The adaptive thread count (ThreadTuner, common/dem/src/threads.hpp) fed with synthetic
// step times: no clock is read, so every run below is deterministic. A "machine" gives the
// time of a step from the thread count, the time since that count was taken (a thread
// left idle spins in the OpenMP runtime for a while, and the scheduler takes a while to
// move our remaining thread off a core another process uses) and the time since the start.
#include <gtest/gtest.h>

#include <cstdint>
#include <functional>
#include <map>
#include "threads.hpp"

namespace {

using powdem::dem::ThreadTuner;

struct TunerRun {
  std::map<int, long long> steps;   // per thread count
  double wall = 0.0;                // sum of the step times
  long long probes = 0;
  double switched_to_at = -1.0;     // first time the tuner ran `watch` threads after `watch_after`
};

// cost(threads, seconds since the count changed, seconds since the start, step)
using Cost = std::function<double(int, double, double, long long)>;

// Deterministic noise: +-5 % (a 64-bit LCG, the same sequence for every run).
struct Noise {
  std::uint64_t s = 12345;
  double operator()() {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return 0.95 + 0.1 * double(s >> 11) / double(1ull << 53);
  }
};

TunerRun drive(ThreadTuner& t, int max, long long steps, const Cost& cost, long long rebuild_every = 0,
          double rebuild_seconds = 0.0, int watch = 0, double watch_after = 0.0) {
  TunerRun run;
  int last = -1;
  double since = 0.0;
  for (long long k = 0; k < steps; ++k) {
    const int th = t.choose(max);
    if (th != last) since = 0.0;
    last = th;
    const bool rebuilt = rebuild_every > 0 && k % rebuild_every == rebuild_every - 1;
    const double sec = cost(th, since, run.wall, k) + (rebuilt ? rebuild_seconds : 0.0);
    t.record(th, sec, rebuilt);
    if (watch && th == watch && run.wall >= watch_after && run.switched_to_at < 0.0) run.switched_to_at = run.wall;
    since += sec;
    run.wall += sec;
    ++run.steps[th];
  }
  run.probes = t.probes();
  return run;
}

// Two threads 1.6x faster than one (the idle 2-core machine, 5000 particles).
double idle(int th, Noise& n) { return (th >= 2 ? 0.6e-3 : 0.95e-3) * n(); }
// One core kept busy by another process: two threads wait for it at every barrier; one
// thread is as slow as two for the first 15 ms after the drop (until the idle thread sleeps
// and ours moves to the free core), then runs at full speed.
double loaded(int th, double since, Noise& n) {
  if (th >= 2) return 2.3e-3 * n();
  return (since < 15e-3 ? 2.4e-3 : 1.0e-3) * n();
}

TEST(ThreadTuner, FixedPolicyUsesEveryThread) {
  ThreadTuner t;
  t.adaptive = false;
  Noise n;
  const TunerRun r = drive(t, 2, 5000, [&](int th, double s, double, long long) { return loaded(th, s, n); });
  EXPECT_EQ(r.steps.at(2), 5000);
  EXPECT_EQ(r.probes, 0);
}

TEST(ThreadTuner, IdleMachineKeepsBothThreads) {
  ThreadTuner t;
  Noise n;
  const TunerRun r = drive(t, 2, 20000, [&](int th, double, double, long long) { return idle(th, n); });
  EXPECT_GE(r.steps.at(2), 19500);
  EXPECT_EQ(t.current(), 2);
  // within 1.5 % of two fixed threads (0.6 ms a step) over these 12 s, the first probes
  // (0.5, 1, 2, 4 s apart) included
  EXPECT_LT(r.wall, 1.015 * 20000 * 0.6e-3);
}

// A probe of one thread on an idle machine: its steps are 1.6x two threads' from the first,
// so it is dropped after kEarlySteps of them instead of running its whole warm-up (20 ms)
// and window (another 12 steps and 20 ms): 2000 steps (a short replica, powdem-bench's
// default) lost 10 % to that on the project's VM (docs/BENCHMARKS.md, issue 12 session 15).
TEST(ThreadTuner, AProbeOfOneThreadOnAnIdleMachineStopsAfterAFewSteps) {
  ThreadTuner t;
  Noise n;
  const TunerRun r = drive(t, 2, 2000, [&](int th, double, double, long long) { return idle(th, n); });
  EXPECT_EQ(t.current(), 2);
  EXPECT_EQ(r.probes, 1);  // (the next after kBasePeriod: beyond these 1.2 s)
  EXPECT_LE(r.steps.at(1), ThreadTuner::kEarlySteps);
  // two fixed threads: 2000 steps at 0.6 ms; the probe's 4 steps cost 0.07 %
  EXPECT_LT(r.wall, 1.002 * 2000 * 0.6e-3);
}

TEST(ThreadTuner, BusyCoreFallsBackToOneThreadDespiteTheSlowStart) {
  ThreadTuner t;
  Noise n;
  const TunerRun r = drive(t, 2, 10000, [&](int th, double s, double, long long) { return loaded(th, s, n); });
  EXPECT_EQ(t.current(), 1);
  EXPECT_GE(r.steps.at(1), 9700);
  // one fixed thread: 10000 steps at 1.0 ms; the adaptive run within 3 % of it
  EXPECT_LT(r.wall, 1.03 * 10000 * 1.0e-3);
}

// What powdem-bench --background-load shows on this project's 2-core VM (docs/BENCHMARKS.md,
// issue 12 session 14): with another process busy on one core, every step of two threads
// takes ~8 ms (it waits for a scheduler tick or two), one thread 0.6 ms. The first probe
// comes once the measured steps add up to 20 ms, not after 12 of them (~0.1 s, 7 % of a
// 2000-step run).
TEST(ThreadTuner, ABusyCoreIsLeftWithinAFewStepsOfTheStart) {
  ThreadTuner t;
  Noise n;
  const TunerRun r = drive(
      t, 2, 2000, [&](int th, double s, double, long long) { return th >= 2 ? 8e-3 * n() : (s < 15e-3 ? 2.4e-3 : 0.6e-3) * n(); },
      0, 0.0, 1, 0.0);
  EXPECT_EQ(t.current(), 1);
  ASSERT_GE(r.switched_to_at, 0.0);
  // 2 steps skipped, 3 measured (24 ms): the first one-thread step before 50 ms
  EXPECT_LT(r.switched_to_at, 0.05);
  EXPECT_LE(r.steps.at(2), 6);
  // one fixed thread: 2000 steps at 0.6 ms; the adaptive run within 5 % of it
  EXPECT_LT(r.wall, 1.05 * 2000 * 0.6e-3);
}

TEST(ThreadTuner, LoadArrivingMidRunIsDetectedWithinAFewDozenSteps) {
  ThreadTuner t;
  Noise n;
  const double t_load = 3.0;
  const TunerRun r = drive(
      t, 2, 12000,
      [&](int th, double s, double now, long long) { return now < t_load ? idle(th, n) : loaded(th, s, n); }, 0, 0.0, 1,
      t_load);
  EXPECT_EQ(t.current(), 1);
  ASSERT_GE(r.switched_to_at, t_load);
  // preemption seen after a few slow steps (2.3 ms each), not at the next scheduled probe
  EXPECT_LT(r.switched_to_at - t_load, 0.1);
}

// powdem-bench --background-load --load-after-warmup on the project's VM: two threads 0.17
// ms a step at idle (one 0.32 ms), then a busy core makes every two-thread step ~8 ms (one
// thread: 0.5-2.4 ms steps for its first 15 ms, then 0.32 ms). Before one thread takes
// over, the load costs a handful of those 8 ms steps, wherever in the run it comes
// (docs/BENCHMARKS.md, issue 12 session 15: 8-10 here, as with the tuner before the early
// drop; 4-36 measured on the VM).
TEST(ThreadTuner, ALoadArrivingMidRunCostsAFewSlowSteps) {
  for (const double warm : {0.5e-3, 2.4e-3})
    for (const double t_load : {1.0, 1.37, 2.9}) {
      ThreadTuner t;
      Noise n;
      long long slow = 0;
      drive(t, 2, 20000, [&](int th, double s, double now, long long) {
        if (now < t_load) return (th >= 2 ? 0.17e-3 : 0.32e-3) * n();
        if (th >= 2) { ++slow; return 8e-3 * n(); }
        return (s < 15e-3 ? warm : 0.32e-3) * n();
      });
      EXPECT_EQ(t.current(), 1) << t_load;
      EXPECT_LE(slow, 10) << "load at " << t_load << " s, one-thread warm-up " << warm << " s";
    }
}

TEST(ThreadTuner, LoadLeavingIsNoticedAndBothThreadsComeBack) {
  ThreadTuner t;
  Noise n;
  const double t_free = 5.0;
  const TunerRun r = drive(
      t, 2, 60000,
      [&](int th, double s, double now, long long) { return now < t_free ? loaded(th, s, n) : idle(th, n); }, 0, 0.0, 2,
      t_free);
  EXPECT_EQ(t.current(), 2);
  ASSERT_GE(r.switched_to_at, t_free);
  // the period had doubled to at most a few seconds during the 5 loaded seconds
  EXPECT_LT(r.switched_to_at - t_free, 8.0);
}

TEST(ThreadTuner, AStableChoiceIsProbedEverLessOften) {
  ThreadTuner t;
  Noise n;
  const TunerRun r = drive(t, 2, 300000, [&](int th, double, double, long long) { return idle(th, n); });  // ~180 s
  EXPECT_EQ(t.current(), 2);
  EXPECT_EQ(t.period(), ThreadTuner::kMaxPeriod);
  // 0.5, 1, 2, ..., 32 s, then every 32 s: about 12 probes in 180 s
  EXPECT_LE(r.probes, 14);
  EXPECT_GE(r.probes, 8);
  EXPECT_LT(r.wall, 1.002 * 300000 * 0.6e-3);
}

TEST(ThreadTuner, RebuildStepsAndOutliersDoNotMoveTheChoice) {
  ThreadTuner t;
  Noise n;
  // a rebuild (+20 ms) every 25 steps, and every 20th step of two threads 10x slower
  const TunerRun r = drive(
      t, 2, 20000,
      [&](int th, double, double, long long k) { return idle(th, n) * (th == 2 && k % 20 == 7 ? 10.0 : 1.0); }, 25,
      20e-3);
  EXPECT_EQ(t.current(), 2);
  EXPECT_GE(r.steps.at(2), 18000);
  // two threads all along: 0.6 ms x (19 + 10) / 20 a step and the rebuilds; within 1 %
  EXPECT_LT(r.wall, 1.01 * 20000 * (0.6e-3 * 29.0 / 20.0 + 20e-3 / 25.0));
}

TEST(ThreadTuner, FourThreadsOnAHostWithTwoFreeCoresTakeTwo) {
  ThreadTuner t;
  Noise n;
  const TunerRun r = drive(t, 4, 20000, [&](int th, double s, double, long long) {
    if (th == 4) return 3.0e-3 * n();
    if (th == 2) return (s < 15e-3 ? 3.0e-3 : 0.8e-3) * n();
    return (s < 15e-3 ? 3.0e-3 : 1.4e-3) * n();
  });
  EXPECT_EQ(t.current(), 2);
  EXPECT_GE(r.steps.at(2), 19000);
}

// Both cores busy with other work (builds): a step of two threads waits a scheduler slice
// at each barrier, 20x slower than one thread. The probes of two threads stop after a
// few steps, so they cost little.
TEST(ThreadTuner, ProbesOfAFarSlowerCountStopEarly) {
  ThreadTuner t;
  Noise n;
  const TunerRun r = drive(t, 2, 20000, [&](int th, double s, double, long long) {
    if (th == 2) return 20e-3 * n();
    return (s < 15e-3 ? 20e-3 : 1.0e-3) * n();
  });
  EXPECT_EQ(t.current(), 1);
  EXPECT_LT(r.steps.at(2), 80);
  EXPECT_LT(r.wall, 1.06 * 20000 * 1.0e-3);  // mostly the first 16 steps and the first probe
}

// The first probe of one thread is unlucky (one thread as slow as two for the first 0.3 s,
// longer than any warm-up): the tuner keeps two threads, but probes again soon (the
// period grows only from kBasePeriod), and then falls back.
TEST(ThreadTuner, AnUnluckyFirstProbeIsCorrectedAtTheNextOne) {
  ThreadTuner t;
  Noise n;
  const TunerRun r = drive(
      t, 2, 5000,
      [&](int th, double, double now, long long) {
        if (th == 2) return 20e-3 * n();
        return (now < 0.3 ? 25e-3 : 1.0e-3) * n();
      },
      0, 0.0, 1, 0.3);
  EXPECT_EQ(t.current(), 1);
  ASSERT_GE(r.switched_to_at, 0.3);
  EXPECT_LT(r.switched_to_at, 2.0);
  EXPECT_GE(r.steps.at(1), 4900);
}

TEST(ThreadTuner, AChangedMaximumRestartsWithAllThreads) {
  ThreadTuner t;
  Noise n;
  drive(t, 2, 5000, [&](int th, double s, double, long long) { return loaded(th, s, n); });
  EXPECT_EQ(t.current(), 1);
  EXPECT_EQ(t.choose(4), 4);
}

}  // namespace
