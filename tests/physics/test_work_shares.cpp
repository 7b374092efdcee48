// The threads' cut that follows measured thread speeds (common/dem/src/work_shares.hpp, used
// by the force pass's partition_threads), fed with synthetic work and busy times: a
// "machine" whose threads run at given speeds gives each range's busy time as its work
// over its thread's speed. What a good cut achieves is checked against that independent
// value: every thread busy for the same time (the slow one waiting for nobody), which equal
// shares miss by the ratio of the speeds.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <vector>
#include "work_shares.hpp"

namespace {

using powdem::dem::cut_by_work;
using powdem::dem::ThreadBusy;
using powdem::dem::update_speeds;
using powdem::dem::work_shares;

// Work per particle, deterministic and uneven (1 to 40 units, as contacts and bridges make
// it): a 64-bit LCG.
std::vector<double> uneven_work(std::size_t n) {
  std::vector<double> w(n);
  std::uint64_t s = 2024;
  for (auto& x : w) {
    s = s * 6364136223846793005ULL + 1442695040888963407ULL;
    x = 1.0 + double(s >> 11) * 0x1.0p-53 * 39.0;
  }
  return w;
}

// Each range's work under a cut.
std::vector<double> range_work(const std::vector<double>& work, const std::vector<std::uint32_t>& begin) {
  std::vector<double> r(begin.size() - 1, 0.0);
  for (std::size_t t = 0; t + 1 < begin.size(); ++t)
    r[t] = std::accumulate(work.begin() + begin[t], work.begin() + begin[t + 1], 0.0);
  return r;
}

// Partitions made one after another as in the engine, on a machine whose thread t runs
// `true_speed[t]` work units per second, each partition lasting `passes` passes; noise:
// each busy time off by a factor from +-`noise` (deterministic). Returns the last
// partition's busy times.
std::vector<double> run_partitions(const std::vector<double>& work, const std::vector<double>& true_speed,
                                   int partitions, long long passes, double noise, double band,
                                   std::vector<std::uint32_t>* last_cut = nullptr) {
  const std::size_t threads = true_speed.size();
  const double total = std::accumulate(work.begin(), work.end(), 0.0);
  std::vector<double> speed(threads, 0.0), work_of(threads, 0.0), busy_time(threads, 0.0);
  std::vector<ThreadBusy> busy(threads);
  std::vector<std::uint32_t> begin(threads + 1, 0);
  begin[threads] = std::uint32_t(work.size());
  std::uint64_t s = 99;
  for (int p = 0; p < partitions; ++p) {
    update_speeds(speed, busy, work_of, 50);  // (the partition now ending)
    cut_by_work(work, total, work_shares(speed, band), begin);
    work_of = range_work(work, begin);
    for (std::size_t t = 0; t < threads; ++t) {
      s = s * 6364136223846793005ULL + 1442695040888963407ULL;
      const double f = 1.0 + noise * (2.0 * double(s >> 11) * 0x1.0p-53 - 1.0);
      busy_time[t] = work_of[t] / true_speed[t] * f;  // per pass
      busy[t] = {busy_time[t] * double(passes), passes};
    }
  }
  if (last_cut) *last_cut = begin;
  return busy_time;
}

double spread(const std::vector<double>& busy) {  // slowest over fastest thread
  const auto [lo, hi] = std::minmax_element(busy.begin(), busy.end());
  return *hi / *lo;
}

TEST(WorkShares, EqualUntilEverySpeedIsMeasuredAndOutsideTheBand) {
  EXPECT_EQ(work_shares({0.0, 0.0}, 0.10), (std::vector<double>{0.5, 0.5}));
  EXPECT_EQ(work_shares({1.0, 0.0}, 0.10), (std::vector<double>{0.5, 0.5}));  // one not measured
  EXPECT_EQ(work_shares({1.0, 0.95}, 0.10), (std::vector<double>{0.5, 0.5}));  // within the band
  const std::vector<double> s = work_shares({1.0, 0.7}, 0.10);
  EXPECT_DOUBLE_EQ(s[0], 1.0 / 1.7);
  EXPECT_DOUBLE_EQ(s[1], 0.7 / 1.7);
  const std::vector<double> three = work_shares({2.0, 1.0, 1.0}, 0.10);
  EXPECT_DOUBLE_EQ(three[0], 0.5);
  EXPECT_DOUBLE_EQ(three[1] + three[2], 0.5);
}

TEST(WorkShares, CutGivesEachRangeItsShareWithinOneParticle) {
  const std::vector<double> work = uneven_work(5000);
  const double total = std::accumulate(work.begin(), work.end(), 0.0);
  const double largest = *std::max_element(work.begin(), work.end());
  for (const std::vector<double>& share : {std::vector<double>{0.5, 0.5}, std::vector<double>{0.6, 0.4},
                                           std::vector<double>{0.2, 0.3, 0.5}}) {
    std::vector<std::uint32_t> begin(share.size() + 1, 0);
    begin.back() = 5000;
    cut_by_work(work, total, share, begin);
    EXPECT_TRUE(std::is_sorted(begin.begin(), begin.end()));
    const std::vector<double> r = range_work(work, begin);
    for (std::size_t t = 0; t < share.size(); ++t)
      EXPECT_LE(std::abs(r[t] - share[t] * total), largest) << "range " << t << " of " << share.size();
  }
}

TEST(WorkShares, SpeedNeedsEnoughPassesAndAveragesOverPartitions) {
  std::vector<double> speed{0.0, 0.0};
  const std::vector<double> work_of{100.0, 100.0};
  update_speeds(speed, {{2.0, 20}, {1.0, 20}}, work_of, 50);  // too few passes: not measured
  EXPECT_EQ(speed, (std::vector<double>{0.0, 0.0}));
  update_speeds(speed, {{2.0, 100}, {4.0, 100}}, work_of, 50);
  EXPECT_DOUBLE_EQ(speed[0], 100.0 * 100.0 / 2.0);
  EXPECT_DOUBLE_EQ(speed[1], 100.0 * 100.0 / 4.0);
  update_speeds(speed, {{4.0, 100}, {4.0, 100}}, work_of, 50);  // the mean with the last figure
  EXPECT_DOUBLE_EQ(speed[0], 0.5 * (5000.0 + 2500.0));
  EXPECT_DOUBLE_EQ(speed[1], 2500.0);
}

// One vCPU 25 % slower (as seen for minutes on this project's host): equal shares leave
// the fast thread idle for a quarter of the slow one's time; after two partitions the
// measured speeds put both threads within 2 % of the same busy time, with +-1 % noise on
// every measurement.
TEST(WorkShares, SlowThreadGetsLessWorkUntilBothAreBusyAlike) {
  const std::vector<double> work = uneven_work(5000);
  const std::vector<double> speeds{1.0, 0.75};
  EXPECT_NEAR(spread(run_partitions(work, speeds, 1, 500, 0.0, 0.10)), 1.0 / 0.75, 0.01);  // first: equal shares
  for (int partitions : {3, 10, 40}) {
    const std::vector<double> busy = run_partitions(work, speeds, partitions, 500, 0.01, 0.10);
    EXPECT_LT(spread(busy), 1.02) << partitions << " partitions";
  }
  // The other thread slow, and three threads with one slow.
  EXPECT_LT(spread(run_partitions(work, {0.7, 1.0}, 10, 500, 0.01, 0.10)), 1.02);
  EXPECT_LT(spread(run_partitions(work, {1.0, 1.0, 0.6}, 10, 500, 0.01, 0.10)), 1.03);
}

// Equal cores: the measurement's scatter stays within the band, so the cut stays where the
// work alone puts it (equal shares) instead of chasing the noise.
TEST(WorkShares, EqualThreadsKeepEqualSharesDespiteNoise) {
  const std::vector<double> work = uneven_work(5000);
  const double total = std::accumulate(work.begin(), work.end(), 0.0);
  std::vector<std::uint32_t> equal(3, 0), last;
  equal[2] = 5000;
  cut_by_work(work, total, {0.5, 0.5}, equal);
  run_partitions(work, {1.0, 1.0}, 20, 500, 0.03, 0.10, &last);
  EXPECT_EQ(last, equal);
  // and the same noise with the band at 0 chases it: some partition moves the cut
  run_partitions(work, {1.0, 1.0}, 20, 500, 0.03, 0.0, &last);
  EXPECT_NE(last, equal);
}

}  // namespace
