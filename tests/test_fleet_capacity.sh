#!/usr/bin/env bash
# test_fleet_capacity.sh: bench/fleet-capacity still measures what docs/fleet.md says it does:
# two fake robots (dfq-bench-fleet, which announces the maze's task as a world would) flood a
# trainer for two seconds, the trainer stores every acknowledged transition (dfq-log check: one
# contiguous run, nothing missing) and trains nothing (0 updates: the fake episode never ends
# nor starts again).
#
#   test_fleet_capacity.sh BUILD_DIR
set -euo pipefail
build=$1
root=$(cd "$(dirname "$0")/.." && pwd)
out=$("$root/bench/fleet-capacity" --build "$build" --seconds 2 2 2>&1) || { echo "$out"; echo "FAIL: fleet-capacity failed" >&2; exit 1; }
echo "$out"
total=$(sed -n 's/^total \([0-9]*\) transitions in .*/\1/p' <<< "$out")
[ -n "$total" ] && [ "$total" -ge 100 ] || { echo "FAIL: $total transitions acknowledged, want at least 100" >&2; exit 1; }
# the trainer numbers all robots' transitions together: 1..K in the log, K at least all acknowledged
stored=$(sed -En 's/.* transitions, contiguous 1\.\.([0-9]+), highest \1, 0 duplicates, 0 missing, 0 unusable, 0 updates.*/\1/p' <<< "$out")
[ -n "$stored" ] && [ "$stored" -ge "$total" ] ||
  { echo "FAIL: the trainer's log holds 1..${stored:-?} with 0 updates, not all $total acknowledged once" >&2; exit 1; }
echo "PASS: fleet-capacity: $total transitions acknowledged, $stored stored, no update"
