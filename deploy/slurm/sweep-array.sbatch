#!/usr/bin/env bash
# A PLAHX sweep as a Slurm job array: element K of N runs shard K/N of the spec's jobs on a
# single-machine cluster of its own (coordinator + one worker per core on its node) and writes
# OUT/results.K-of-N.jsonl on the shared file system. `plahx report OUT` reads every shard.
# A failed or cancelled element is resubmitted with the same index and skips what it finished.
#
#   sbatch --array=0-15 deploy/slurm/sweep-array.sbatch experiments/npop-scaling.toml runs/npop
#   plahx report runs/npop          # after the array (or: sbatch --dependency=afterany:JOBID)
#
#SBATCH --job-name=plahx-sweep-array
#SBATCH --array=0-7
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=2
#SBATCH --time=04:00:00
#SBATCH --output=plahx-sweep-%A_%a.log
set -euo pipefail

SPEC="${1:?usage: sbatch --array=0-N sweep-array.sbatch SPEC.toml OUT_DIR}"
OUT="${2:?usage: sbatch --array=0-N sweep-array.sbatch SPEC.toml OUT_DIR}"
SHARD="${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}"
WORKERS="${SLURM_CPUS_PER_TASK:-1}"

plahx sweep --spec "$SPEC" --out "$OUT" --workers "$WORKERS" --shard "$SHARD"
