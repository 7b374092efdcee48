#!/usr/bin/env bash
# Installs what is missing, builds, and runs the main job: a default crushing job
# (agglomerate of 100 nm particles) on the embedded local pool (a coordinator and two
# workers on this machine, database powdem.db in the current folder).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
"$root/deploy/setup.sh"
"$root/deploy/build.sh"
spec="${1:-$root/schemas/examples/crush-agglomerate-100nm.json}"
exec "$root/build/release/client/powdem" run "$spec" --workers "${POWDEM_WORKERS:-2}"
