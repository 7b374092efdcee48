#!/usr/bin/env python3
"""Paired comparison of the points of a numerics study (docs/NUMERICS.md, "Ensembles").

Every point of such a study crushes the same samples (one job seed, so replica i of each
point is cut from the same place of the same packing): the per-sample ratio of strengths
between a point and the baseline point of its group removes the sample-to-sample scatter
that dominates the Weibull intervals. For each point this prints powdem's own Weibull
numbers (`powdem study status --json`: MLE sigma_0 and m with their 95 % intervals, n used)
and, against the baseline, the geometric mean of the paired strength ratios with a seeded
bootstrap 95 % interval, and how many samples moved by more than 5 %.

Pairs use the replicas that are used in both points' fits (finished and quasi-static).
Nothing is fitted here that powdem does not fit itself; the ratios are plain arithmetic on
the strengths stored in the database.

    bench/ensemble_pairs.py POWDEM DB STUDY BASELINE_KEY BASELINE_VALUE
    e.g. bench/ensemble_pairs.py build/release/client/powdem ens.db numerics-damping-agglomerate numerics.damping 0.05
    bench/ensemble_pairs.py --pair DB_A JOB_A DB_B JOB_B
        one paired ratio, job A against job B, the two jobs in the same or different
        databases (points of different studies on the same samples: same job seed)
"""
import json
import math
import random
import sqlite3
import subprocess
import sys


def used_strengths(db, job):
    rows = db.execute(
        "SELECT idx, json_extract(result, '$.crush.strength'), json_extract(result, '$.quasi_static.ok'), "
        "json_extract(result, '$.steps'), wall_time FROM replicas WHERE job_id = ? AND state = 'done'", (job,))
    out, steps, wall = {}, [], 0.0
    for idx, strength, qs, st, w in rows:
        if st is not None:
            steps.append(st)
        wall += w or 0.0
        if strength is not None and qs in (1, True, 'true'):
            out[idx] = strength
    return out, (sorted(steps)[len(steps) // 2] if steps else None), wall


def bootstrap_ci(logs, seed=12345, n=10000):
    rng = random.Random(seed)
    k = len(logs)
    means = sorted(sum(rng.choice(logs) for _ in range(k)) / k for _ in range(n))
    return means[int(0.025 * n)], means[int(0.975 * n) - 1]


def fmt_ci(v, ci, scale=1.0, f="{:.3g}"):
    if v is None:
        return "-"
    s = f.format(v * scale)
    if ci and ci[0] is not None:
        s += " [" + f.format(ci[0] * scale) + ", " + f.format(ci[1] * scale) + "]"
    return s


def paired(mine, theirs):
    common = sorted(set(mine) & set(theirs))
    logs = [math.log(mine[i] / theirs[i]) for i in common]
    if len(logs) < 3:
        return "-", len(logs), "-"
    lo, hi = bootstrap_ci(logs)
    return (f"{math.exp(sum(logs) / len(logs)):.3f} [{math.exp(lo):.3f}, {math.exp(hi):.3f}]", len(logs),
            f"{sum(abs(x) > math.log(1.05) for x in logs)}/{len(logs)}")


def main():
    if len(sys.argv) == 6 and sys.argv[1] == "--pair":
        a, b = (sqlite3.connect(f"file:{f}?mode=ro", uri=True) for f in (sys.argv[2], sys.argv[4]))
        ratio, pairs, moved = paired(used_strengths(a, int(sys.argv[3]))[0], used_strengths(b, int(sys.argv[5]))[0])
        print(f"{sys.argv[2]} job {sys.argv[3]} / {sys.argv[4]} job {sys.argv[5]}: paired ratio {ratio}, "
              f"{pairs} pairs, {moved} moved > 5 %")
        return
    if len(sys.argv) != 6:
        sys.exit(__doc__)
    powdem, db_file, study, key, base_value = sys.argv[1:]
    status = json.loads(subprocess.run([powdem, "study", "status", study, "--db", db_file, "--json"],
                                       check=True, capture_output=True, text=True).stdout)
    db = sqlite3.connect(f"file:{db_file}?mode=ro", uri=True)
    points = status["points"]
    swept = [k for k in points[0] if k not in
             ("job", "state", "n", "excluded", "sigma0", "sigma0_ci", "m", "m_ci", "bond_state")] + ["bond_state"]
    swept = [k for k in dict.fromkeys(swept) if k in points[0]]
    if key not in swept:
        sys.exit(f"ensemble_pairs: {key} is not swept in study {study} (swept: {', '.join(swept)})")
    others = [k for k in swept if k != key]

    def group(p):
        return tuple(json.dumps(p[k]) for k in others)

    def same(v):
        return json.dumps(v) == json.dumps(json.loads(base_value)) if base_value[:1] in "0123456789-[{\"" \
            else v == base_value

    base = {}
    for p in points:
        if same(p[key]):
            base[group(p)] = p
    print(f"study {study}, database {db_file}; paired against {key} = {base_value}")
    print()
    print("| " + "".join(o + " | " for o in others) + f"{key} | n used | sigma_0 MLE (MPa) [95 %] | m MLE [95 %] "
          "| paired ratio to baseline [95 %] | pairs | samples moved > 5 % | median steps | sum of wall times (s) |")
    print("|" + "---|" * (len(others) + 9))
    for p in points:
        b = base.get(group(p))
        mine, steps, wall = used_strengths(db, p["job"])
        ratio, pairs, moved = "-", 0, "-"
        if b is not None and b["job"] != p["job"]:
            ratio, pairs, moved = paired(mine, used_strengths(db, b["job"])[0])
        elif b is not None:
            ratio = "baseline"
        cells = [json.dumps(p[k]) if not isinstance(p[k], str) else p[k] for k in others]
        print("| " + "".join(c + " | " for c in cells) + f"{p[key]} | {p['n']} | {fmt_ci(p['sigma0'], p['sigma0_ci'], 1e-6)} | "
              f"{fmt_ci(p['m'], p['m_ci'])} | {ratio} | {pairs} | {moved} | {steps} | {wall:.0f} |")


if __name__ == "__main__":
    main()
