#!/usr/bin/env bash
# The engine's two threads against the lockstep control, round by round. Each round runs,
# one after the other on powdem's own sample (cut from the cached packing):
#   - the engine on PARTICLES particles (default 5000), one thread;
#   - the engine on as many particles, two threads (--thread-policy fixed);
#   - the lockstep control (powdem-bench --lockstep-control --particles PARTICLES/2): two
#     independent copies of half as many particles, stepped by one thread in turn or one per thread
#     with a barrier after every step, alternated in blocks of 100 steps. Per thread and
#     step the same work as the engine's two-thread run, meeting as often, nothing shared:
#     the best any split of this work that synchronises once per step can do on the host
#     at that moment.
# On this project's VM the host's parallel capacity changes from minute to minute (the
# same two-thread run: 1.1x-2.6x one thread within a minute), so the three runs of a round
# are taken within a few seconds and each round gives its own ratios: the engine's two
# threads to one, the control's lockstep to serial, and the engine's ratio as a fraction
# of the control's (the share of the host's step-synchronised capacity the engine gets).
# Medians over the rounds.
#   bench/lockstep_rounds.sh [BUILD_DIR] [STEPS] [ROUNDS] [SCENE] [PARTICLES] [PACKING]
# PACKING: the packing the samples are cut from (default 20000 particles; a sample of more
# than half of it is no longer a ball: use 4 x PARTICLES for the larger samples).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build="${1:-build/release}"
steps="${2:-2000}"
rounds="${3:-8}"
scene="${4:-agglomerate}"
particles="${5:-5000}"
packing="${6:-20000}"
size=(--particles "$particles" --packing-particles "$packing")
bench="$build/bench/powdem-bench"
field() { python3 -c 'import json,sys; d=json.load(sys.stdin); print(" ".join(str(d[k]) for k in sys.argv[1:]))' "$@"; }
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$here/host_check.sh" "$build"
# Each run to its end before anything parses it: a parser started beside a two-thread run
# (a pipe) takes a core during its timed steps (the aggregate's: 15-20 % slower, session 19).
rows=""
for _ in $(seq "$rounds"); do
  out=$("$bench" --scene "$scene" "${size[@]}" --threads 1 --steps "$steps" --json); one=$(echo "$out" | field particle_steps_per_second particle_steps_per_second_at_median_step)
  out=$("$bench" --scene "$scene" "${size[@]}" --threads 2 --thread-policy fixed --steps "$steps" --json); two=$(echo "$out" | field particle_steps_per_second particle_steps_per_second_at_median_step)
  out=$("$bench" --scene "$scene" --threads 2 --particles $((particles / 2)) --packing-particles "$packing" --steps "$steps" --lockstep-control --json); ctl=$(echo "$out" | field ratio ratio_at_median_step)
  rows+="$one $two $ctl"$'\n'
done
printf '%s' "$rows" | python3 -c '
import sys, statistics as st
scene, n = sys.argv[1], sys.argv[2]
rows = [list(map(float, l.split())) for l in sys.stdin]
e = [r[2] / r[0] for r in rows]; em = [r[3] / r[1] for r in rows]
c = [r[4] for r in rows]; cm = [r[5] for r in rows]
print(f"| round | {scene} ({n} particles): engine, 2 threads / 1 | at the median step | lockstep control / serial | at the median step | engine / control | at the median step |")
print("|---|---|---|---|---|---|---|")
for k in range(len(rows)):
    print(f"| {k + 1} | {e[k]:.3f} | {em[k]:.3f} | {c[k]:.3f} | {cm[k]:.3f} | {e[k] / c[k]:.3f} | {em[k] / cm[k]:.3f} |")
print(f"| median | {st.median(e):.3f} | {st.median(em):.3f} | {st.median(c):.3f} | {st.median(cm):.3f} | "
      f"{st.median([a / b for a, b in zip(e, c)]):.3f} | {st.median([a / b for a, b in zip(em, cm)]):.3f} |")
' "$scene" "$particles"
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
"$here/host_check.sh" "$build"
