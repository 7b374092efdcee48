#!/usr/bin/env python3
"""Rewrite an `x y z r` sample file with its particles in Morton (Z-curve) order of cells
2.2 r_max wide: the locality experiment of docs/BENCHMARKS.md ("Memory locality").
   bench/morton_order.py bench/lammps/agglomerate_5000.txt > morton_5000.txt
Comment lines are kept at the top; the particles are unchanged, only their order."""
import sys


def spread(v):
    """The 21 low bits of v, two zero bits between each."""
    out = 0
    for b in range(21):
        out |= ((v >> b) & 1) << (3 * b)
    return out


def main(path):
    comments, rows = [], []
    with open(path) as f:
        for line in f:
            (comments if line.lstrip().startswith("#") or not line.strip() else rows).append(line)
    p = [tuple(map(float, r.split()[:4])) for r in rows]
    cell = 2.2 * max(q[3] for q in p)
    lo = [min(q[k] for q in p) for k in range(3)]
    def key(q):
        c = [int((q[k] - lo[k]) / cell) for k in range(3)]
        return spread(c[0]) | (spread(c[1]) << 1) | (spread(c[2]) << 2)
    order = sorted(range(len(p)), key=lambda i: (key(p[i]), i))
    sys.stdout.writelines(comments + [rows[i] for i in order])


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: morton_order.py SAMPLE.txt > OUT.txt")
    main(sys.argv[1])
