#!/bin/bash
# A phase-diagram sweep of method (i) sharded over a SLURM job array (issue 17).
#
#   sbatch --array=1-8 validation/slurm/sweep.sbatch      # 8 shards of the grid below
#   flexovesicle sweep merge --out sweep.jsonl sweep.*.jsonl   # after they ended
#
# Each array task solves one contiguous block of the grid's solving order (flexovesicle
# reads SLURM_ARRAY_TASK_ID, _MIN and _COUNT, so no --shard is needed) and appends its
# points to its own file; a task that was killed resumes where it stopped when resubmitted
# (--resume keeps its finished points). Change the grid with the variables below or with
# `sbatch --export=ALL,AREA=...,VOLUME=...,FIELD=...`.
#SBATCH --job-name=fv-sweep
#SBATCH --cpus-per-task=1
#SBATCH --time=01:00:00
#SBATCH --output=fv-sweep.%A_%a.log

set -euo pipefail
AREA=${AREA:-1.0:1.6:0.05}
VOLUME=${VOLUME:-0.5:0.95:0.05}
FIELD=${FIELD:-0}
FV=${FV:-flexovesicle}
OUT=${OUT:-sweep}

exec "$FV" sweep --area "$AREA" --volume "$VOLUME" --field "$FIELD" \
    --resume --records "$OUT.$SLURM_ARRAY_TASK_ID.jsonl"
