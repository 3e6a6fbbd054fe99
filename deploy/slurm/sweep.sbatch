#!/usr/bin/env bash
# A PLAHX sweep as one Slurm allocation: the coordinator on the allocation's first node, one
# worker per node (srun), the sweep client beside the coordinator. The state directory and the
# results sit on the shared file system, so a resubmitted job resumes: the coordinator's
# journal and results.jsonl skip what is finished.
#
#   sbatch --nodes=4 deploy/slurm/sweep.sbatch experiments/npop-scaling.toml runs/npop
#
#SBATCH --job-name=plahx-sweep
#SBATCH --nodes=2
#SBATCH --ntasks-per-node=1
#SBATCH --exclusive
#SBATCH --time=12:00:00
#SBATCH --output=plahx-sweep-%j.log
set -euo pipefail

SPEC="${1:?usage: sbatch sweep.sbatch SPEC.toml OUT_DIR}"
OUT="${2:?usage: sbatch sweep.sbatch SPEC.toml OUT_DIR}"
PLAHX_PORT="${PLAHX_PORT:-50551}"
# Cores per worker: what Slurm gave each task.
THREADS="${SLURM_CPUS_ON_NODE:-1}"
mkdir -p "$OUT/state"
HEAD="$(scontrol show hostnames "$SLURM_JOB_NODELIST" | head -n 1)"
COORDINATOR="http://${HEAD}:${PLAHX_PORT}"

# The token: made once per output directory, readable by this user only.
TOKEN="$OUT/state/token"
if [ ! -s "$TOKEN" ]; then
  (umask 077 && head -c 32 /dev/urandom | od -An -tx1 | tr -d ' \n' > "$TOKEN" && echo >> "$TOKEN")
fi

# Sends SIGTERM to the step named NAME until its srun (PID) ends; a step still running after
# 30 s is cancelled outright. The step is found by name: step numbers follow the order in
# which the sruns reached slurmctld.
stop_step() {
  local name="$1" pid="$2" step="" _try _poll
  for _try in $(seq 1 15); do
    # A TERM that reaches a step before slurmstepd has started its tasks is lost, hence
    # the repeats; a step not yet registered gets its srun signalled.
    [ -n "$step" ] || step="$(squeue -h -s -j "$SLURM_JOB_ID" -o '%i %j' 2>/dev/null | awk -v n="$name" '$2 == n { print $1; exit }')"
    if [ -n "$step" ]; then scancel --signal=TERM "$step" 2>/dev/null || true; else kill "$pid" 2>/dev/null || true; fi
    for _poll in $(seq 1 20); do
      kill -0 "$pid" 2>/dev/null || { wait "$pid" 2>/dev/null || true; return 0; }
      sleep 0.1
    done
  done
  echo "step $name ignored SIGTERM for 30 s: cancelling it" >&2
  if [ -n "$step" ]; then scancel "$step" 2>/dev/null || true; else kill -9 "$pid" 2>/dev/null || true; fi
  wait "$pid" 2>/dev/null || true
}

# The ready file of an earlier allocation on this output directory must not count as this
# coordinator's.
rm -f "$OUT/state/ready"
srun --job-name=plahx-coordinator --nodes=1 --ntasks=1 --nodelist="$HEAD" --overlap \
  plahx coordinator --listen "0.0.0.0:${PLAHX_PORT}" --state-dir "$OUT/state" --token-file "$TOKEN" --ready-file "$OUT/state/ready" &
COORD_PID=$!
for _ in $(seq 1 300); do [ -s "$OUT/state/ready" ] && break; sleep 0.1; done

srun --job-name=plahx-workers --nodes="$SLURM_JOB_NUM_NODES" --ntasks-per-node=1 --overlap \
  plahx worker --coordinator "$COORDINATOR" --token-file "$TOKEN" --threads "$THREADS" --transport auto &
WORKERS_PID=$!

status=0
plahx sweep --spec "$SPEC" --out "$OUT" --cluster "$COORDINATOR" --token-file "$TOKEN" || status=$?
plahx report "$OUT" || true
# Stop the daemons with SIGTERM to their tasks, workers first: the coordinator removes its
# shared-memory files as it stops, once no worker holds them. (Killing an srun instead makes
# slurmstepd SIGKILL its tasks, and a killed coordinator leaves those files behind.)
stop_step plahx-workers "$WORKERS_PID"
stop_step plahx-coordinator "$COORD_PID"
exit "$status"
