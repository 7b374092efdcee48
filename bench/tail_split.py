#!/usr/bin/env python3
"""Where two threads' whole-run ratio to one thread falls short of their ratio at the
median step: the step times of a one-thread run and a two-thread run (powdem-bench
--step-times FILE, 'step seconds threads' per timed step), each run's time split into
  median: steps x its median step (what the "at the median step" figures measure),
  slow:    the steps longer than --slow times the median, beyond the median (neighbour
           rebuilds, repartitions, the host's stalls and slow spells),
  jitter:  the other steps' time beyond the median (positive and negative),
then the two threads' ratio to one thread overall, at the median step, and with either part
of the two-thread tail set to what one thread's is per step (the same fraction of the
median step): the ratio a run would reach if that part scaled as the median step does
(with both, the ratio at the median step).
    python3 bench/tail_split.py ONE_THREAD_FILE TWO_THREAD_FILE [--slow 2.2]
e.g. (docs/BENCHMARKS.md, issue 12 session 22), run one after the other:
    build/release/bench/powdem-bench --threads 1 --thread-policy fixed --steps 3000 --step-times st1.txt
    build/release/bench/powdem-bench --threads 2 --thread-policy fixed --steps 3000 --step-times st2.txt
    python3 bench/tail_split.py st1.txt st2.txt"""
import argparse
import statistics

from step_tail import read_step_times  # (bench/: the same file format)


def read(path):
    return [s for _, s in read_step_times(path)]


def split(t, slow_factor):
    med = statistics.median(t)
    slow = [s for s in t if s > slow_factor * med]
    return {
        "steps": len(t),
        "median": med,
        "total": sum(t),
        "slow_n": len(slow),
        "slow": sum(s - med for s in slow),
        "jitter": sum(s - med for s in t if s <= slow_factor * med),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("one")
    ap.add_argument("two")
    ap.add_argument("--slow", type=float, default=2.2, help="a slow step takes more than this times the median step")
    a = ap.parse_args()
    one, two = split(read(a.one), a.slow), split(read(a.two), a.slow)
    for name, r in (("one thread", one), ("two threads", two)):
        base = r["steps"] * r["median"]
        print(f"{name}: {r['steps']} steps, median {r['median'] * 1e6:.1f} us, total {r['total'] * 1e3:.1f} ms = "
              f"median x steps {base * 1e3:.1f} + slow {r['slow'] * 1e3:.1f} ({r['slow_n']} steps, "
              f"{100 * r['slow'] / base:.2f} %) + jitter {r['jitter'] * 1e3:.1f} ({100 * r['jitter'] / base:.2f} %)")
    # Per step, as throughput ratios (runs of different step counts compare).
    rate = lambda r, total: r["steps"] / total
    r1 = rate(one, one["total"])
    overall = rate(two, two["total"]) / r1
    at_median = (1 / two["median"]) / (1 / one["median"])
    base2 = two["steps"] * two["median"]
    scale = lambda part: one[part] / (one["steps"] * one["median"]) * base2  # one thread's share of its median time
    no_slow = rate(two, two["total"] - two["slow"] + scale("slow")) / r1
    no_jitter = rate(two, two["total"] - two["jitter"] + scale("jitter")) / r1
    # (both parts scaled: the ratio at the median step, by construction)
    print(f"two threads / one: overall {overall:.3f}, at the median step {at_median:.3f}; with two threads' slow steps "
          f"costing what one thread's do per median step {no_slow:.3f}, the same for the jitter {no_jitter:.3f}")


if __name__ == "__main__":
    main()
