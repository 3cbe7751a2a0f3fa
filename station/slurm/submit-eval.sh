#!/bin/bash
# A `station eval` run as SHARDS tasks of a Slurm job array, and the merge of their tables into
# OUT/merged once every shard has succeeded:
#
#   station/slurm/submit-eval.sh SHARDS OUT [station eval flags...]
#
# e.g. submit-eval.sh 8 /shared/runs/eval1 --suite compositional --policy /shared/tra.pt
# --policy /shared/gcbc.pt --seeds 1000-1019. OUT must be on a filesystem that every node sees;
# STATION (default: `station` on PATH) is the binary they run and RUN_ID (default: eval and the
# UTC time) the run's id. sbatch's own variables choose the rest: SBATCH_PARTITION,
# SBATCH_TIMELIMIT, and --cpus-per-task as workers per shard (SBATCH_CPUS_PER_TASK is not one of
# them: pass CPUS=N). Prints the job ids: "array J merge M".
set -euo pipefail

usage="usage: submit-eval.sh SHARDS OUT [station eval flags...]"
shards=${1:?$usage}
out=${2:?$usage}
shift 2
if ! [[ $shards =~ ^[1-9][0-9]*$ ]]; then
  echo "submit-eval.sh: SHARDS must be a whole number from 1, got '$shards'" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
station=${STATION:-$(command -v station || true)}
if [ -z "$station" ] || [ ! -x "$station" ]; then
  echo "submit-eval.sh: no station binary (set STATION, or put station on PATH)" >&2
  exit 2
fi
run_id=${RUN_ID:-eval$(date -u +%Y%m%dT%H%M%S)}
cpus=${CPUS:-1}
mkdir -p "$out/slurm"
out=$(cd "$out" && pwd)

array=$(sbatch --parsable --array="0-$((shards - 1))" --cpus-per-task="$cpus" \
  --output="$out/slurm/shard-%a.log" "$here/eval.sbatch" "$station" "$out" "$run_id" "$shards" "$@")
array=${array%%;*}
dirs=()
for ((i = 0; i < shards; ++i)); do dirs+=("$out/shard-$i"); done
merge=$(sbatch --parsable --dependency="afterok:$array" --job-name=tra-eval-merge \
  --output="$out/slurm/merge.log" \
  --wrap "$(printf '%q ' "$station" eval merge "${dirs[@]}" --out "$out/merged")")
echo "array ${array} merge ${merge%%;*}"
