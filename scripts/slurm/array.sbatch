#!/bin/bash
# One shard of a campaign per array task: tracker batch --shard I/N, I the
# task's index and N = SHARDS (default: the array's size). Submit with
# scripts/slurm/submit.sh, or by hand:
#   sbatch --array=0-7 --export=ALL,CAMPAIGN=/data/campaign,OUT=/data/results,SHARDS=8 \
#     scripts/slurm/array.sbatch
# A task run again alone (--array=3) needs SHARDS, its array being of one.
# CAMPAIGN and OUT must be on storage every node sees. The first task to
# need the campaign's calibration makes it in $OUT/calibration/ and the
# others wait for it and use it (give CALIB=camera.yml to use one made
# before). TRACKER is the tracker binary (default: tracker on the PATH).
#SBATCH --job-name=tracker-shard
#SBATCH --cpus-per-task=1
#SBATCH --output=%x-%A_%a.out
set -euo pipefail
: "${CAMPAIGN:?set CAMPAIGN to the campaign folder or file}"
: "${OUT:?set OUT to the results folder}"
tracker=${TRACKER:-tracker}
calib=()
[ -n "${CALIB:-}" ] && calib=(--calib "$CALIB")
exec "$tracker" batch "$CAMPAIGN" --out "$OUT" "${calib[@]}" \
  --shard "${SLURM_ARRAY_TASK_ID}/${SHARDS:-$SLURM_ARRAY_TASK_COUNT}" \
  --jobs "${SLURM_CPUS_PER_TASK:-1}" --quiet
