#!/usr/bin/env bash
# The host's state, beside any two-thread figure: on this project's VM the hypervisor moves
# the two vCPUs (a round trip of one cache line between them took 100-420 ns in the same
# day) and now and then runs one of them slower than the other (one thread pinned to each:
# 10.9e6 and 8.2e6 particle-steps/s in the same minute). A two-thread run then measures the
# host, not the engine. Prints one line: the round trip (powdem-core-latency) and one
# thread's rate pinned to each CPU (the aggregate on the shared sample, 800 steps), and a
# warning when the two CPUs differ by more than 10 %; and the share of each CPU's time the
# host takes while both are busy, with the best a perfectly balanced two-thread step that
# shares nothing could do with those gaps (powdem-host-gaps; 2.000 on a host that takes
# nothing).
#   bench/host_check.sh [BUILD_DIR]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build="${1:-build/release}"
bench="$build/bench/powdem-bench"
rt=$("$build/bench/powdem-core-latency" | sed -n 's/.*round trip \([0-9.]*\) ns.*/\1/p')
# The time the host takes from each CPU (powdem-host-gaps: both CPUs busy) and the ceiling
# it leaves a perfectly split two-thread step of 160 us per thread.
gaps=$("$build/bench/powdem-host-gaps" --seconds 0.5 --step-us 160 --json | python3 -c "
import json, sys
d = json.load(sys.stdin)
print(' '.join('%.1f' % (100 * c['lost_fraction']) for c in d['both']), '%.3f' % d['replay'][0]['ceiling'])")
rates=()
for cpu in 0 1; do
  out=$(taskset -c "$cpu" "$bench" --scene aggregate --threads 1 --steps 800 --sample "$here/lammps/agglomerate_5000.txt" --json)
  rates+=("$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_second"])')")
done
python3 - "$rt" "${rates[@]}" $gaps <<'PY'
import sys
rt, a, b = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3])
lost0, lost1, ceiling = sys.argv[4], sys.argv[5], float(sys.argv[6])
ratio = max(a, b) / min(a, b)
line = (f"host: CPUs 0-1 round trip {rt:.0f} ns; one thread pinned to CPU 0 {a:.3g}, to CPU 1 {b:.3g} (ratio {ratio:.2f}); "
        f"taken by the host {lost0} % and {lost1} %, lockstep ceiling {ceiling:.3f}x")
if ratio > 1.10:
    line += " - WARNING: the CPUs run at different speeds, two-thread figures measure the host"
print(line)
PY
