#!/bin/bash
# Join the shards of a shoal sweep: OUT_DIR/sweep.csv and the heatmap, the same files, byte
# for byte, as one `shoal sweep`. Exits non-zero, naming them, if shards are missing.
#
#   sbatch --dependency=afterok:<array job id> examples/slurm/merge.sbatch OUT_DIR
#SBATCH --job-name=shoal-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=shoal-merge-%j.out
set -euo pipefail
OUT=${1:?usage: sbatch merge.sbatch OUT_DIR}
SHOAL=${SHOAL:-shoal}
exec "$SHOAL" sweep merge "$OUT"
