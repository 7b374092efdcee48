// What the adaptive thread count (ThreadTuner) relies on: changing the number of threads
// between any two steps, as a probe does, leaves the trajectory bitwise that of one thread
// (the thread partition is redone for the new count; every particle still sums its pair
// contributions in pair order). A compressed cluster, with and without bridges, run with
// one thread fixed and with a count switched 1 <-> 2 on an irregular schedule (runs of 1 to
// 11 steps, across neighbour rebuilds and partition refreshes).
#include <gtest/gtest.h>

#include <chrono>
#include <omp.h>
#include "cluster_fixture.hpp"

namespace {

namespace dem = powdem::dem;
using dem::Vec3;

struct Snapshot {
  std::vector<Vec3> x, v, f, w;
  std::size_t breaks = 0;
  long long rebuilds = 0;
};

Snapshot run(dem::Physics ph, bool switching) {
  omp_set_num_threads(1);
  auto s = powdem::test::cluster(8, ph, 50e-9, 11, 1.98, 5.0);
  s.set_thread_policy({false});
  int threads = 1, left = 1;
  unsigned state = 12345u;
  for (int k = 0; k < 1500; ++k) {
    if (switching && --left == 0) {
      state = state * 1103515245u + 12345u;
      left = 1 + int((state >> 16) % 11u);
      threads = 3 - threads;
      omp_set_num_threads(threads);
    }
    s.step();
    EXPECT_EQ(s.threads_last_step(), switching ? threads : 1);
  }
  omp_set_num_threads(2);
  return {s.particles().x, s.particles().v, s.particles().f, s.particles().w, s.break_log().size(), s.rebuild_count()};
}

TEST(Determinism, ThreadCountSwitchedBetweenStepsKeepsTheOneThreadTrajectory) {
  for (const auto ph : {dem::Physics{true, true, false, true}, dem::Physics{true, true, true, true}}) {
    const Snapshot a = run(ph, false), b = run(ph, true);
    ASSERT_EQ(a.x.size(), b.x.size());
    for (std::size_t i = 0; i < a.x.size(); ++i) {
      ASSERT_EQ(a.x[i], b.x[i]) << "particle " << i << " bonds " << ph.bonds;
      ASSERT_EQ(a.v[i], b.v[i]) << "particle " << i;
      ASSERT_EQ(a.f[i], b.f[i]) << "particle " << i;
      ASSERT_EQ(a.w[i], b.w[i]) << "particle " << i;
    }
    EXPECT_EQ(a.breaks, b.breaks);
    EXPECT_EQ(a.rebuilds, b.rebuilds);
    EXPECT_GT(a.rebuilds, 1);
  }
}

}  // namespace

namespace {

// Systems stepped inside a parallel loop over independent samples (as a compaction cell
// prepares its samples, compact_cell.cpp) with two threads allowed: each engine region
// then gets one thread. It used to hang: the pass sized its barrier by
// omp_get_max_threads() (2) and waited for a second thread the nested region never had.
// The samples' trajectories are those of the same systems stepped alone on one thread.
TEST(Determinism, SystemsSteppedInsideAParallelLoopRunOnOneThreadEachAndKeepTheirTrajectory) {
  const dem::Physics ph{true, true, false, true};
  auto make = [&](int k) {
    auto s = powdem::test::cluster(8, ph, 50e-9, 11 + k, 1.98, 5.0);
    s.set_thread_policy({false});
    return s;
  };
  omp_set_num_threads(1);
  std::vector<std::vector<Vec3>> alone;
  for (int k = 0; k < 2; ++k) {
    auto s = make(k);
    s.run(400);
    alone.push_back(s.particles().x);
  }
  omp_set_num_threads(2);
  std::vector<std::vector<Vec3>> nested(2);
  std::vector<int> threads(2, 0);
#pragma omp parallel for num_threads(2) schedule(static, 1)
  for (int k = 0; k < 2; ++k) {
    auto s = make(k);
    s.run(400);
    nested[std::size_t(k)] = s.particles().x;
    threads[std::size_t(k)] = s.threads_last_step();
  }
  for (int k = 0; k < 2; ++k) {
    EXPECT_EQ(threads[std::size_t(k)], 1) << "sample " << k;
    ASSERT_EQ(alone[std::size_t(k)].size(), nested[std::size_t(k)].size());
    for (std::size_t i = 0; i < alone[std::size_t(k)].size(); ++i)
      ASSERT_EQ(alone[std::size_t(k)][i], nested[std::size_t(k)][i]) << "sample " << k << " particle " << i;
  }
}

}  // namespace

// The phase timer (powdem-bench --phase-times) is speed diagnostics only: the same bits
// with it on, one sum per thread and pass, and every phase an interval inside step().
TEST(PhaseTiming, ChangesNoTrajectoryAndStaysWithinTheSteps) {
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    auto timed = powdem::test::cluster(6, dem::Physics{true, true, false, true}, 50e-9, 11, 1.98, 5.0);
    auto plain = powdem::test::cluster(6, dem::Physics{true, true, false, true}, 50e-9, 11, 1.98, 5.0);
    timed.set_thread_policy({false});
    plain.set_thread_policy({false});
    timed.run(1);  // (the first step also evaluates the initial forces: a second pass)
    plain.run(1);
    timed.set_phase_timing(true);
    const auto t0 = std::chrono::steady_clock::now();
    timed.run(300);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    plain.run(300);
    for (std::size_t i = 0; i < timed.particles().size(); ++i) {
      ASSERT_EQ(timed.particles().x[i], plain.particles().x[i]) << "particle " << i << ", " << threads << " threads";
      ASSERT_EQ(timed.particles().w[i], plain.particles().w[i]) << "particle " << i;
    }
    const dem::PhaseTimes pt = timed.phase_times();
    EXPECT_EQ(pt.passes, 300);  // one force pass per step
    ASSERT_EQ(pt.seconds.size(), std::size_t(threads));
    for (const auto& per : pt.seconds) {
      double sum = 0.0;
      for (double s : per) {
        EXPECT_GE(s, 0.0);
        sum += s;
      }
      EXPECT_GT(sum, 0.0);
      EXPECT_LE(sum, wall) << "the phases of a thread lie within the steps that were timed";
    }
    // The walk is where a step's work is: never nothing.
    EXPECT_GT(pt.seconds[0][std::size_t(dem::PassPhase::Walk)], 0.0);
    timed.set_phase_timing(true);  // (turned on again: the sums restart)
    EXPECT_EQ(timed.phase_times().passes, 0);
    EXPECT_STREQ(dem::pass_phase_name(dem::PassPhase::WaitWalks), "wait_walks");
  }
  omp_set_num_threads(2);
}
