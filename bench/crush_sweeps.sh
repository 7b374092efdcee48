#!/usr/bin/env bash
# The crushing sweeps quoted in docs/CRUSHING.md, docs/NUMERICS.md and docs/ANALYSIS.md, one
# `powdem sim` replica per row (replica 0 of a job with the given seed, default 20000-particle
# packing from the cache), one at a time on one thread. Prints one line per run.
#   bench/crush_sweeps.sh BUILD_DIR OUT_DIR SWEEP
# SWEEP:
#   quasi-static   rate sweep of the "Quasi-static proof" table (~3 min)
#   inertial       numerics.inertial_number = 0.003 table (~1 min)
#   aggregate10    10 nm aggregates, seeds 1-8, default rate and 1/4 rate (~2 min); then
#                  BUILD_DIR/bench/powdem-strength-probe [--burst] OUT_DIR/agg10-*/curve.csv
#                  gives the docs/ANALYSIS.md table
#   agglomerate10  10 nm agglomerate, loading rate against time step (docs/NUMERICS.md, ~4 min)
#   peak           peak then lower plateau, 500 (seeds 1-12) and 5000 particles (seeds 1-5)
#                  (docs/CRUSHING.md, ~4 min)
set -euo pipefail
build="${1:?build dir}"; out="${2:?output dir}"; sweep="${3:?sweep}"
powdem="$build/client/powdem"
mkdir -p "$out"
export OMP_NUM_THREADS=1

# run TAG BOND DIAMETER SEED STRAIN_MAX PARTICLES CRUSH_NUMERICS_JSON [NUMERICS_JSON]
run() {
  local tag=$1 bond=$2 d=$3 seed=$4 smax=$5 n=$6 crush_numerics=$7 numerics=${8:-"{}"}
  cat > "$out/$tag.json" <<EOF
{"test": "crush", "bond_state": "$bond", "diameter": $d, "particles": $n, "seed": $seed,
 "crush": {"strain_max": $smax, "numerics": $crush_numerics}, "numerics": $numerics}
EOF
  if ! "$powdem" sim "$out/$tag.json" --out "$out/$tag" > "$out/$tag.log" 2>&1; then
    echo "$tag FAILED: $(tail -1 "$out/$tag.log")"; return 0
  fi
  python3 - "$out/$tag" "$tag" <<'PY'
import csv, json, sys
d, tag = sys.argv[1], sys.argv[2]
r = json.load(open(d + "/result.json"))
c, q = r["crush"], r["quasi_static"]  # the test block, the quasi-static check (docs/FORMATS.md)
rows = list(csv.DictReader(open(d + "/curve.csv")))
e = [float(x["strain"]) for x in rows]; s = [float(x["stress"]) for x in rows]
# Peak then lower plateau (docs/CRUSHING.md): on the curve smoothed over +-5 points, the
# maximum before 0.15, the mean from the peak + 0.03 to the end below 0.9 of it, and the
# curve never back above 0.95 of it after the peak + 0.03.
ss = [sum(s[max(0, i - 5):i + 6]) / len(s[max(0, i - 5):i + 6]) for i in range(len(s))]
ip = max(range(len(ss)), key=lambda i: ss[i])
late = [ss[i] for i in range(len(ss)) if e[i] >= e[ip] + 0.03]
peak = e[ip] <= 0.15 and late and sum(late) / len(late) < 0.9 * ss[ip] and max(late) <= 0.95 * ss[ip]
tail = [ss[i] for i in range(len(ss)) if e[i] >= e[-1] - 0.01]
print("%s strength %.4g MPa at %.4f (max %.4g at %.4f) first_drop %d behaviour %s steps %d "
      "loading_rate %.3g inertial_number %.3g imbalance mean %.3f max %.3f energy_ratio_max %.3g "
      "end/max %.2f peak_then_lower %s" % (
      tag, c["strength"] * 1e-6, c["strain_at_strength"], c["max_stress"] * 1e-6, c["strain_at_max"],
      c["first_drop"], c["behaviour"], r["steps"], c["numerics_used"]["loading_rate"], q["inertial_number"],
      q["force_imbalance_mean"], q["force_imbalance_max"], q["energy_ratio_max"],
      sum(tail) / len(tail) / ss[ip], "yes" if peak else "no"))
PY
}

case "$sweep" in
  quasi-static)
    for lr in 5e-6 2e-5 8e-5 3.2e-4; do
      run "ag100-$lr" agglomerate 1e-7 3 0.12 500 "{\"loading_rate\": $lr}"
      run "agg100-$lr" aggregate 1e-7 3 0.12 500 "{\"loading_rate\": $lr}"
    done
    for lr in 1.25e-6 5e-6 2e-5 8e-5 3.2e-4; do run "ag1u-$lr" agglomerate 1e-6 3 0.12 500 "{\"loading_rate\": $lr}"; done
    for lr in 5e-6 2e-5; do run "agg100-seed2-$lr" aggregate 1e-7 2 0.12 500 "{\"loading_rate\": $lr}"; done ;;
  inertial)
    run I-ag10 agglomerate 1e-8 3 0.12 500 '{"inertial_number": 0.003}'
    run I-ag100 agglomerate 1e-7 3 0.12 500 '{"inertial_number": 0.003}'
    run I-ag1u agglomerate 1e-6 3 0.12 500 '{"inertial_number": 0.003}'
    run I-agg100 aggregate 1e-7 3 0.12 500 '{"inertial_number": 0.003}'
    run I-agg10 aggregate 1e-8 3 0.12 500 '{"inertial_number": 0.003}' ;;
  aggregate10)
    for seed in 1 2 3 4 5 6 7 8; do
      run "agg10-default-s$seed" aggregate 1e-8 "$seed" 0.1 500 '{}'
      run "agg10-slow-s$seed" aggregate 1e-8 "$seed" 0.1 500 '{"loading_rate": 5e-6}'
    done ;;
  agglomerate10)
    for seed in 1 2; do
      run "ag10-s$seed-default" agglomerate 1e-8 "$seed" 0.15 500 '{}'
      run "ag10-s$seed-rate4" agglomerate 1e-8 "$seed" 0.15 500 '{"loading_rate": 5e-6}'
      run "ag10-s$seed-dt4" agglomerate 1e-8 "$seed" 0.15 500 '{}' '{"dt_safety": 0.075}'
      run "ag10-s$seed-reference" agglomerate 1e-8 "$seed" 0.15 500 '{"loading_rate": 5e-6}' '{"dt_safety": 0.075}'
      run "ag10-s$seed-nodamp" agglomerate 1e-8 "$seed" 0.15 500 '{}' '{"damping": 0}'
      run "ag10-s$seed-nodamp-dt4" agglomerate 1e-8 "$seed" 0.15 500 '{}' '{"damping": 0, "dt_safety": 0.075}'
    done ;;
  peak)
    for seed in $(seq 1 12); do run "peak-500-s$seed" agglomerate 1e-7 "$seed" 0.2 500 '{}'; done
    for seed in 1 2 3 4 5; do run "peak-5000-s$seed" agglomerate 1e-7 "$seed" 0.2 5000 '{}'; done ;;
  *) echo "unknown sweep '$sweep' (quasi-static, inertial, aggregate10, agglomerate10, peak)" >&2; exit 2 ;;
esac
