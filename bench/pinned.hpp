#pragma once
// What the host probes of bench/ (powdem-core-latency, powdem-host-gaps) share: the calling
// thread pinned to one CPU, and a steady clock in seconds.
#include <chrono>
#include <pthread.h>
#include <sched.h>

namespace powdem::bench {

// The calling thread on `cpu` only; false if the system refuses.
inline bool pin(int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(cpu, &set);
  return pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0;
}

inline double now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace powdem::bench
