// System::run_while steps in one parallel region, its after_each running on thread 0 between
// steps while the other threads wait (forces.cpp). What the scenes rely on: the trajectory is
// bitwise that of step() in a loop doing the same between steps, on one or two threads,
// with and without bridges, whatever after_each changes (platen speeds, velocities, a
// position moved far enough to force a rebuild, the phase timer, the OpenMP thread count);
// the step after_each returns false on is the last; its exceptions and the engine's reach
// the caller and leave the System usable; and it cannot step the System itself.
#include <gtest/gtest.h>

#include <stdexcept>
#include <omp.h>
#include "cluster_fixture.hpp"

namespace {

namespace dem = powdem::dem;
using dem::Vec3;

constexpr int kSteps = 1200;

// What the caller does after step k (1-based): the same in both drivers.
void between_steps(dem::System& s, int k, bool switch_threads) {
  const double v = 0.5 + 0.25 * double(k % 7);  // a new platen speed every step (crushing's loading)
  s.set_platen_velocity(0, Vec3(0, 0, v));
  s.set_platen_velocity(1, Vec3(0, 0, -v));
  if (k % 97 == 0) s.set_velocity(5, s.particles().v[5] * 0.5);        // (clears the drift bound)
  if (k % 400 == 0) s.set_position(0, s.particles().x[0] + Vec3(0, 0, 1.2e-8));  // beyond half the skin: a rebuild
  if (k == 300) s.set_phase_timing(true);
  if (k == 700) s.set_phase_timing(false);
  if (switch_threads && k % 150 == 0) omp_set_num_threads(omp_get_max_threads() == 2 ? 1 : 2);
}

struct State {
  std::vector<Vec3> x, v, w, f;
  long long steps = 0, rebuilds = 0;
  std::size_t breaks = 0;
  std::vector<int> threads;  // per step
};

State finish(const dem::System& s, std::vector<int> threads) {
  return {s.particles().x, s.particles().v, s.particles().w, s.particles().f, s.step_count(), s.rebuild_count(),
          s.break_log().size(), std::move(threads)};
}

dem::System make(dem::Physics ph) {
  auto s = powdem::test::cluster(8, ph, 50e-9, 11, 1.98, 5.0);
  s.set_thread_policy({false});
  return s;
}

State with_steps(dem::Physics ph, int threads, bool switch_threads) {
  omp_set_num_threads(threads);
  auto s = make(ph);
  std::vector<int> used;
  for (int k = 1; k <= kSteps; ++k) {
    s.step();
    used.push_back(s.threads_last_step());
    between_steps(s, k, switch_threads);
  }
  omp_set_num_threads(2);
  return finish(s, used);
}

State with_run_while(dem::Physics ph, int threads, bool switch_threads) {
  omp_set_num_threads(threads);
  auto s = make(ph);
  std::vector<int> used;
  int k = 0;
  const long long taken = s.run_while([&] {
    used.push_back(s.threads_last_step());
    between_steps(s, ++k, switch_threads);
    return k < kSteps;
  });
  EXPECT_EQ(taken, kSteps);
  omp_set_num_threads(2);
  return finish(s, used);
}

void expect_same(const State& a, const State& b, const std::string& what, bool same_threads = true) {
  ASSERT_EQ(a.x.size(), b.x.size());
  for (std::size_t i = 0; i < a.x.size(); ++i) {
    ASSERT_EQ(a.x[i], b.x[i]) << what << ": particle " << i;
    ASSERT_EQ(a.v[i], b.v[i]) << what << ": particle " << i;
    ASSERT_EQ(a.w[i], b.w[i]) << what << ": particle " << i;
    ASSERT_EQ(a.f[i], b.f[i]) << what << ": particle " << i;
  }
  EXPECT_EQ(a.steps, b.steps) << what;
  EXPECT_EQ(a.rebuilds, b.rebuilds) << what;
  EXPECT_EQ(a.breaks, b.breaks) << what;
  if (same_threads) {
    EXPECT_EQ(a.threads, b.threads) << what;
  }
}

TEST(RunWhile, SameBitsAsStepInALoopOnOneAndTwoThreads) {
  for (const auto ph : {dem::Physics{true, true, false, true}, dem::Physics{true, true, true, true}}) {
    const std::string bonds = ph.bonds ? "bonds" : "no bonds";
    const State one = with_steps(ph, 1, false);
    EXPECT_GT(one.rebuilds, 3) << bonds;  // (the moved particle's, at least)
    expect_same(one, with_run_while(ph, 1, false), bonds + ", run_while on one thread");
    const State two = with_run_while(ph, 2, false);
    expect_same(one, with_steps(ph, 2, false), bonds + ", step() on two threads", false);
    expect_same(one, two, bonds + ", run_while on two threads", false);
    EXPECT_EQ(two.threads.back(), 2);
  }
}

// omp_set_num_threads in after_each acts from the next step on, as between step() calls
// (inside the region it would set thread 0's own count only: run_while carries it out).
TEST(RunWhile, ThreadCountSetInAfterEachTakesEffectAtTheNextStep) {
  const dem::Physics ph{true, true, true, true};
  const State a = with_steps(ph, 2, true), b = with_run_while(ph, 2, true);
  expect_same(a, b, "switching threads");
  ASSERT_EQ(b.threads.size(), std::size_t(kSteps));
  EXPECT_EQ(b.threads[0], 2);
  EXPECT_EQ(b.threads[150], 1);   // step 151, after the switch at step 150
  EXPECT_EQ(b.threads[300], 2);
  EXPECT_EQ(omp_get_max_threads(), 2);
}

TEST(RunWhile, StopsOnTheStepAfterEachRefuses) {
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    auto s = make(dem::Physics{true, true, false, true});
    long long calls = 0;
    EXPECT_EQ(s.run_while([&] { return ++calls < 37; }), 37);
    EXPECT_EQ(calls, 37);
    EXPECT_EQ(s.step_count(), 37);
    s.run(13);
    EXPECT_EQ(s.step_count(), 50);
    s.run(0);
    EXPECT_EQ(s.step_count(), 50);
  }
  omp_set_num_threads(2);
}

