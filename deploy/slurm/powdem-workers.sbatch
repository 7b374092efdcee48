#!/usr/bin/env bash
# One powdem worker per node of a Slurm allocation, all connecting to one coordinator.
#   sbatch --nodes=8 deploy/slurm/powdem-workers.sbatch tcp://coordinator.example:5555
# The coordinator runs elsewhere (powdemd.service); on a non-loopback address it needs
# CURVE, so give each worker the shared worker key and the coordinator's public key:
#   POWDEM_KEY=~/.powdem/worker.key POWDEM_SERVER_KEY=~/.powdem/server.pub sbatch ...
# When the allocation ends, Slurm sends SIGTERM (see --signal below): every worker stops
# taking work and returns or finishes its replica; whatever is left is requeued by the
# coordinator when the workers' heartbeats stop.
#SBATCH --job-name=powdem-workers
#SBATCH --ntasks-per-node=1
#SBATCH --cpus-per-task=8
#SBATCH --time=12:00:00
#SBATCH --signal=TERM@300
#SBATCH --output=powdem-workers-%j.out
set -euo pipefail
server="${1:-${POWDEM_SERVER:?give the coordinator endpoint as argument or POWDEM_SERVER}}"
bin="${POWDEM_BIN:-$(dirname "$(command -v powdem-worker || echo /usr/local/bin/powdem-worker)")}"
threads="${SLURM_CPUS_PER_TASK:-1}"
curve=()
if [ -n "${POWDEM_KEY:-}" ]; then
  curve=(--key "$POWDEM_KEY" --server-key "${POWDEM_SERVER_KEY:?POWDEM_SERVER_KEY needed with POWDEM_KEY}")
fi
export OMP_NUM_THREADS="$threads"
# Node-local packing cache (fast disk, reused by every replica of this node).
export POWDEM_CACHE="${POWDEM_CACHE:-${TMPDIR:-/tmp}/powdem-cache-$USER}"
# srun forwards SIGTERM to each task; exec makes the worker the task itself.
srun --kill-on-bad-exit=0 bash -c \
  'exec "$0" --connect "$1" --threads "$2" --name "$(hostname)-$SLURM_JOB_ID" "${@:3}"' \
  "$bin/powdem-worker" "$server" "$threads" "${curve[@]}"
