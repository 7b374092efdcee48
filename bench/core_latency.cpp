// powdem-core-latency: how long a cache line takes to go from one core to another and
// back (docs/BENCHMARKS.md, issue 12 session 10). Two threads pinned to two CPUs pass one
// atomic counter back and forth; the round trip is the wall time per exchange. On the
// project's VM it is ~400 ns, which is why every line a two-thread step moves across the
// cut costs so much.
//   powdem-core-latency [--cpus 0,1] [--rounds 1000000]
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>
#include <pthread.h>
#include <sched.h>
#include <CLI/CLI.hpp>

namespace {
alignas(64) std::atomic<long> ball{0};

bool pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"powdem-core-latency: round trip of a cache line between two CPUs"};
  std::vector<int> cpus{0, 1};
  long rounds = 1000000;
  app.add_option("--cpus", cpus, "the two CPUs")->expected(2)->delimiter(',')->capture_default_str();
  app.add_option("--rounds", rounds, "exchanges")->check(CLI::PositiveNumber)->capture_default_str();
  CLI11_PARSE(app, argc, argv);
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
  return 0;
}
