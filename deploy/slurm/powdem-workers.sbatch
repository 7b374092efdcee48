#!/usr/bin/env bash
# powdem workers as a Slurm job: one worker per task, all connecting to one coordinator
# (docs/DEPLOY.md). Each task is one worker with --threads = --cpus-per-task OpenMP threads.
#   sbatch --nodes=8 deploy/slurm/powdem-workers.sbatch tcp://coordinator.example:5555
#   sbatch --nodes=2 --ntasks-per-node=4 --cpus-per-task=16 --partition=compute ... (4 workers a node)
# The coordinator runs elsewhere (powdemd.service on a host the compute nodes reach); on a
# non-loopback address it needs CURVE, so give each worker the pool's worker key and the
# coordinator's public key (a shared file system, readable by the job's user only):
#   POWDEM_KEY=~/.powdem/worker.key POWDEM_SERVER_KEY=~/.powdem/server.pub sbatch ...
# POWDEM_BIN: the folder holding powdem-worker (default: found on PATH, else /usr/local/bin).
# When the allocation ends, Slurm sends SIGTERM (see --signal below): every worker stops
# taking work and returns or finishes its replica; whatever is left is requeued by the
# coordinator when the workers' heartbeats stop. `scancel --signal=TERM JOB` does the same
# by hand.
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
export POWDEM_CACHE="${POWDEM_CACHE:-${TMPDIR:-/tmp}/powdem-cache-${USER:-${SLURM_JOB_USER:-$(id -un)}}}"
echo "powdem-workers: job $SLURM_JOB_ID, ${SLURM_NTASKS:-1} workers x $threads threads -> $server"
# srun forwards SIGTERM to each task; exec makes the worker the task itself. Since Slurm
# 22.05 srun does not inherit --cpus-per-task from sbatch: it is passed on explicitly. The
# name (host-job.task) tells the workers apart in `powdem workers` and in the database.
srun --kill-on-bad-exit=0 --cpus-per-task="$threads" bash -c \
  'exec "$0" --connect "$1" --threads "$2" --name "$(hostname)-$SLURM_JOB_ID.$SLURM_PROCID" "${@:3}"' \
  "$bin/powdem-worker" "$server" "$threads" "${curve[@]}"
