#!/usr/bin/env bash
# Reproduces the measured tables of docs/COMPACTION.md with powdem-compact-probe, one thread
# per run (with two threads on a loaded machine the OpenMP barriers dominate).
#   bench/compact_sweeps.sh BUILD_DIR OUT_DIR [rate|free|pack|cost|runs ...]
# Packings are cached in OUT_DIR/cache (the 4000-particle one of the tests, the 20000 default).
set -euo pipefail
build=${1:?build dir, e.g. build/release}
out=${2:?output folder}
shift 2
what=${*:-rate free pack cost runs}
probe="$build/bench/powdem-compact-probe"
mkdir -p "$out"
run() { local name=$1; shift; echo "== $name" >&2; OMP_NUM_THREADS=1 nice "$probe" --cache "$out/cache" "$@" > "$out/$name.txt"; uptime >> "$out/$name.txt"; }
for w in $what; do
  case $w in
    rate)  # rate sweep: 8 x 100 agglomerates, 100 nm, 0.33 -> 0.6
      for I in 1e-3 4e-3 1.6e-2 6.4e-2; do
        run "rate-I$I" --samples 8 --particles 100 --packing-particles 4000 --curve-points 100 --print-every 5 --inertial-number "$I"
      done ;;
    free)  # samples that never touch: nothing may happen to them (the affine-velocity limitation)
      for b in aggregate agglomerate; do
        run "free-$b" --samples 8 --particles 100 --packing-particles 4000 --bond-state "$b" --packing-density 0.1 \
            --final-density 0.15 --inertial-number 4e-3 --curve-points 50 --print-every 5
      done ;;
    pack)  # packing stage only
      for s in 3 4; do run "pack-8x100-seed$s" --samples 8 --particles 100 --packing-particles 4000 --pack-only --seed "$s"; done
      run pack-40x500 --samples 40 --particles 500 --pack-only ;;
    cost)  # cost per compaction step against the particle count, 3000 steps (rebuilds included; packing stage sped up:
           # its quality does not matter here)
      for n in 10 40 100; do run "cost-$n" --samples "$n" --particles 500 --cost-steps 3000 --pack-rate 1e-3 --pack-overlap 0.02; done ;;
    runs)  # 10 samples of 500, agglomerates 100 nm and 10 nm, default numerics (the size comparison of
           # docs/COMPACTION.md is the study schemas/studies/compact-sizes.json, run through the service)
      for d in 1e-7 1e-8; do run "run-10x500-agglomerate-$d" --samples 10 --particles 500 --diameter "$d" --curve-points 200 --print-every 10; done ;;
    *) echo "unknown: $w" >&2; exit 2 ;;
  esac
done
