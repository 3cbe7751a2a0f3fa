#!/usr/bin/env bash
# Checks that every project include in station/, policy/ and sim/ runs down the map of rooms:
# a file may include its own room and the rooms its room's line names, and theirs in turn.
# Usage: check_includes.sh [ROOT [MAP]]   (defaults: the repository, tests/layout/rooms.map)
# Prints one line per include that runs up or sideways and exits 1; prints a summary and exits 0
# when there is none. Tests (test/ folders, tests/, fuzz/) may include any room.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "${1:-$here/../..}" && pwd)
map=${2:-$here/rooms.map}
[[ -r $map ]] || { echo "check_includes: no map at '$map'" >&2; exit 2; }

declare -A below=()   # room -> the rooms its map line names
while IFS= read -r line; do
  line=${line%%#*}
  [[ $line =~ ^[[:space:]]*$ ]] && continue
  if [[ ! $line =~ ^[[:space:]]*([a-z_/]+):(.*)$ ]]; then
    echo "check_includes: $map: not 'room: rooms below it': '$line'" >&2; exit 2
  fi
  below[${BASH_REMATCH[1]}]=$(echo ${BASH_REMATCH[2]})
done < "$map"

# the rooms a room may include: itself and, transitively, every room below it
declare -A allowed=()
closure() {
  local room=$1 seen=" $1 " queue=($1) next
  while ((${#queue[@]})); do
    next=${queue[0]}; queue=("${queue[@]:1}")
    for r in ${below[$next]:-}; do
      [[ $seen == *" $r "* ]] && continue
      [[ $r == "$room" ]] && { echo "check_includes: $map: room '$room' lies below itself" >&2; exit 2; }
      seen+="$r "; queue+=("$r")
    done
  done
  allowed[$room]=$seen
}
for room in "${!below[@]}"; do
  for r in ${below[$room]}; do
    [[ -v below[$r] ]] || { echo "check_includes: $map: room '$room' names '$r', which has no line" >&2; exit 2; }
  done
  closure "$room"
done

# The room a file lives in, into `found`: empty for tests, which may include anything, and "?"
# for a file of no room. (These two set a variable rather than print, so that the check runs
# without a process per include.)
room_of_file() {
  local rel=$1 rest
  found=
  case $rel in
    */test/*|tests/*|fuzz/*) ;;
    station/*/*) rest=${rel#station/}; found=station/${rest%%/*} ;;
    sim/include/sim/*/*) rest=${rel#sim/include/sim/}; found=sim/${rest%%/*} ;;
    sim/src/*/*) rest=${rel#sim/src/}; found=sim/${rest%%/*} ;;
    policy/src/*/*) rest=${rel#policy/src/}; found=policy/${rest%%/*} ;;
    policy/include/policy/*) found=policy ;;
    *) found="?" ;;
  esac
}

# The room an include names as the file's include path finds it, into `found`: empty for what is
# not ours (the standard library, generated headers).
room_of_include() {
  local rel=$1 name=$2 first=${2%%/*} dir=${1%/*} rest
  found=
  if [[ -e $root/$dir/$name ]]; then room_of_file "$dir/$name"; return; fi
  case $name in
    sim/*/*) rest=${name#sim/}; found=sim/${rest%%/*}; return ;;
    policy/*) found=policy; return ;;
  esac
  case $rel in
    station/*) [[ -d $root/station/$first && $name == */* ]] && found=station/$first ;;
    sim/*) [[ -d $root/sim/src/$first && $name == */* ]] && found=sim/$first ;;
    policy/*) [[ -d $root/policy/src/$first && $name == */* ]] && found=policy/$first ;;
  esac
  return 0
}

failures=0 files=0 includes=0
while IFS= read -r rel; do
  room_of_file "$rel"
  room=$found
  [[ -z $room ]] && continue
  if [[ $room == "?" || ! -v below[$room] ]]; then
    echo "$rel: its room '${room}' has no line in $map"; failures=$((failures + 1)); continue
  fi
  files=$((files + 1))
  while IFS=: read -r lineno name; do
    includes=$((includes + 1))
    room_of_include "$rel" "$name"
    target=$found
    [[ -z $target || $target == "$room" ]] && continue
    if [[ ${allowed[$room]} != *" $target "* ]]; then
      echo "$rel:$lineno: includes \"$name\" of $target, which does not lie below $room (it may include: ${below[$room]:-nothing})"
      failures=$((failures + 1))
    fi
  done < <(grep -n '^[[:space:]]*#[[:space:]]*include[[:space:]]*"' "$root/$rel" | sed -E 's/^([0-9]+):.*"([^"]+)".*/\1:\2/')
done < <(cd "$root" && find station sim policy -type f \( -name '*.h' -o -name '*.cc' \) 2>/dev/null | sort)

if ((failures)); then
  echo "check_includes: $failures include(s) run against $map" >&2
  exit 1
fi
echo "check_includes: $includes includes of $files files run down $map"
