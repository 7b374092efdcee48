#!/usr/bin/env bash
# A one-node Slurm cluster on this host, from Debian's packages, running a powdem job:
#   1. installs slurm-wlm and munge if missing (apt-get),
#   2. starts munged, slurmctld and slurmd on this host, everything (keys, state, spool,
#      logs, sockets) in a temporary folder, on loopback, with a minimal slurm.conf naming
#      this host with its real CPUs and memory (`slurmd -C`),
#   3. starts powdemd on tcp://127.0.0.1:PORT with a temporary database,
#   4. sbatches deploy/slurm/powdem-workers.sbatch with 2 tasks (one worker each, --threads 1),
#   5. submits schemas/examples/crush-agglomerate-fast.json (4 replicas), waits for it,
#   6. shows that both workers ran replicas (`powdem workers`, and the database:
#      SELECT worker, COUNT(*) FROM replicas GROUP BY worker), fails otherwise,
#   7. tears everything down (scancel, then each daemon it started, by its pid).
# Run as root (slurmd starts job steps as the submitting user) on Debian 12:
#   deploy/slurm/one-node-cluster.sh [SPEC.json]
# POWDEM_BUILD: a build tree (default build/release) or an install prefix (PREFIX/bin);
# KEEP=1 keeps the temporary folder (logs, slurm.conf, database) for a look afterwards.
#
# How it maps to a real cluster (docs/DEPLOY.md, "Slurm"):
#   - the coordinator: one long-lived host the compute nodes reach (powdemd.service), on a
#     routable address, so with CURVE keys (--curve-key, --authorized): here it is this host
#     on tcp://127.0.0.1, which is loopback and needs none;
#   - munge and slurm.conf: the site's, already there; the same munge.key on every node;
#   - workers: `sbatch --partition=PART --nodes=N --ntasks-per-node=K --cpus-per-task=T
#     powdem-workers.sbatch tcp://COORD:5555` with POWDEM_KEY/POWDEM_SERVER_KEY exported:
#     one worker per task on the compute nodes, --threads = --cpus-per-task = T, and K x T
#     = the cores of a node; here 1 node, 2 tasks of 1 CPU on this 2-core host;
#   - users submit from anywhere with `powdem --server tcp://COORD:5555` and their key.
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
spec="${1:-$root/schemas/examples/crush-agglomerate-fast.json}"
build="${POWDEM_BUILD:-$root/build/release}"
start_time=$(date +%s)
say() { echo "one-node-cluster [+$(($(date +%s) - start_time))s]: $*"; }
exec 3>&2  # die() writes here, also from inside wait_for's silenced polls
die() { echo "one-node-cluster: FAIL: $*" >&3; exit 1; }

[ "$(id -u)" -eq 0 ] || die "run as root (slurmd must start job steps as the submitting user)"
exe() {  # a build tree (server/powdemd) or an install prefix (bin/powdemd)
  for p in "$build/$1/$2" "$build/bin/$2"; do [ -x "$p" ] && { echo "$p"; return; }; done
  die "$2 not found under $build (build it: cmake --build --preset release)"
}
powdemd="$(exe server powdemd)"; worker="$(exe worker powdem-worker)"; client="$(exe client powdem)"

# 1. Debian's packages, only when missing.
missing=()
for p in slurm-wlm munge sqlite3; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  say "installing ${missing[*]}"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

work="$(mktemp -d /tmp/powdem-slurm.XXXXXX)"
chmod 0755 "$work"  # munged refuses a socket folder others may write to
pids=()             # daemons this script started, stopped in reverse order
slurm_job=""
job_alive() { squeue -h -j "$slurm_job" -t PENDING,RUNNING,COMPLETING,SUSPENDED 2>/dev/null | grep -q .; }
teardown() {
  local rc=$?
  set +e
  if [ -n "$slurm_job" ]; then
    # SIGTERM to the workers: they stop taking work and exit; the batch script then ends.
    scancel --signal=TERM "$slurm_job" 2>/dev/null
    for _ in $(seq 60); do job_alive || break; sleep 0.5; done
    scancel "$slurm_job" 2>/dev/null
  fi
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do kill "${pids[i]}" 2>/dev/null; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$pid" 2>/dev/null
  done
  if [ "${KEEP:-0}" = 1 ] || [ $rc -ne 0 ]; then say "kept $work (logs: *.log, workers-*.out)"; else rm -rf "$work"; fi
  say "wall time $(($(date +%s) - start_time)) s"
  exit $rc
}
trap teardown EXIT
trap 'exit 130' INT TERM

