// powdem-host-gaps: the time the host takes from each CPU while a thread runs on it, and
// what that costs a step-synchronised two-thread run (docs/BENCHMARKS.md, issue 12 session
// 21). A thread pinned to a CPU reads the clock in a loop for a while; every interval
// between two readings longer than the threshold is time the CPU ran something else (the
// guest kernel's tick, the hypervisor). Done on each CPU alone, then on both at once.
//
// From the gaps recorded with both CPUs busy, a replay: a step of W us of work per thread,
// both threads meeting after each (the engine's two-thread step, perfectly balanced and
// with nothing shared), against one thread doing the 2W of both through either CPU's
// gaps. Its ratio is the best any split of that work into two synchronised halves can get
// on this host (2.00 on a host that takes nothing, or whose gaps strike both CPUs at the
// same moments): each step waits for the later of the two CPUs, so it pays the gaps of
// both where they do not coincide. On this project's VM every CPU loses 10-30 us about
// every millisecond, mostly at the same moments on both (issue 12 session 21: ~80 % of
// the lost time overlaps; the replay's ceiling 1.99).
//   powdem-host-gaps [--cpus 0,1] [--seconds 2] [--threshold-us 2] [--step-us 160] [--json]
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <utility>
#include <vector>
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include "pinned.hpp"

namespace {

using powdem::bench::now;
using powdem::bench::pin;

struct Gap {
  double start, length;  // s, from the recording's start
};
struct Recording {
  double seconds = 0.0;  // its length
  std::vector<Gap> gaps;
  double lost() const {
    double s = 0.0;
    for (const Gap& g : gaps) s += g.length;
    return s;
  }
};

// The calling thread (pinned to its CPU) for `seconds` from `t0`: the clock read in a loop.
Recording record(double t0, double seconds, double threshold) {
  Recording r;
  r.gaps.reserve(1 << 16);
  double prev = now();
  while (true) {
    const double t = now();
    if (t - prev > threshold) r.gaps.push_back({prev - t0, t - prev});
    prev = t;
    if (t - t0 > seconds) break;
  }
  r.seconds = prev - t0;
  return r;
}

// Starting at wall time t, the time at which `work` seconds of the CPU's own time have
// passed (the gaps from index g on; g advanced past the gaps ended by then).
double advance(const Recording& r, std::size_t& g, double t, double work) {
  while (g < r.gaps.size() && r.gaps[g].start + r.gaps[g].length <= t) ++g;
  while (true) {
    if (g < r.gaps.size() && r.gaps[g].start < t) {  // (t inside a gap: the CPU is away)
      t = r.gaps[g].start + r.gaps[g].length;
      ++g;
      continue;
    }
    if (g == r.gaps.size() || t + work <= r.gaps[g].start) return t + work;
    work -= r.gaps[g].start - t;
    t = r.gaps[g].start + r.gaps[g].length;
    ++g;
  }
}

// Steps per second of one thread doing `work` per step on recording r.
double serial_rate(const Recording& r, double work) {
  std::size_t g = 0;
  double t = 0.0;
  long steps = 0;
  while (true) {
    const double e = advance(r, g, t, work);
    if (e > r.seconds) break;
    t = e;
    ++steps;
  }
  return steps > 0 ? double(steps) / t : 0.0;
}

// Steps per second of two threads each doing `work` per step and meeting after each.
double lockstep_rate(const Recording& a, const Recording& b, double work) {
  std::size_t ga = 0, gb = 0;
  double t = 0.0;
  long steps = 0;
  const double end = std::min(a.seconds, b.seconds);
  while (true) {
    const double e = std::max(advance(a, ga, t, work), advance(b, gb, t, work));
    if (e > end) break;
    t = e;
    ++steps;
  }
  return steps > 0 ? double(steps) / t : 0.0;
}

// The time both recordings lost at the same moments (their gaps overlapping), s.
double coincident(const Recording& a, const Recording& b) {
  double s = 0.0;
  std::size_t j = 0;
  for (const Gap& g : a.gaps) {
    const double e = g.start + g.length;
    while (j < b.gaps.size() && b.gaps[j].start + b.gaps[j].length <= g.start) ++j;
    for (std::size_t k = j; k < b.gaps.size() && b.gaps[k].start < e; ++k)
      s += std::min(e, b.gaps[k].start + b.gaps[k].length) - std::max(g.start, b.gaps[k].start);
  }
  return s;
}

double quantile(std::vector<double> v, double f) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::size_t(f * double(v.size() - 1))];
}

