#!/bin/bash
# One shard of a shoal sweep, as one task of a Slurm job array.
#
#   sbatch --array=0-3 examples/slurm/sweep.sbatch FILE OUT_DIR
#
# Task I of an array of N runs `shoal sweep FILE --shard I/N --out OUT_DIR` (the grid points k
# with k % N == I) and writes OUT_DIR/part-I.csv and part-I.json. rayon inside the task uses
# SLURM_CPUS_PER_TASK threads, not every core of the node. Join the parts with
# examples/slurm/merge.sbatch, or let examples/slurm/submit do both.
#SBATCH --job-name=shoal-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=shoal-sweep-%A_%a.out
set -euo pipefail
FILE=${1:?usage: sbatch --array=0-(N-1) sweep.sbatch FILE OUT_DIR}
OUT=${2:?usage: sbatch --array=0-(N-1) sweep.sbatch FILE OUT_DIR}
: "${SLURM_ARRAY_TASK_ID:?run this as a job array: sbatch --array=0-(N-1) ...}"
N=${SLURM_ARRAY_TASK_COUNT:-$((SLURM_ARRAY_TASK_MAX + 1))}
SHOAL=${SHOAL:-shoal}
exec "$SHOAL" sweep "$FILE" --shard "$SLURM_ARRAY_TASK_ID/$N" --out "$OUT" --no-figures