free_port() {  # the first port from $1 up that nothing listens on (loopback only)
  local p=$1
  while (echo >"/dev/tcp/127.0.0.1/$p") 2>/dev/null; do p=$((p + 1)); done
  echo "$p"
}
wait_for() {  # wait_for SECONDS WHAT COMMAND...: polls COMMAND until it succeeds
  local t=$1 what=$2; shift 2
  for _ in $(seq $((t * 4))); do "$@" >/dev/null 2>&1 && return 0; sleep 0.25; done
  die "timed out after ${t}s waiting for $what"
}

# 2. munge (its own key and socket: the host's munge, if any, is left alone).
mkdir -p "$work/munge"
mungekey --create --keyfile="$work/munge/munge.key"
munged --force --socket="$work/munge/munge.socket" --key-file="$work/munge/munge.key" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" --seed-file="$work/munge/munged.seed"
wait_for 10 munged test -s "$work/munge/munged.pid"
pids+=("$(cat "$work/munge/munged.pid")")

# slurm.conf: this host, its real CPUs and memory, on loopback ports nothing else uses.
host="$(hostname -s)"
node="$(slurmd -C | head -1 | sed "s/^NodeName=[^ ]*/NodeName=$host/")"
ctl_port="$(free_port 16817)"; d_port="$(free_port $((ctl_port + 1)))"
mkdir -p "$work/state" "$work/spool"
cat >"$work/slurm.conf" <<EOF
# Minimal one-node cluster (deploy/slurm/one-node-cluster.sh). A real site's slurm.conf
# lists its compute nodes and partitions; powdem needs nothing special from it.
ClusterName=powdem-one-node
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$ctl_port
SlurmdPort=$d_port
SlurmUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$work/munge/munge.socket
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
MpiDefault=none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/backfill
ReturnToService=2
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=powdem Nodes=$host Default=YES MaxTime=60 State=UP
EOF
export SLURM_CONF="$work/slurm.conf"
say "slurm.conf: $node, ports $ctl_port/$d_port"
# Under nice, like the job steps slurmd forks: the machine is shared.
nice -n 10 slurmctld -D -c -f "$SLURM_CONF" >"$work/slurmctld.out" 2>&1 &
pids+=($!)
wait_for 30 slurmctld scontrol ping
nice -n 10 slurmd -D -f "$SLURM_CONF" >"$work/slurmd.out" 2>&1 &
pids+=($!)
node_idle() { sinfo -h -n "$host" -o %T | grep -qx idle; }
wait_for 60 "node $host idle" node_idle
say "Slurm up: $(sinfo -h -o '%P %D %T %c CPUs %m MB' | head -1)"

# 3. The coordinator, on loopback: no keys needed.
port="$(free_port 15555)"
endpoint="tcp://127.0.0.1:$port"
nice -n 10 "$powdemd" --bind "$endpoint" --db "$work/powdem.db" >"$work/powdemd.log" 2>&1 &
pids+=($!)
export POWDEM_SERVER="$endpoint"
wait_for 20 powdemd "$client" jobs
say "powdemd on $endpoint, database $work/powdem.db"

# 4. Two workers as a Slurm job: 2 tasks x 1 CPU on this node.
# The packing cache is the sbatch's default (node-local /tmp/powdem-cache-$USER): the first
# run on a host builds the 20000-particle packing (minutes), later runs reuse it.
slurm_job="$(POWDEM_BIN="$(dirname "$worker")" \
  sbatch --parsable --nodes=1 --ntasks=2 --ntasks-per-node=2 --cpus-per-task=1 --time=15 \
  --chdir="$work" --output="$work/workers-%j.out" "$root/deploy/slurm/powdem-workers.sbatch" "$endpoint")"
say "sbatch: job $slurm_job"
two_workers() {
  job_alive || die "Slurm job $slurm_job ended early: $(cat "$work"/workers-*.out 2>/dev/null)"
  [ "$("$client" workers --json | grep -o '"name"' | wc -l)" -ge 2 ]
}
wait_for 60 "two workers connected" two_workers
squeue -j "$slurm_job" -o '%.8i %.16j %.8T %.6D %.6C %R'

# 5. A small job.
job="$("$client" submit "$spec")"
say "submitted $(basename "$spec") as job $job"
"$client" wait "$job" --timeout 900 || die "job $job did not finish cleanly"

# 6. Both workers were used.
"$client" workers
"$client" results "$job"
say "replicas per worker (database):"
sqlite3 -header -column "$work/powdem.db" "SELECT worker, COUNT(*) AS replicas FROM replicas WHERE job_id = $job GROUP BY worker"
used="$(sqlite3 "$work/powdem.db" "SELECT COUNT(DISTINCT worker) FROM replicas WHERE job_id = $job AND state = 'done'")"
[ "$used" -eq 2 ] || die "expected replicas on 2 workers, got $used"
"$client" weibull "$job" || true
say "pass: job $job ran on both Slurm tasks"
