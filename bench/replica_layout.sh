#!/usr/bin/env bash
# Which layout of a 2-core machine gets through a job of many replicas faster: two workers
# of one thread each (two replicas side by side) or one worker of two threads (one replica
# at a time)? For each sample size, in rounds: two one-thread powdem-bench processes started
# together (their particle-steps/s summed), then one two-thread process (--thread-policy
# fixed). Prints the medians and their ratio (one two-thread replica / two one-thread ones):
# above 1, `--workers 1 --threads 2` is the faster layout for samples of that size.
# Samples are cut from a packing of 4 x the largest size, so that each is a ball.
#   bench/replica_layout.sh [BUILD_DIR] [STEPS] [ROUNDS] [SCENE] [SIZES...]
#   e.g. bench/replica_layout.sh build/release 1500 3 agglomerate 2500 5000 7000 10000 15000
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build="${1:-build/release}"
steps="${2:-1500}"
rounds="${3:-3}"
scene="${4:-agglomerate}"
shift $(( $# < 4 ? $# : 4 ))
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(2500 5000 10000)
bench="$build/bench/powdem-bench"
largest=0
for n in "${sizes[@]}"; do [ "$n" -gt "$largest" ] && largest=$n; done
packing=$(( 4 * largest > 20000 ? 4 * largest : 20000 ))
rate() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["particle_steps_per_second"])' "$1"; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$here/host_check.sh" "$build"
# (the packing made once, before anything is timed)
"$bench" --scene "$scene" --particles "${sizes[0]}" --packing-particles "$packing" --steps 10 --json > /dev/null
echo "| $scene particles | pairs | two 1-thread replicas, particle-steps/s | one 2-thread replica | 2-thread / two 1-thread |"
echo "|---|---|---|---|---|"
for n in "${sizes[@]}"; do
  args=(--scene "$scene" --particles "$n" --packing-particles "$packing" --steps "$steps" --json)
  rows=""
  for _ in $(seq "$rounds"); do
    "$bench" "${args[@]}" --threads 1 > "$tmp/a.json" &
    "$bench" "${args[@]}" --threads 1 > "$tmp/b.json"
    wait
    "$bench" "${args[@]}" --threads 2 --thread-policy fixed > "$tmp/c.json"
    rows+="$(rate "$tmp/a.json") $(rate "$tmp/b.json") $(rate "$tmp/c.json")"$'\n'
  done
  pairs=$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["pairs"])' "$tmp/c.json")
  printf '%s' "$rows" | python3 -c '
import sys, statistics as st
n, pairs = sys.argv[1], sys.argv[2]
rows = [list(map(float, l.split())) for l in sys.stdin]
two_procs = [a + b for a, b, _ in rows]
one_two = [c for _, _, c in rows]
ratio = st.median([c / (a + b) for a, b, c in rows])
print(f"| {n} | {pairs} | {st.median(two_procs):.3g} | {st.median(one_two):.3g} | {ratio:.2f} |")
' "$n" "$pairs"
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
