#!/bin/bash
# The compositional experiment of policy/RESULTS.md: state-mode single-step demonstrations of the
# four scenes of the paper's table, then every method trained on them. Safe to run again after an
# interruption: a finished data folder carries `.done` (an unfinished one goes on with `station
# demos --resume`), and training goes on from its checkpoint with --resume.
#
#   STATION=build/station/station policy/experiments/compositional.sh data
#   STATION=... policy/experiments/compositional.sh train "tra lcbc gcbc grif awr" "0"
#   STATION=... policy/experiments/compositional.sh eval "tra" 20
#   STATION=... policy/experiments/compositional.sh eval "lcbc gcbc grif awr" 20
#   STATION=... policy/experiments/compositional.sh table
#
# DATA (default /work/data) holds the demonstrations, RUNS (default /work/runs/compositional) the
# checkpoints, their logs and the evaluation runs (eval-SCENE-METHODS, and the table of them all in
# eval-compositional); SCENES (default all four) narrows the scenes.
set -euo pipefail

STATION=${STATION:?set STATION to the station binary}
# ARM_STARTS=P: demonstrations whose arm starts away from home with probability P (station demos
# --arm-starts), in data folders and a RUNS of their own (tagged -armP)
ARM_STARTS=${ARM_STARTS:-0}
# STAGING=expert: staged starts set up by the expert doing the staged tasks (station demos
# --staged-by-expert) rather than by placing their objects, in folders and a RUNS tagged -sbe
STAGING=${STAGING:-placed}
TAG=""
[ "$ARM_STARTS" != 0 ] && TAG="-arm$ARM_STARTS"
STAGING_FLAGS=()
if [ "$STAGING" = expert ]; then
  TAG="$TAG-sbe"
  STAGING_FLAGS=(--staged-by-expert)
fi
# PLACEMENT=random: the expert puts things down at spots drawn from the seed (station demos
# --random-placement) rather than at the clearest, in folders and a RUNS tagged -rp
PLACEMENT=${PLACEMENT:-clearest}
if [ "$PLACEMENT" = random ]; then
  TAG="$TAG-rp"
  STAGING_FLAGS+=(--random-placement)
fi
DATA=${DATA:-/work/data}
RUNS=${RUNS:-/work/runs/compositional$TAG}
read -ra SCENES <<< "${SCENES:-drawer semantic_generalization dependency task_generalization}"
STEPS=${STEPS:-20000}
# DATA_SETS: the data folders a scene trains on, each named DATA/SCENE-SET (e.g. add
# "state-arm0.5-clean state-arm0.5-noised" for a data-size ablation, with a RUNS of its own)
read -ra DATA_SETS <<< "${DATA_SETS:-state$TAG-clean state$TAG-noised}"
# THREADS (default 2): torch threads of each training run; 1 where other jobs share the cores
# (two threads beside a busy core ran 50 times slower here)
# TRAIN_FLAGS: more `station train` flags for an ablation (e.g. "--alpha 20"), with a RUNS of its own
read -ra TRAIN_FLAGS <<< "${TRAIN_FLAGS:-}"
mkdir -p "$DATA" "$RUNS"

# clean and DART-noised demonstrations per task: every task from seeds of its own (--seed-stride)
# and staged starts where the scene draws them, so layouts do not repeat across tasks
# PER_TASK="CLEAN NOISED": demonstrations a task in every scene, in place of the counts below
per_task() {
  [ -n "${PER_TASK:-}" ] && { echo "$PER_TASK"; return; }
  case "$1" in
    task_generalization) echo "300 100" ;;  # 14 tasks
    *) echo "600 200" ;;
  esac
}

demos() {  # folder scene episodes-per-task seed-start [flags]
  local out=$DATA/$1 scene=$2 n=$3 start=$4
  shift 4
  [ -f "$out/.done" ] && return 0
  echo "demos $out ($scene, $n a task)"
  "$STATION" demos --scene "$scene" --tasks training --episodes-per-task "$n" \
    --seed-start "$start" --seed-stride 100000 --staged-starts "${STAGING_FLAGS[@]}" --no-frames --workers 2 "$@" \
    --resume --out "$out" >> "$out.log" 2>&1
  touch "$out/.done"
}

# NOISED=0: the clean demonstrations only
NOISED=${NOISED:-1}
data() {
  for scene in "${SCENES[@]}"; do
    read -r clean noised <<< "$(per_task "$scene")"
    demos "$scene-state$TAG-clean" "$scene" "$clean" 2000000 --arm-starts "$ARM_STARTS"
    [ "$NOISED" = 0 ] && continue
    demos "$scene-state$TAG-noised" "$scene" "$noised" 5000000 --noise 0.01 --arm-starts "$ARM_STARTS"
  done
}

checkpoint() { echo "$RUNS/$1-$2-s$3.pt"; }  # method scene seed

train_one() {  # method scene seed
  local out
  out=$(checkpoint "$1" "$2" "$3")
  [ -f "$out.done" ] && return 0
  local resume=()
  [ -f "$out" ] && resume=(--resume)
  local folders=()
  for set in "${DATA_SETS[@]}"; do folders+=("$DATA/$2-$set"); done
  echo "train $out"
  "$STATION" train --method "$1" --data "$(IFS=,; echo "${folders[*]}")" \
    --steps "$STEPS" --lr-schedule cosine --holdout 0.05 --head-features --seed "$3" \
    --threads "${THREADS:-2}" --checkpoint-every 1000 "${TRAIN_FLAGS[@]}" "${resume[@]}" --out "$out" >> "$out.log" 2>&1
  touch "$out.done"
}

train() {  # "methods" "seeds"
  for seed in $2; do
    for method in $1; do
      for scene in "${SCENES[@]}"; do train_one "$method" "$scene" "$seed"; done
    done
  done
}

# A run per scene and group of methods, eval-SCENE-M1+M2 (resumed if begun): the methods of one
# run share the scripted expert's goal states, computed once a task and seed
evaluate() {  # "methods" seeds-per-task
  local name=${1// /+}
  for scene in "${SCENES[@]}"; do
    local out=$RUNS/eval-$scene-$name policies=()
    for method in $1; do policies+=(--policy "$(checkpoint "$method" "$scene" 0)"); done
    if [ -f "$out/run.json" ]; then
      "$STATION" eval --out "$out" --resume --workers 2 --video policy
    else
      "$STATION" eval --suite compositional "${policies[@]}" --conditioning both \
        --seeds "1000-$((1000 + $2 - 1))" --workers 2 --video policy --out "$out"
    fi
  done
}

table() {  # every eval run of RUNS in one table, eval-compositional
  local runs=()
  for out in "$RUNS"/eval-*/; do
    [ -f "$out/run.json" ] && runs+=(--run "${out%/}")
  done
  "$STATION" eval-table "${runs[@]}" --out "$RUNS/eval-compositional"
}

case "${1:-}" in
  data) data ;;
  train) train "${2:-tra lcbc gcbc grif awr}" "${3:-0}" ;;
  eval) evaluate "${2:-tra lcbc gcbc grif awr}" "${3:-20}" ;;
  table) table ;;
  *) echo "usage: $0 data | train \"METHODS\" \"SEEDS\" | eval \"METHODS\" SEEDS_PER_TASK | table" >&2; exit 2 ;;
esac
