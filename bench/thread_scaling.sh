#!/usr/bin/env bash
# Two threads against one, on an idle host and on a shared one: powdem-bench on the shared
# 5000-particle sample (bench/lammps/agglomerate_5000.txt, put in spatial order by the
# bench) and on powdem's own 5000-particle sample (cut from the cached packing: what a
# crushing job runs), agglomerate and aggregate, with
# 1 thread, 2 threads fixed (--thread-policy fixed: every step on both threads) and 2 threads
# adaptive (the engine's default: it may run steps on fewer threads when it measures that to
# be faster), each without and with --background-load (a child process keeps one core busy):
# "from the start" (the host is shared when the run starts) and "after warm-up" (the child
# starts after the 50 warm-up steps, so the adaptive policy, settled on an idle host, must
# notice the busy core during the timed steps: the fixed cost of a load that comes mid-run).
# Median of REPEATS runs, the configurations alternated; the load average is printed.
# Beside each run's overall rate, the rate at its median step and its stalled steps (over
# 10x the median: the host holding a vCPU for milliseconds, which stops both threads of a
# two-thread run; powdem-bench --json): the engine's steady rate, apart from the host.
# A control row per scene, "2 x 1 independent": two one-thread runs started together as two
# processes that share nothing, their rates summed. That is what the machine gives two
# cores with no synchronisation at all: the ceiling of any two-thread speed-up here (on a
# VM whose second core is shared with the host it is below 2x one thread).
#   bench/thread_scaling.sh [BUILD_DIR] [STEPS] [REPEATS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build="${1:-build/release}"
steps="${2:-3000}"
repeats="${3:-3}"
bench="$build/bench/powdem-bench"
sample="$here/lammps/agglomerate_5000.txt"
# the median over the rounds of each round's ratio of list A to list B (same order): runs
# next to each other share the host's state, so this is steadier than a ratio of medians
ratio_median() { python3 -c 'import sys, statistics; a = sys.argv[1].split(); b = sys.argv[2].split(); print(statistics.median(float(x) / float(y) for x, y in zip(a, b)))' "$1" "$2"; }
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
configs=("1 fixed" "2 fixed" "2 adaptive")
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$here/host_check.sh" "$build"   # (the host's state: bench/host_check.sh)
echo "| sample | scene | background load | threads | policy | particle-steps/s (median of $repeats) | min | max | at the median step (median of $repeats) | stalled steps (sum) | steps per thread count (last run) | to 1 thread (median of the rounds' ratios) | at the median step, to 1 thread |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for src in shared own; do
if [ "$src" = shared ]; then sample_args=(--sample "$sample"); else sample_args=(); fi
for scene in agglomerate aggregate; do
  for bg in "" "--background-load" "--background-load --load-after-warmup"; do
    # (the own sample's background-load rows: the shared sample's show the fallback)
    if [ "$src" = own ] && [ -n "$bg" ]; then continue; fi
    declare -A vals=() used=() at_median=() stalls=()
    for _ in $(seq "$repeats"); do
      for c in "${configs[@]}"; do
        set -- $c
        out=$("$bench" --scene "$scene" --threads "$1" --thread-policy "$2" --steps "$steps" "${sample_args[@]}" $bg --json)
        vals[$c]+="$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_second"])') "
        used[$c]=$(echo "$out" | python3 -c 'import json,sys; print(json.dumps(json.load(sys.stdin)["threads_used"]).replace(" ", ""))')
        at_median[$c]+="$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_second_at_median_step"])') "
        stalls[$c]=$(( ${stalls[$c]:-0} + $(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["stalled_steps"])') ))
      done
    done
    for c in "${configs[@]}"; do
      set -- $c
      v=$(printf '%s\n' ${vals[$c]})
      printf '| %s | %s | %s | %s | %s | %.3g | %.3g | %.3g | %.3g | %s | %s | %.3f | %.3f |\n' "$src" "$scene" "$(case "$bg" in "") echo no ;; *warmup) echo "after warm-up" ;; *) echo "from the start" ;; esac)" "$1" "$2" \
        "$(echo "$v" | median)" "$(echo "$v" | sort -g | head -1)" "$(echo "$v" | sort -g | tail -1)" \
        "$(printf '%s\n' ${at_median[$c]} | median)" "${stalls[$c]}" "${used[$c]}" \
        "$(ratio_median "${vals[$c]}" "${vals[1 fixed]}")" "$(ratio_median "${at_median[$c]}" "${at_median[1 fixed]}")"
    done
  done
done
done
pss() { python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["particle_steps_per_second"])' "$1"; }
tmp=$(mktemp -d)
for scene in agglomerate aggregate; do
  v=""
  for _ in $(seq "$repeats"); do
    "$bench" --scene "$scene" --threads 1 --thread-policy fixed --steps "$steps" --sample "$sample" --json > "$tmp/a.json" &
    "$bench" --scene "$scene" --threads 1 --thread-policy fixed --steps "$steps" --sample "$sample" --json > "$tmp/b.json" &
    wait
    v+="$(python3 -c 'import sys; print(float(sys.argv[1]) + float(sys.argv[2]))' "$(pss "$tmp/a.json")" "$(pss "$tmp/b.json")") "
  done
  v=$(printf '%s\n' $v)
  printf '| shared | %s | no | 2 x 1 | independent processes (sum) | %.3g | %.3g | %.3g | - | - | - | - | - |\n' "$scene" \
    "$(echo "$v" | median)" "$(echo "$v" | sort -g | head -1)" "$(echo "$v" | sort -g | tail -1)"
done
rm -rf "$tmp"
# (The lockstep control, one barrier per step, is taken round by round beside the engine's
# runs: bench/lockstep_rounds.sh. Rows of this table run minutes apart, and the host's
# parallel capacity changes within minutes.)
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
"$here/host_check.sh" "$build"
