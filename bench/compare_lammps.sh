#!/usr/bin/env bash
# powdem against Debian's LAMMPS on the same 5000 particles (bench/lammps/agglomerate_5000.txt:
# a 100 nm DMT agglomerate between platens, mu = 0.5), one thread each, the two codes
# alternated REPEATS times in one run (the machine is shared: compare medians, not single
# runs), plus powdem on its own sample (cut from the 20000-particle packing, seed 1).
# Prints one JSON line per run, then the medians, the ratio and the load average.
#   bench/compare_lammps.sh [BUILD_DIR] [STEPS] [REPEATS]     (needs: apt-get install lammps)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build="${1:-build/release}"
steps="${2:-8000}"
repeats="${3:-3}"
bench="$build/bench/powdem-bench"
sample="$here/lammps/agglomerate_5000.txt"
[ -x "$bench" ] || { echo "compare_lammps: no $bench (build first)" >&2; exit 1; }
command -v lmp >/dev/null || { echo "compare_lammps: no lmp (apt-get install lammps)" >&2; exit 1; }
pss() { python3 -c 'import json,sys; print(json.loads(sys.stdin.read().strip().splitlines()[-1])["particle_steps_per_second"])'; }
median() { sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
load0=$(cut -d' ' -f1-3 /proc/loadavg)
lmp_v=(); pd_v=(); own_v=()
for k in $(seq "$repeats"); do
  l=$(OMP_NUM_THREADS=1 "$here/lammps/time-lammps.sh" "$sample" "$steps"); echo "$l"
  p=$(OMP_NUM_THREADS=1 "$bench" --scene agglomerate --threads 1 --steps "$steps" --sample "$sample" --json); echo "$p"
  o=$(OMP_NUM_THREADS=1 "$bench" --scene agglomerate --threads 1 --steps "$steps" --json); echo "$o"
  lmp_v+=("$(echo "$l" | pss)"); pd_v+=("$(echo "$p" | pss)"); own_v+=("$(echo "$o" | pss)")
done
load1=$(cut -d' ' -f1-3 /proc/loadavg)
ml=$(printf '%s\n' "${lmp_v[@]}" | median)
mp=$(printf '%s\n' "${pd_v[@]}" | median)
mo=$(printf '%s\n' "${own_v[@]}" | median)
python3 - "$ml" "$mp" "$mo" "$repeats" "$steps" "$load0" "$load1" <<'PY'
import sys
ml, mp, mo = map(float, sys.argv[1:4])
r, s, l0, l1 = sys.argv[4:8]
print(f"median of {r} x {s} steps, one thread: LAMMPS {ml:.3g}, powdem {mp:.3g} (same particles), "
      f"powdem own sample {mo:.3g} particle-steps/s")
print(f"powdem / LAMMPS on the same particles: {mp / ml:.2f}x (target >= 3)")
print(f"load average (1, 5, 15 min) before: {l0}; after: {l1}")
PY
