#!/usr/bin/env python3
"""The slow steps of a run: of the step times powdem-bench writes (--step-times FILE:
'step seconds threads' per timed step), the median step, the steps longer than a threshold
(rebuilds, repartitions, the host's stalls) and what they cost beyond the median step.
    python3 bench/step_tail.py FILE [FILE ...] [--over-us 350]
e.g. (docs/BENCHMARKS.md, issue 12 session 21)
    build/release/bench/powdem-bench --threads 2 --thread-policy fixed --steps 3000 --step-times st.txt
    python3 bench/step_tail.py st.txt"""
import argparse
import statistics


def read_step_times(path):
    """(step, seconds) per timed step of a powdem-bench --step-times file."""
    steps = []
    with open(path) as fh:
        for line in fh:
            if line.strip() and not line.startswith("#"):
                k, s = line.split()[:2]
                steps.append((int(k), float(s)))
    if not steps:
        raise SystemExit(f"{path}: no step times")
    return steps


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--over-us", type=float, default=350.0, help="a slow step is longer than this (us)")
    a = ap.parse_args()
    for f in a.files:
        steps = [(k, s * 1e6) for k, s in read_step_times(f)]
        t = [s for _, s in steps]
        med = statistics.median(t)
        slow = [(k, s) for k, s in steps if s > a.over_us]
        print(f"{f}: {len(t)} steps, mean {sum(t) / len(t):.1f} us, median {med:.1f} us; "
              f"{len(slow)} over {a.over_us:.0f} us, costing {sum(s - med for _, s in slow) / 1e3:.2f} ms "
              f"beyond the median step, of {sum(t) / 1e3:.1f} ms; the slow ones (step: us) "
              + " ".join(f"{k}:{s:.0f}" for k, s in slow))


if __name__ == "__main__":
    main()
