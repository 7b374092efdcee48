#!/usr/bin/env bash
# Engine speed on the standard scenes of issue 2: median of REPEATS runs of powdem-bench for
# each scene and thread count, plus the two ratios the targets are stated in. Prints a
# Markdown table (copied into docs/BENCHMARKS.md with the machine and the date).
#   bench/run_benchmarks.sh [BUILD_DIR] [STEPS] [REPEATS]
set -euo pipefail
build="${1:-build/release}"
steps="${2:-3000}"
repeats="${3:-5}"
bench="$build/bench/powdem-bench"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
# The same prepared particles for every run (and for another code: x y z r in metres).
"$bench" --scene agglomerate --steps 10 --export "$tmp/agglomerate.xyzr" >/dev/null
"$bench" --scene aggregate --steps 10 --export "$tmp/aggregate.xyzr" >/dev/null
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
declare -A res
echo "| scene | threads | particle-steps/s (median of $repeats) | min | max |"
echo "|---|---|---|---|---|"
for scene in repulsive agglomerate aggregate; do
  file="$tmp/agglomerate.xyzr"; [ "$scene" = aggregate ] && file="$tmp/aggregate.xyzr"
  for t in 1 2; do
    vals=()
    for _ in $(seq "$repeats"); do
      out=$("$bench" --scene "$scene" --threads "$t" --steps "$steps" --sample "$file" --json)
      vals+=("$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_second"])')")
    done
    m=$(printf '%s\n' "${vals[@]}" | median)
    lo=$(printf '%s\n' "${vals[@]}" | sort -g | head -1)
    hi=$(printf '%s\n' "${vals[@]}" | sort -g | tail -1)
    res[$scene,$t]=$m
    printf '| %s | %d | %.3g | %.3g | %.3g |\n' "$scene" "$t" "$m" "$lo" "$hi"
  done
done
python3 - "${res[agglomerate,1]}" "${res[agglomerate,2]}" "${res[aggregate,1]}" "${res[repulsive,1]}" <<'PY'
import sys
a1, a2, g1, r1 = map(float, sys.argv[1:])
print()
print(f"- two threads / one thread (agglomerate): {a2 / a1:.2f} (target >= 1.9 on an idle machine; bench/thread_scaling.sh for the shared-host case)")
print(f"- aggregate cost per step / agglomerate cost per step: {a1 / g1:.2f} (target <= 1.5)")
print(f"- agglomerate cost / repulsive (Hertz only) cost: {r1 / a1:.2f} (the price of adhesion + friction + rotation)")
print("- against LAMMPS: bench/compare_lammps.sh (both codes in the same run; a quoted figure is not a comparison)")
PY
