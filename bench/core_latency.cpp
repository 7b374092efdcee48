// powdem-core-latency: how long a cache line takes to go from one core to another and
// back (docs/BENCHMARKS.md, issue 12 session 10). Two threads pinned to two CPUs pass one
// atomic counter back and forth; the round trip is the wall time per exchange. On the
// project's VM it is ~400 ns, which is why every line a two-thread step moves across the
// cut costs so much.
// --waits also times the engine's wait policy (common/dem/src/threads.hpp,
// wait_while_equal): how long its spin lasts before it sleeps in the kernel, and how long a
// waiter that went to sleep takes to run again after the flag is set (a waker on the other
// CPU, the flag set 1 ms after the wait began: past the spin), and a bare OpenMP parallel
// region of two threads: from its start to both threads' first instruction (fork) and from
// the last one's end to the master's return (join), around ~10 us of work per thread.
//   powdem-core-latency [--cpus 0,1] [--rounds 1000000] [--waits]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <omp.h>
#include <pthread.h>
#include <sched.h>
#include <vector>
#include <CLI/CLI.hpp>
#include "threads.hpp"  // (the engine's wait policy, not a copy of it)
#include "pinned.hpp"

namespace {
alignas(64) std::atomic<long> ball{0};

using powdem::bench::now;
using powdem::bench::pin;

// The engine's spin (a flag that never changes during it: kSpins pauses) and the wake-up of
// a sleeping waiter, median and 90th percentile of `rounds` each.
bool time_waits(const std::vector<int>& cpus, int rounds, const cpu_set_t& unpinned) {
  std::vector<double> spin, wake;
  bool pinned = pin(cpus[0]);
  for (int r = 0; r < rounds; ++r) {
    const double t0 = now();
    powdem::dem::spin_pauses(powdem::dem::kSpins);
    spin.push_back(now() - t0);
  }
  for (int r = 0; r < rounds; ++r) {
    std::atomic<int> flag{0};
    std::atomic<double> set_at{0.0};
    const double begin = now();
    std::thread waker([&] {
      if (!pin(cpus[1])) pinned = false;
      while (now() - begin < 1e-3) {}
      set_at.store(now());
      flag.store(1, std::memory_order_release);
      flag.notify_all();
    });
    powdem::dem::wait_while_equal(flag, 0);
    const double resumed = now();
    waker.join();
    wake.push_back(resumed - set_at.load());
  }
  const auto q = [](std::vector<double> v, double f) {
    std::sort(v.begin(), v.end());
    return v[std::size_t(f * double(v.size() - 1))] * 1e6;
  };
  std::printf("engine wait policy: spin of %d pauses %.1f us (90 %%: %.1f); a sleeping waiter runs %.1f us after the "
              "flag is set (90 %%: %.1f) (%d rounds each)\n",
              powdem::dem::kSpins, q(spin, 0.5), q(spin, 0.9), q(wake, 0.5), q(wake, 0.9), rounds);
  // The OpenMP region, unpinned as the engine runs it (its threads, created by the first
  // region, take the master's affinity then: pinned, both would share one CPU).
  pthread_setaffinity_np(pthread_self(), sizeof unpinned, &unpinned);
  std::vector<double> fork, join;
  volatile double sink = 0.0;
  for (int r = 0; r < 100 * rounds; ++r) {
    double start[2] = {0.0, 0.0}, end[2] = {0.0, 0.0}, sum[2] = {0.0, 0.0};
    const double t0 = now();
#pragma omp parallel num_threads(2)
    {
      const int t = omp_get_thread_num();
      start[t] = now();
      double s = 0.0;
      for (int k = 0; k < 10000; ++k) s += double(k) * 1e-9;
      sum[t] = s;  // (each thread its own slot: the work is not optimised away, no race)
      end[t] = now();
    }
    const double t1 = now();
    sink = sink + sum[0] + sum[1];
    fork.push_back(std::max(start[0], start[1]) - t0);
    join.push_back(t1 - std::max(end[0], end[1]));
  }
  std::printf("OpenMP region of 2 threads: fork %.2f us (90 %%: %.2f), join %.2f us (90 %%: %.2f) (%d regions)\n",
              q(fork, 0.5), q(fork, 0.9), q(join, 0.5), q(join, 0.9), 100 * rounds);
  return pinned;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"powdem-core-latency: round trip of a cache line between two CPUs"};
  std::vector<int> cpus{0, 1};
  long rounds = 1000000;
  app.add_option("--cpus", cpus, "the two CPUs")->expected(2)->delimiter(',')->capture_default_str();
  app.add_option("--rounds", rounds, "exchanges")->check(CLI::PositiveNumber)->capture_default_str();
  bool waits = false;
  app.add_flag("--waits", waits, "also time the engine's spin and the wake-up of a sleeping waiter");
  CLI11_PARSE(app, argc, argv);
  cpu_set_t unpinned;  // (the process's CPUs, before any pinning)
  CPU_ZERO(&unpinned);
  pthread_getaffinity_np(pthread_self(), sizeof unpinned, &unpinned);
  bool pinned = true;
  std::thread partner([&] {
    if (!pin(cpus[1])) pinned = false;
    for (long i = 0; i < rounds; ++i) {
      while (ball.load(std::memory_order_acquire) != 2 * i + 1) {}
      ball.store(2 * i + 2, std::memory_order_release);
    }
  });
  if (!pin(cpus[0])) pinned = false;
  const auto t0 = std::chrono::steady_clock::now();
  for (long i = 0; i < rounds; ++i) {
    ball.store(2 * i + 1, std::memory_order_release);
    while (ball.load(std::memory_order_acquire) != 2 * i + 2) {}
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  partner.join();
  if (!pinned) {
    std::fprintf(stderr, "powdem-core-latency: cannot pin to CPUs %d and %d\n", cpus[0], cpus[1]);
    return 1;
  }
  std::printf("CPUs %d and %d: round trip %.1f ns (%ld exchanges)\n", cpus[0], cpus[1], s / double(rounds) * 1e9, rounds);
  if (waits && !time_waits(cpus, 200, unpinned)) {
    std::fprintf(stderr, "powdem-core-latency: cannot pin to CPUs %d and %d\n", cpus[0], cpus[1]);
    return 1;
  }
  return 0;
}