nlohmann::json describe(const Recording& r) {
  std::vector<double> len;
  for (const Gap& g : r.gaps) len.push_back(g.length * 1e6);
  // The interval between the long gaps (8 us and more): the period of what takes them.
  std::vector<double> every;
  double last = -1.0;
  for (const Gap& g : r.gaps)
    if (g.length >= 8e-6) {
      if (last >= 0.0) every.push_back((g.start - last) * 1e3);
      last = g.start;
    }
  return {{"lost_fraction", r.lost() / r.seconds},
          {"gaps", r.gaps.size()},
          {"gap_us_median", quantile(len, 0.5)},
          {"gap_us_p90", quantile(len, 0.9)},
          {"gap_us_max", quantile(len, 1.0)},
          {"long_gaps_every_ms_median", quantile(every, 0.5)}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"powdem-host-gaps: the time the host takes from each CPU, and the best a synchronised two-thread "
               "step can do with it"};
  std::vector<int> cpus{0, 1};
  double seconds = 2.0, threshold_us = 2.0;
  std::vector<double> step_us{160.0};
  bool json = false;
  app.add_option("--cpus", cpus, "the two CPUs")->expected(2)->delimiter(',')->capture_default_str();
  app.add_option("--seconds", seconds, "length of each recording")->check(CLI::Range(0.1, 60.0))->capture_default_str();
  app.add_option("--threshold-us", threshold_us, "an interval between two clock readings longer than this is a gap")
      ->check(CLI::Range(0.2, 1000.0))
      ->capture_default_str();
  app.add_option("--step-us", step_us, "work per thread and step of the replayed two-thread run")
      ->delimiter(',')
      ->check(CLI::Range(1.0, 1e5))
      ->capture_default_str();
  app.add_flag("--json", json, "print one JSON object");
  CLI11_PARSE(app, argc, argv);
  const double threshold = threshold_us * 1e-6;
  std::atomic<bool> pinned{true};  // (written by the recording threads)
  std::vector<Recording> alone;
  for (int c : cpus) {
    Recording r;
    std::thread t([&] {
      if (!pin(c)) pinned = false;
      r = record(now(), seconds, threshold);
    });
    t.join();
    alone.push_back(std::move(r));
  }
  Recording both[2];
  {
    std::atomic<int> ready{0};
    std::atomic<double> start{0.0};
    const auto run = [&](int k) {
      if (!pin(cpus[std::size_t(k)])) pinned = false;
      if (ready.fetch_add(1) == 1) start.store(now() + 1e-3);
      while (ready.load() < 2 || start.load() == 0.0) {}
      const double t0 = start.load();
      while (now() < t0) {}
      both[k] = record(t0, seconds, threshold);
    };
    std::thread a(run, 0), b(run, 1);
    a.join();
    b.join();
  }
  if (!pinned) {
    std::fprintf(stderr, "powdem-host-gaps: cannot pin to CPUs %d and %d\n", cpus[0], cpus[1]);
    return 1;
  }
  nlohmann::json out{{"cpus", cpus}, {"seconds", seconds}, {"threshold_us", threshold_us}};
  for (int k = 0; k < 2; ++k) {
    out["alone"].push_back(describe(alone[std::size_t(k)]));
    out["both"].push_back(describe(both[k]));
  }
  // Of the time the host took from the two CPUs while both were busy, the share it took
  // from both at once.
  const double both_lost = both[0].lost() + both[1].lost();
  out["coincident_fraction"] = both_lost > 0.0 ? 2.0 * coincident(both[0], both[1]) / both_lost : 0.0;
  for (const double w : step_us) {
    const double W = w * 1e-6;
    // One thread doing both halves (2W a step) through either CPU's gaps, against two
    // threads in lockstep through both: the same recordings, so that the ratio is the cost
    // of meeting after every step and not a difference between two moments of the host.
    const double s0 = serial_rate(both[0], 2.0 * W), s1 = serial_rate(both[1], 2.0 * W);
    const double serial = 0.5 * (s0 + s1);
    const double lock = lockstep_rate(both[0], both[1], W);
    out["replay"].push_back({{"step_us_per_thread", w},
                             {"one_thread_steps_per_second", serial},
                             {"lockstep_steps_per_second", lock},
                             {"ceiling", serial > 0.0 ? lock / serial : 0.0}});
  }
  if (json) {
    std::printf("%s\n", out.dump(2).c_str());
    return 0;
  }
  for (int k = 0; k < 2; ++k)
    for (const char* mode : {"alone", "both"}) {
      const auto& d = out[mode][std::size_t(k)];
      std::printf("CPU %d, %s: %.2f %% lost in %d gaps >= %.1f us (median %.1f us, 90 %% %.1f, max %.0f; gaps of 8 us "
                  "and more every %.2f ms)\n",
                  cpus[std::size_t(k)], std::string(mode) == "alone" ? "alone      " : "both busy  ",
                  100.0 * d["lost_fraction"].get<double>(), d["gaps"].get<int>(), threshold_us,
                  d["gap_us_median"].get<double>(), d["gap_us_p90"].get<double>(), d["gap_us_max"].get<double>(),
                  d["long_gaps_every_ms_median"].get<double>());
    }
  std::printf("both busy: %.0f %% of the time lost was lost on both CPUs at once\n",
              100.0 * out["coincident_fraction"].get<double>());
  for (const auto& r : out["replay"])
    std::printf("replay: %.0f us of work per thread and step, two threads meeting after each step: %.3fx one thread "
                "(ideal 2)\n",
                r["step_us_per_thread"].get<double>(), r["ceiling"].get<double>());
  return 0;
}
