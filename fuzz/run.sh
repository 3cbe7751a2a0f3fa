#!/usr/bin/env bash
# Builds the fuzz targets with clang (in BUILD, default build-fuzz) and runs each for SECONDS,
# from the seeds plus what earlier runs kept (BUILD/corpus); prints the inputs each ran and fails
# on a crash, a leak, a hang or a UBSan report (the input is kept in BUILD/findings).
#   fuzz/run.sh 15        # the bounded run of `make test`
#   fuzz/run.sh 600       # `make fuzz`
# RUNS=N runs each target for N inputs instead (SECONDS then bounds nothing but is still read);
# TARGETS="a b" runs only those.
set -euo pipefail
seconds=${1:?usage: fuzz/run.sh SECONDS}
here=$(cd "$(dirname "$0")" && pwd)
build=${BUILD:-$here/../build-fuzz}
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S "$here" -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo "${launcher[@]}" >/dev/null
cmake --build "$build" -j "$(nproc)" >/dev/null
mkdir -p "$build/findings"
total=0
targets=${TARGETS:-http_request_fuzz ws_command_fuzz policy_serve_request_fuzz remote_answer_fuzz}
if [ -n "${RUNS:-}" ]; then bound=(-runs="$RUNS"); else bound=(-max_total_time="$seconds"); fi
for target in $targets; do
  case $target in
    http_request_fuzz) seeds=$here/seeds/http max_len=40000 ;;  # past the 32 KiB read buffer
    ws_command_fuzz) seeds=$here/seeds/ws max_len=20000 ;;
    policy_serve_request_fuzz) seeds=$here/seeds/policy_serve max_len=40000 ;;
    remote_answer_fuzz) seeds=$here/seeds/answer max_len=20000 ;;
    *) echo "fuzz/run.sh: no target $target"; exit 2 ;;
  esac
  corpus=$build/corpus/$target
  mkdir -p "$corpus"
  log=$build/$target.log
  start=$(date +%s)
  if ! "$build/$target" "$corpus" "$seeds" "${bound[@]}" -timeout=5 -rss_limit_mb=2048 \
      -max_len="$max_len" -print_final_stats=1 -artifact_prefix="$build/findings/$target-" >"$log" 2>&1; then
    echo "$target: FAILED (see $log and $build/findings)"
    tail -40 "$log"
    exit 1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  echo "$target: $runs inputs in $(( $(date +%s) - start )) s, no crash, leak or hang"
  total=$((total + runs))
done
echo "fuzzing: $total inputs in all"
