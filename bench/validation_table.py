#!/usr/bin/env python3
"""The validation campaign's table (docs/VALIDATION.md) from bench/validation.sh's folder.

    python3 bench/validation_table.py OUT_DIR > OUT_DIR/validation-table.md

Reads what powdem wrote: the Weibull numbers of every job from `powdem report`'s jobs.csv
and size-scaling.csv (OUT_DIR/report-NAME/), so the statistics are powdem's own
(common/analysis, docs/STATISTICS.md), and the per-replica headline fields (strength,
strain at strength, behaviour, fragments, D, Z) from the crush_replicas view of
OUT_DIR/validation.db (docs/DATABASE.md). Nothing is fitted here: this script only
compares, counts and formats. Each claim: the paper's statement, our number with its
95 % interval, and a verdict computed from the interval (never tuned).
"""
import csv
import json
import math
import os
import sqlite3
import statistics
import sys

out = sys.argv[1] if len(sys.argv) > 1 else "validation"


def read_csv(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def fnum(x):
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


reports = {s: read_csv(os.path.join(out, f"report-{s}", "jobs.csv")) for s in ("sizes", "mu0", "bridges", "5000")}
scaling = {s: read_csv(os.path.join(out, f"report-{s}", "size-scaling.csv")) for s in ("sizes", "mu0")}
db = sqlite3.connect(f"file:{os.path.join(out, 'validation.db')}?mode=ro", uri=True)


def replicas(job):
    rows = db.execute(
        "SELECT c.strength, c.strain_at_strength, c.behaviour, c.fragments, c.D, c.Z,"
        " json_extract(r.result, '$.quasi_static.ok'), json_extract(j.spec, '$.crush.strain_max')"
        " FROM crush_replicas c JOIN replicas r ON r.id = c.replica_id JOIN jobs j ON j.id = c.job_id"
        " WHERE c.job_id = ? AND c.state = 'done'", (job,)).fetchall()
    return [dict(strength=r[0], eps=r[1], behaviour=r[2], fragments=r[3], D=r[4], Z=r[5], qs=r[6], strain_max=r[7])
            for r in rows if r[6]]


def mpa(x):
    return f"{x * 1e-6:.3g}" if math.isfinite(x) else "-"


def ci_text(row, key, scale=1e-6, fmt="{:.3g}"):
    lo, hi = fnum(row[f"mle_{key}_ci_low" + ("_Pa" if key == "sigma0" else "")]), fnum(
        row[f"mle_{key}_ci_high" + ("_Pa" if key == "sigma0" else "")])
    v = fnum(row[f"mle_{key}" + ("_Pa" if key == "sigma0" else "")])
    return f"{fmt.format(v * scale)} [{fmt.format(lo * scale)}, {fmt.format(hi * scale)}]"


def by(rows, bond, d=None):
    sel = [r for r in rows if r["bond_state"] == bond and (d is None or abs(fnum(r["diameter_m"]) / d - 1) < 1e-6)]
    return sorted(sel, key=lambda r: fnum(r["diameter_m"]))


def nm(r):
    return f"{fnum(r['diameter_m']) * 1e9:.4g} nm"


lines = []
w = lines.append
w("| # | the paper says | powdem (500 particles unless stated; 95 % intervals) | verdict |")
w("|---|---|---|---|")

sizes = reports["sizes"]
# 1-2: agglomerate size exponent, with and without friction.
for key, label, paper, src in (("agglomerate, mu = 0.5", "mu = 0.5", 1.2, "sizes"), ("agglomerate, mu = 0", "mu = 0", 1.1, "mu0")):
    rows = [g for g in scaling.get(src, []) if g["group"] == key or g["group"].startswith(key + ",")]
    if not rows or not math.isfinite(fnum(rows[0]["exponent"])):
        w(f"| 1 | agglomerates ({label}): sigma_0 ~ (2R)^-n, n ~ {paper} | not run | - |")
        continue
    g = rows[0]
    n, lo, hi = fnum(g["exponent"]), fnum(g["exponent_ci_low"]), fnum(g["exponent_ci_high"])
    # The paper gives n to one decimal ("about 1.2"): it agrees when our interval meets
    # [paper - 0.05, paper + 0.05].
    verdict = "agrees (our interval meets the paper's value to its one decimal)" if lo <= paper + 0.05 and hi >= paper - 0.05 \
        else f"differs: our n is {n - paper:+.2f} from the paper's"
    w(f"| 1 | agglomerates ({label}): sigma_0 ~ (2R)^-n with n ~ {paper} (Section 4) | n = {n:.3g} [{lo:.3g}, {hi:.3g}] over "
      f"{g['jobs']} sizes (weighted fit, chi2/dof = {fnum(g['chi2']):.3g}/{g['dof']}); Rumpf's exponent from D, Z: "
      f"{fnum(g['rumpf_exponent']):.3g} | {verdict} |")

# 3: aggregates size-independent 100 nm - 1 um.
agg = by(sizes, "aggregate")
big = [r for r in agg if fnum(r["diameter_m"]) >= 1e-7 - 1e-12]
if big:
    s0 = [fnum(r["mle_sigma0_Pa"]) for r in big]
    lo = max(fnum(r["mle_sigma0_ci_low_Pa"]) for r in big)
    hi = min(fnum(r["mle_sigma0_ci_high_Pa"]) for r in big)
    overlap = lo <= hi
    spread = max(s0) / min(s0) - 1
    w("| 2 | aggregates: sigma_0 independent of size from 100 nm to 1 um (Fig. 7) | " +
      ", ".join(f"{nm(r)}: {ci_text(r, 'sigma0')} MPa" for r in big) +
      f" (max/min - 1 = {100 * spread:.0f} %) | " +
      ("agrees (all intervals overlap)" if overlap else f"differs: the intervals do not all overlap (spread {100 * spread:.0f} %)") + " |")

# 4: sigma_0 ~ sigma_b a*^2 (bridges study).
br = reports["bridges"]
if br:
    # sigma_b and a* of each job from its spec.
    pts = []
    for r in br:
        spec = json.loads(db.execute("SELECT spec FROM jobs WHERE id = ?", (int(r["job"]),)).fetchone()[0])
        m = spec.get("material", {})
        sb, a = m.get("sigma_b", 2e9), m.get("bond_radius", 0.3)
        pts.append((sb, a, r, fnum(r["mle_sigma0_Pa"]) / (sb * a * a)))
    ratios = [p[3] for p in pts]
    cv = statistics.pstdev(ratios) / statistics.mean(ratios)
    w("| 3 | aggregates: sigma_0 proportional to sigma_b a*^2 (Section 4) | sigma_0 / (sigma_b a*^2) = " +
      ", ".join(f"{p[3]:.3g} (sigma_b {p[0] * 1e-9:g} GPa, a* {p[1]:g})" for p in sorted(pts, key=lambda p: (p[1], p[0]))) +
      f"; spread (CV) {100 * cv:.0f} % | " +
      ("agrees (CV below 10 %)" if cv < 0.10 else f"partly: the ratio moves by {100 * cv:.0f} % (CV)") + " |")

# 5: aggregates stronger below ~20-50 nm.
a10, a100 = by(sizes, "aggregate", 1e-8), by(sizes, "aggregate", 1e-7)
if a10 and a100:
    r10, r100 = a10[0], a100[0]
    stronger = fnum(r10["mle_sigma0_ci_low_Pa"]) > fnum(r100["mle_sigma0_ci_high_Pa"])
    w(f"| 4 | aggregates become stronger below ~20-50 nm (transition 4 gamma / (sigma_b a*^2) ~ 22 nm) | "
      f"10 nm: {ci_text(r10, 'sigma0')} MPa; 100 nm: {ci_text(r100, 'sigma0')} MPa; ratio "
      f"{fnum(r10['mle_sigma0_Pa']) / fnum(r100['mle_sigma0_Pa']):.2f} | " +
      ("agrees (intervals separate)" if stronger else "differs: not stronger beyond the intervals") + " |")

# 6: behaviour classes and fragments of aggregates; first drop of plastic ones near 4-5 %.
parts = []
for r in agg:
    reps = replicas(int(r["job"]))
    if not reps:
        continue
    cls = {}
    for x in reps:
        cls[x["behaviour"]] = cls.get(x["behaviour"], 0) + 1
    fr = statistics.median([x["fragments"] for x in reps if x["fragments"] is not None] or [math.nan])
    plastic = [x["eps"] for x in reps if x["behaviour"] == "plastic"]
    e = f", first drop at {100 * statistics.median(plastic):.1f} % (median)" if plastic else ""
    parts.append(f"{nm(r)}: " + " / ".join(f"{v} {k}" for k, v in sorted(cls.items())) + f", median {fr:g} fragments{e}")
if parts:
    w("| 5 | aggregates brittle (2-3 fragments) at 100-1000 nm, plastic-like at 10-50 nm with the first drop near 4-5 % strain "
      "(Figs. 4-5) | " + "; ".join(parts) + " | see the counts: majority class per size |")

# 7: Weibull m rising as particles shrink, strongly for agglomerates.
for bond in ("agglomerate", "aggregate"):
    rows = by(sizes, bond)
    if len(rows) >= 2:
        small, large = rows[0], rows[-1]
        rises = fnum(small["mle_m_ci_low"]) > fnum(large["mle_m_ci_high"])
        w(f"| 6 | {bond}s: Weibull m rises as particles shrink" + (", strongly" if bond == "agglomerate" else "") +
          " (Fig. 6) | m (MLE) by size: " + ", ".join(f"{nm(r)}: {ci_text(r, 'm', 1, '{:.3g}')}" for r in rows) + " | " +
          ("agrees (smallest size's interval above the largest's)" if rises else "not shown: the intervals of the extreme sizes overlap or m falls") + " |")

# 8: internal density.
ag = by(sizes, "agglomerate")
if ag:
    w("| 7 | agglomerate internal density D from 0.61 (1 um) to 0.65 (10 nm); aggregates at a* = 0.3: D ~ 0.65 (Section 2.3) | "
      "agglomerates: " + ", ".join(f"{nm(r)}: {fnum(r['mean_D']):.3f}" for r in ag) + "; aggregates: " +
      ", ".join(f"{nm(r)}: {fnum(r['mean_D']):.3f}" for r in agg) + " (means over replicas) | compare: numbers beside the paper's |")

# 9: what sigma_0 measures when there is no peak.
parts = []
for r in ag:
    reps = replicas(int(r["job"]))
    if not reps:
        continue
    at_end = sum(1 for x in reps if x["eps"] >= 0.98 * x["strain_max"])
    parts.append(f"{nm(r)}: {at_end}/{len(reps)}")
# How sigma_0 of agglomerates depends on strain_max: the maximum stress up to 0.05 against
# the maximum up to 0.1, per replica, from the stored curves (median ratio per size).
dep = []
for r in ag:
    ratios = []
    for (text,) in db.execute("SELECT cv.csv FROM curves cv JOIN replicas r ON r.id = cv.replica_id"
                              " WHERE r.job_id = ? AND r.state = 'done'", (int(r["job"]),)):
        rows = list(csv.DictReader(text.splitlines()))
        full = max(float(x["stress"]) for x in rows)
        half = max((float(x["stress"]) for x in rows if float(x["strain"]) <= 0.05), default=math.nan)
        if full > 0:
            ratios.append(half / full)
    if ratios:
        dep.append(f"{nm(r)}: {statistics.median(ratios):.2f}")
if parts:
    w("| 8 | strength = the maximum crushing stress (Section 4) | agglomerate replicas whose maximum is at the end of the "
      "test (strain_max = 0.1, no peak: sigma_0 then measures the hardening up to strain_max): " + ", ".join(parts) +
      "; the maximum up to strain 0.05 over the maximum up to 0.1 (median over replicas): " + ", ".join(dep) +
      " | definition stated (docs/VALIDATION.md) |")

# 10: 5000-particle spot check.
big5 = reports["5000"]
if big5:
    parts = []
    for r in big5:
        d = fnum(r["diameter_m"])
        ref = by(sizes, r["bond_state"], d)
        parts.append(f"{r['bond_state']} {nm(r)}: {ci_text(r, 'sigma0')} MPa (500: {ci_text(ref[0], 'sigma0') if ref else '-'} MPa)")
    w("| 9 | 500 vs 5000 particles: the qualitative response is unchanged (Section 3) | " + "; ".join(parts) + " | see the numbers |")

print("\n".join(lines))
print()
print("Per condition (from the report pages' jobs.csv):")
print()
print("| study | condition | used | excluded (failed, not quasi-static) | sigma_0 MLE (MPa) [95 %] | m MLE [95 %] | m unbiased | A-D p | mean D | mean Z | behaviour | fragments | wall s |")
print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for s, rows in reports.items():
    for r in rows:
        cond = f"{r['bond_state']}, {nm(r)}, mu {fnum(r['mu']):g}"
        if s == "bridges":
            spec = json.loads(db.execute("SELECT spec FROM jobs WHERE id = ?", (int(r["job"]),)).fetchone()[0])
            m = spec.get("material", {})
            cond += f", sigma_b {m.get('sigma_b', 2e9) * 1e-9:g} GPa, a* {m.get('bond_radius', 0.3):g}"
        if s == "5000":
            cond += ", 5000 particles"
        print(f"| {s} | {cond} | {r['replicas_used']} | {r['excluded_failed']}, {r['excluded_not_quasi_static']} | "
              f"{ci_text(r, 'sigma0')} | {ci_text(r, 'm', 1)} | {fnum(r['mle_m_unbiased']):.3g} | {fnum(r['ad_p_value']):.2f} | "
              f"{fnum(r['mean_D']):.3f} | {fnum(r['mean_Z']):.2f} | {r['behaviours']} | {r['fragments']} | {fnum(r['wall_time_s']):.0f} |")