TEST(RunWhile, AfterEachCannotStepTheSystem) {
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    auto s = make(dem::Physics{true, true, false, true});
    s.run(3);
    for (int which = 0; which < 3; ++which) {
      try {
        s.run_while([&] {
          if (which == 0) s.step();
          else if (which == 1) s.evaluate();
          else s.run(1);
          return false;
        });
        ADD_FAILURE() << "no error, case " << which;
      } catch (const std::logic_error& e) {
        EXPECT_NE(std::string(e.what()).find("called from inside run_while's after_each"), std::string::npos) << e.what();
      }
    }
    // Each refused call ended its run_while after one step; the System goes on.
    EXPECT_EQ(s.step_count(), 6);
    s.step();
    s.evaluate();
    EXPECT_EQ(s.step_count(), 7);
  }
  omp_set_num_threads(2);
}

// An exception of after_each ends the run after that step; the next run_while continues
// the trajectory exactly.
TEST(RunWhile, AnExceptionOfAfterEachReachesTheCallerAndTheTrajectoryGoesOn) {
  omp_set_num_threads(2);
  const dem::Physics ph{true, true, true, true};
  auto plain = make(ph);
  plain.run(400);
  auto broken = make(ph);
  int k = 0;
  try {
    broken.run_while([&] {
      if (++k == 150) throw std::runtime_error("cancelled by the caller");
      return true;
    });
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_STREQ(e.what(), "cancelled by the caller");
  }
  EXPECT_EQ(broken.step_count(), 150);
  broken.run(250);
  for (std::size_t i = 0; i < plain.particles().size(); ++i)
    ASSERT_EQ(plain.particles().x[i], broken.particles().x[i]) << "particle " << i;
}

// The engine's guard inside the region (two threads): a NumericalError naming the step,
// after which after_each was not called for that step.
TEST(RunWhile, AGuardInsideTheRegionReachesTheCaller) {
  omp_set_num_threads(2);
  auto s = powdem::test::cluster(6, dem::Physics{true, true, false, true}, 50e-9, 3, 2.2, 0.0);
  s.set_thread_policy({false});
  s.guards().max_overlap = 0.15;  // (the jittered lattice starts at ~0.07 against platen 0)
  s.set_platen_velocity(1, Vec3(0, 0, -100.0));
  long long calls = 0;
  try {
    s.run_while([&] {
      ++calls;
      EXPECT_EQ(s.threads_last_step(), 2);
      return true;
    });
    ADD_FAILURE() << "no guard fired";
  } catch (const dem::NumericalError& e) {
    const dem::GuardKind kind = dem::guard_kind(e);  // (the squeezed pairs or the platen: the first to pass 0.15)
    EXPECT_TRUE(kind == dem::GuardKind::PairOverlap || kind == dem::GuardKind::PlatenOverlap) << e.what();
    EXPECT_GT(dem::guard_step(e), 10) << e.what();
    EXPECT_EQ(dem::guard_step(e), s.step_count());
    EXPECT_EQ(calls + 1, s.step_count()) << e.what();
  }
}

}  // namespace
