#!/bin/bash
# One shard of a `station eval` run, as one task of a Slurm job array (submit-eval.sh submits the
# array and the merge that waits for it):
#
#   sbatch --array=0-2 eval.sbatch STATION OUT RUN_ID SHARDS [station eval flags...]
#
# Task I runs shard I of SHARDS into OUT/shard-I. A shard folder that holds a run already is
# resumed, so `sbatch --array=1 eval.sbatch ...` with the same arguments reruns a killed shard
# alone. The shard's workers are the task's CPUs.
#SBATCH --job-name=tra-eval
#SBATCH --cpus-per-task=1
set -euo pipefail

if [ $# -lt 4 ]; then
  echo "usage: sbatch --array=0-N eval.sbatch STATION OUT RUN_ID SHARDS [station eval flags...]" >&2
  exit 2
fi
station=$1 out=$2 run_id=$3 shards=$4
shift 4
shard=${SLURM_ARRAY_TASK_ID:?run this as a job array: sbatch --array=0-N eval.sbatch ...}
dir=$out/shard-$shard
workers=${SLURM_CPUS_PER_TASK:-1}

if [ -f "$dir/run.json" ]; then
  exec "$station" eval --out "$dir" --resume --workers "$workers"
fi
exec "$station" eval "$@" --shard "$shard/$shards" --run-id "$run_id" --workers "$workers" --out "$dir"
