#!/usr/bin/env bash
# Submits a campaign to Slurm: a job array of SHARDS shards (tracker batch
# --shard), and the merge as a job that starts only when every shard has
# succeeded. Prints the two job ids.
#   scripts/slurm/submit.sh CAMPAIGN OUT [SHARDS] [sbatch options...]
# A shard that failed or was cancelled is run again alone with
#   sbatch --array=I --export=ALL,CAMPAIGN=...,OUT=...,SHARDS=N scripts/slurm/array.sbatch
# (its finished runs are kept), then tracker merge OUT.
set -euo pipefail
if [ $# -lt 2 ]; then
  sed -n '2,8p' "$0" >&2
  exit 2
fi
campaign=$1 out=$2 shards=${3:-8}
shift $(( $# < 3 ? $# : 3 ))
here=$(cd "$(dirname "$0")" && pwd)
export CAMPAIGN=$campaign OUT=$out SHARDS=$shards
array=$(sbatch --parsable --array="0-$((shards - 1))" --export=ALL "$@" "$here/array.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable --dependency="afterok:$array" --export=ALL "$@" "$here/merge.sbatch")
echo "array $array"
echo "merge ${merge%%;*}"
