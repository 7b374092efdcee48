#!/usr/bin/env bash
# What a two-thread step does beyond a one-thread one, in instructions: a count that the
# host's load does not move (callgrind; valgrind must be installed). Runs powdem-bench under
# callgrind with 1 thread and with 2 fixed threads (each thread counted apart) and prints
# per phase function (walk, particle finish, kick) the instructions of the timed steps and
# the two-thread total against the one-thread one. The waits are left out: callgrind runs
# one thread at a time, so a thread's spin on a flag (threads.hpp) and libgomp's barrier
# count whatever the other thread took, not what the engine does. (The spin's atomic loads
# and pauses, inlined from the standard headers, count as waits too.)
# Separating the engine's own spin from the function it is inlined into needs line
# information: give a build of the release flags with -g (the same code), e.g.
#   cmake -S . -B build/relg -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_FLAGS_RELEASE="-O3 -DNDEBUG -g"
#   cmake --build build/relg --target powdem-bench
# With a build without -g the spin stays inside its function (a warning says so).
# KEEP_DIR, if given, keeps the callgrind files (t1; t2-01 and t2-02, one per thread) for a
# look line by line: callgrind_annotate --auto=yes KEEP_DIR/t2-01 common/dem/src/forces.cpp
#   bench/split_instructions.sh [BUILD_DIR] [SCENE] [STEPS] [KEEP_DIR]
set -euo pipefail
build="${1:-build/release}"
scene="${2:-agglomerate}"
steps="${3:-200}"
bench="$build/bench/powdem-bench"
command -v valgrind > /dev/null || { echo "split_instructions.sh: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
if [ -n "${4:-}" ]; then
  out="$4"
  mkdir -p "$out"
else
  out=$(mktemp -d)
  trap 'rm -rf "$out"' EXIT
fi
valgrind --tool=callgrind --instr-atstart=no --callgrind-out-file="$out/t1" \
  "$bench" --scene "$scene" --threads 1 --thread-policy fixed --steps "$steps" > /dev/null 2>&1
valgrind --tool=callgrind --instr-atstart=no --separate-threads=yes --callgrind-out-file="$out/t2" \
  "$bench" --scene "$scene" --threads 2 --thread-policy fixed --steps "$steps" > /dev/null 2>&1
python3 - "$out" "$scene" "$steps" <<'PY'
import collections, glob, re, subprocess, sys
out, scene, steps = sys.argv[1], sys.argv[2], int(sys.argv[3])
phases = [("walk", "walk_pairs_"), ("particle finish", "ParticleFinish::run"), ("kick", "kick_drift"),
          ("pass (ghosts, copies)", "force_pass")]
lines_known = False
# Per phase, the instructions of the file at `path`, the waits apart.
def count(path):
    global lines_known
    text = subprocess.run(["callgrind_annotate", "--threshold=100", "--auto=no", path],
                          capture_output=True, text=True, check=True).stdout
    c, waits = collections.Counter(), 0
    for line in text.split("file:function", 1)[1].splitlines():
        m = re.match(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(\S*?):(.*)$", line)
        if not m:
            continue
        n, src, fn = int(m.group(1).replace(",", "")), m.group(2), m.group(3)
        if src != "???":
            lines_known = True
        # (the spin's atomic loads and pause are inlined from these headers; the few other
        # instructions from them, a flag's store and the fences, are a handful a step)
        if "libgomp" in line or src.endswith(("threads.hpp", "atomic_base.h", "atomic_wait.h", "xmmintrin.h")):
            waits += n
            continue
        head = fn.replace("(anonymous namespace)", "").split("<")[0].split("(")[0]
        for name, key in phases:
            if key in head:
                c[name] += n
                break
        else:
            c["other"] += n
    return c, waits
one, _ = count(f"{out}/t1")
per_thread = [count(p)[0] for p in sorted(glob.glob(f"{out}/t2-*"))]
two = sum(per_thread, collections.Counter())
print(f"{scene}: instructions of {steps} timed steps, 1 thread / 2 threads (sum of both; per thread)")
print("| phase | 1 thread | 2 threads | 2 / 1 | " + " | ".join(f"thread {t}" for t in range(len(per_thread))) + " |")
print("|---|---|---|---|" + "---|" * len(per_thread))
for name in [p[0] for p in phases] + ["other"]:
    a, b = one[name], two[name]
    ratio = f"{b / a:.3f}" if a else "-"
    print(f"| {name} | {a / 1e6:.2f}M | {b / 1e6:.2f}M | {ratio} | " + " | ".join(f"{c[name] / 1e6:.2f}M" for c in per_thread) + " |")
a, b = sum(one.values()), sum(two.values())
print(f"| all but the waits | {a / 1e6:.2f}M | {b / 1e6:.2f}M | {b / a:.3f} | " + " | ".join(
    f"{sum(c.values()) / 1e6:.2f}M" for c in per_thread) + " |")
print(f"two threads: {(b - a) / steps / 1e3:.0f}k instructions a step more than one ({100 * (b / a - 1):.1f} %); "
      f"a split that does only that much more work is at most {2 * a / b:.2f}x one thread")
if not lines_known:
    print("warning: no line information (a build without -g): the engine's spin is counted in its function")
PY
