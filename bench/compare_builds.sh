#!/usr/bin/env bash
# Two builds of powdem-bench alternated run by run (the host's speed drifts by tens of per
# cent within seconds: only neighbouring runs compare), on the agglomerate and aggregate
# scenes, powdem's own 5000-particle sample and the shared one (bench/lammps/), one and two
# threads (--thread-policy fixed). Prints a table of medians and of the median ratio of
# neighbouring runs (B / A).
#   bench/compare_builds.sh BUILD_A BUILD_B [REPEATS] [STEPS]
#   e.g. git worktree add ../main-ref main && (cd ../main-ref && cmake --preset release &&
#        cmake --build --preset release --target powdem-bench)
#        bench/compare_builds.sh ../main-ref/build/release build/release 5 1500
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
a="$1/bench/powdem-bench"; b="$2/bench/powdem-bench"
repeats="${3:-5}"; steps="${4:-1500}"
sample="$here/lammps/agglomerate_5000.txt"
raw=$(mktemp)
trap 'rm -f "$raw"' EXIT
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
"$here/host_check.sh" "$2"   # (the host's state: bench/host_check.sh)
for _ in $(seq "$repeats"); do
  for scene in agglomerate aggregate; do for src in own shared; do for t in 1 2; do for which in A B; do
    bench=$a; [ "$which" = B ] && bench=$b
    args=(); [ "$src" = shared ] && args=(--sample "$sample")
    out=$("$bench" --scene "$scene" --threads "$t" --thread-policy fixed --steps "$steps" "${args[@]}" --json)
    v=$(echo "$out" | python3 -c 'import json,sys; print(json.load(sys.stdin)["particle_steps_per_second"])')
    echo "$scene $src $t $which $v" >> "$raw"
  done; done; done; done
done
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
"$here/host_check.sh" "$2"
python3 - "$raw" <<'PY'
import collections, statistics, sys
d = collections.defaultdict(list)
for line in open(sys.argv[1]):
    scene, src, t, which, v = line.split()
    d[(scene, src, t, which)].append(float(v))
print("| scene | sample | threads | A (median) | B (median) | B / A (median of neighbouring runs) |")
print("|---|---|---|---|---|---|")
for scene in ("agglomerate", "aggregate"):
    for src in ("own", "shared"):
        for t in ("1", "2"):
            A, B = d[(scene, src, t, "A")], d[(scene, src, t, "B")]
            r = statistics.median(y / x for x, y in zip(A, B))
            print(f"| {scene} | {src} | {t} | {statistics.median(A):.3g} | {statistics.median(B):.3g} | {r:.2f} |")
PY
