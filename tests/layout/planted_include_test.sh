#!/usr/bin/env bash
# The include check fails where it should: on a copy of the tree, each planted include that runs
# up or sideways is named by file and line, and the untouched copy passes.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
copy=$(mktemp -d)
trap 'rm -rf "$copy"' EXIT
(cd "$repo" && find station sim policy -type f \( -name '*.h' -o -name '*.cc' \) -print0 |
   xargs -0 cp --parents -t "$copy")
"$here/check_includes.sh" "$copy" >/dev/null || { echo "FAIL: the untouched copy does not pass"; exit 1; }

plant() {  # FILE INCLUDE: appends the include to FILE, expects the check to name it, removes it
  local file=$1 include=$2 out lines
  cp "$copy/$file" "$copy/$file.orig"
  printf '#include "%s"\n' "$include" >> "$copy/$file"
  lines=$(wc -l < "$copy/$file")
  if out=$("$here/check_includes.sh" "$copy" 2>&1); then
    echo "FAIL: $file including \"$include\" passed the check"; exit 1
  fi
  grep -q "^$file:$lines: includes \"$include\"" <<<"$out" ||
    { echo "FAIL: the check did not name $file:$lines:"; echo "$out"; exit 1; }
  mv "$copy/$file.orig" "$copy/$file"
  echo "caught: $file:$lines includes \"$include\""
}
plant station/store/index.cc live/session.h             # up: the store includes the live session
plant station/live/session.cc server/server.h           # up: the session includes the server
plant station/dds/bridge.cc bench/bench.h               # sideways: dds and bench share no line
plant sim/src/physics/world.cc sim/tasks/expert.h      # up, within sim
plant sim/include/sim/render/image.h sim/tasks/task.h   # sideways, between sim's rooms
plant sim/src/tasks/expert.cc policy/policy.h          # up: sim knows nothing of policy/
plant policy/src/models/model.cc trainer/tensors.h     # up, within policy/
"$here/check_includes.sh" "$copy" >/dev/null || { echo "FAIL: the copy does not pass once restored"; exit 1; }
echo "every planted include was caught"
