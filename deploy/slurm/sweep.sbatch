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

srun --nodes=1 --ntasks=1 --nodelist="$HEAD" --overlap \
  plahx coordinator --listen "0.0.0.0:${PLAHX_PORT}" --state-dir "$OUT/state" --token-file "$TOKEN" --ready-file "$OUT/state/ready" &
COORD_PID=$!
for _ in $(seq 1 300); do [ -s "$OUT/state/ready" ] && break; sleep 0.1; done

srun --nodes="$SLURM_JOB_NUM_NODES" --ntasks-per-node=1 --overlap \
  plahx worker --coordinator "$COORDINATOR" --token-file "$TOKEN" --threads "$THREADS" --transport auto &
WORKERS_PID=$!

status=0
plahx sweep --spec "$SPEC" --out "$OUT" --cluster "$COORDINATOR" --token-file "$TOKEN" || status=$?
plahx report "$OUT" || true
# Stop the daemons with SIGTERM to their tasks, workers first: the coordinator removes its
# shared-memory files as it stops, once no worker holds them. (Killing an srun instead makes
# slurmstepd SIGKILL its tasks, and a killed coordinator leaves those files behind.) The
# coordinator's srun is this allocation's step 0, the workers' step 1.
scancel --signal=TERM "${SLURM_JOB_ID}.1" 2>/dev/null || kill "$WORKERS_PID" 2>/dev/null || true
wait "$WORKERS_PID" 2>/dev/null || true
scancel --signal=TERM "${SLURM_JOB_ID}.0" 2>/dev/null || kill "$COORD_PID" 2>/dev/null || true
wait || true
exit "$status"
