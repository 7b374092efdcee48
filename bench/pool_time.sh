#!/usr/bin/env bash
# Time to a Weibull answer (docs/BENCHMARKS.md): the embedded pool (`powdem run`, WORKERS
# workers of one thread on this machine) runs REPLICAS replicas of the 500-particle 100 nm
# agglomerate (schemas/examples/crush-agglomerate-100nm.json) at the default preset, with
# the packing cache warm (a one-replica job first builds it, untimed: a machine builds each
# packing once). Then the same replicas' engine speed alone: `powdem sim --replica i` one
# after the other on an otherwise idle machine (REFERENCE of them, one thread).
# Prints: the pool's wall time, its crush-loop particle-steps per second (coordinator,
# preparation and scheduling included), the ratio to WORKERS x the one-thread figure of the
# same replicas run alone, and the scheduling efficiency sum(replica wall) / (WORKERS x wall).
# The replicas alone run both before and after the pool (the host's speed drifts by tens of
# per cent within minutes: one reference after the pool gave 0.87 and 1.05 in two runs ten
# minutes apart); the ratio uses the median of both sets, and each set's median is printed.
#   bench/pool_time.sh [BUILD_DIR] [REPLICAS] [WORKERS] [REFERENCE]
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
build=$(cd "${1:-$here/build/release}" && pwd)
replicas="${2:-100}"
workers="${3:-2}"
reference="${4:-5}"
powdem="$build/client/powdem"
tmp=$(mktemp -d "${TMPDIR:-/tmp}/powdem-pool-time.XXXXXX")
trap 'rm -rf "$tmp"' EXIT
export POWDEM_CACHE="$tmp/cache"
spec() { python3 - "$here/schemas/examples/crush-agglomerate-100nm.json" "$1" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); s["replicas"] = int(sys.argv[2]); s["name"] = "pool time"
print(json.dumps(s))
PY
}
spec 1 > "$tmp/warm.json"
spec "$replicas" > "$tmp/spec.json"
cd "$tmp"
"$powdem" run warm.json --workers 1 --db warm.db --out warm > /dev/null 2>&1
reference_runs() {  # $1: before or after
  for i in $(seq 0 $((reference - 1))); do
    OMP_NUM_THREADS=1 "$powdem" sim spec.json --replica "$i" --threads 1 --out "ref-$1-$i" > /dev/null 2>&1
  done
}
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
reference_runs before
t0=$(date +%s.%N)
"$powdem" run spec.json --workers "$workers" --threads 1 --db pool.db --out pool > pool.out 2> pool.err
t1=$(date +%s.%N)
echo "load average after the pool: $(cut -d' ' -f1-3 /proc/loadavg)"
reference_runs after
echo "load average after the reference runs: $(cut -d' ' -f1-3 /proc/loadavg)"
python3 - "$t0" "$t1" "$workers" "$reference" <<'PY'
import json, sqlite3, statistics, sys
t0, t1, workers, reference = float(sys.argv[1]), float(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
wall = t1 - t0
db = sqlite3.connect("file:pool.db?mode=ro", uri=True)
rows = db.execute("SELECT json_extract(result, '$.steps'), json_extract(result, '$.particles'), wall_time, "
                  "json_extract(result, '$.particle_steps_per_second') FROM replicas WHERE state = 'done'").fetchall()
failed = db.execute("SELECT COUNT(*) FROM replicas WHERE state != 'done'").fetchone()[0]
ps = sum(s * p for s, p, _, _ in rows)
busy = sum(w for _, _, w, _ in rows)
ref = {w: [json.load(open(f"ref-{w}-{i}/result.json")) for i in range(reference)] for w in ("before", "after")}
ref_pps = statistics.median([r["particle_steps_per_second"] for w in ref for r in ref[w]])
ref_wall = [r["wall_seconds"] for w in ref for r in ref[w]]
side = {w: statistics.median([r["particle_steps_per_second"] for r in ref[w]]) for w in ref}
print(f"{len(rows)} replicas done, {failed} not done, on {workers} workers of 1 thread: wall {wall:.1f} s")
print(f"pool: {ps:.3g} crush-loop particle-steps in {wall:.1f} s = {ps / wall:.3g} particle-steps/s")
print(f"alone (median of {reference} replicas before and {reference} after the pool, one thread): {ref_pps:.3g} "
      f"particle-steps/s (before {side['before']:.3g}, after {side['after']:.3g}; crush loop; replica wall "
      f"{statistics.median(ref_wall):.2f} s with preparation)")
print(f"pool / ({workers} x alone) = {ps / wall / (workers * ref_pps):.2f} (target >= 0.90)")
print(f"scheduling efficiency sum(replica wall) / ({workers} x wall) = {busy / (workers * wall):.2f}")
print(f"goal: {len(rows)} replicas in <= 180 s: {'met' if wall <= 180 and len(rows) == 100 else 'not met'}")
PY
