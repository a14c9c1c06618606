#!/bin/bash
# The campaign's table, figures and report from every shard's runs, once
# the array is done: submitted with --dependency=afterok:<array job id>.
#SBATCH --job-name=tracker-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=%x-%j.out
set -euo pipefail
: "${OUT:?set OUT to the results folder}"
exec "${TRACKER:-tracker}" merge "$OUT" --quiet
