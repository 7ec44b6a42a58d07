#!/usr/bin/env bash
# test_lcm_spy_types.sh: lcm-spy's type database with dfq_lcmtypes.jar decodes every DFQ
# channel of a live run. A 3-episode tools/dfq-run (its own private network namespace)
# records bus.lcmlog (lcm-logger) and transitions.lcmlog (the trainer's sealed log);
# tests/SpyDecode.java decodes each message of both as lcm-spy does (the class of its
# fingerprint among the jars of CLASSPATH; one type per lcmtypes/*.lcm, one channel per type
# but task_t, which older worlds sent on DFQ_TASK). Every DFQ channel of
# the logs must decode, all its messages, as the type that lcmtypes/dfq_channels.h names
# (through the generated dfq/channels.py); at least the 9 channels of the bus and the trainer's
# DFQ_LOG_SEAL must be there; LCM's own LCM_SELF_TEST must not decode.
#
#   test_lcm_spy_types.sh BUILD JAVA LCM_JAR DFQ_JAR PYTHON
set -euo pipefail
build=$1 java=$2 lcm_jar=$3 dfq_jar=$4 python=$5
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$root/tools/dfq-run" --build "$build" --episodes 3 --out "$tmp/run" > "$tmp/run.out" 2>&1 ||
  fail "dfq-run: $(tail -5 "$tmp/run.out")"
CLASSPATH=$dfq_jar "$java" -cp "$lcm_jar:$dfq_jar" "$root/tests/SpyDecode.java" "$tmp/run/bus.lcmlog" \
  "$tmp/run/transitions.lcmlog" > "$tmp/decoded.txt" 2> "$tmp/java.err" || fail "SpyDecode: $(cat "$tmp/java.err")"
types=$(find "$root/lcmtypes" -name '*.lcm' | wc -l)
grep -q "^Found $types LCM types\$" "$tmp/decoded.txt" ||
  fail "lcm-spy's database: $(grep '^Found' "$tmp/decoded.txt") (lcmtypes/ has $types)"
PYTHONPATH=$build/lcmtypes/python "$python" -c '
from dfq.channels import CHANNEL_TYPES
for channel, t in CHANNEL_TYPES.items():
    print(channel, "dfq." + t)' > "$tmp/expected.txt"
older=1 # dfq_task_t: read on DFQ_TASK beside its successor dfq_task2_t, no channel of its own
[ "$(wc -l < "$tmp/expected.txt")" -eq $((types - older)) ] || fail "dfq/channels.py: $(cat "$tmp/expected.txt")"
n=0
while read -r word channel type messages undecodable; do
  [ "$word" = channel ] || continue
  case "$channel" in
    LCM_SELF_TEST)
      [ "$type" = "?" ] && [ "$undecodable" -eq "$messages" ] || fail "LCM_SELF_TEST decoded as $type" ;;
    *)
      grep -qx "$channel $type" "$tmp/expected.txt" || fail "$channel decoded as $type"
      [ "$undecodable" -eq 0 ] && [ "$messages" -gt 0 ] ||
        fail "$channel: $undecodable of $messages messages undecodable"
      n=$((n + 1)) ;;
  esac
done < "$tmp/decoded.txt"
grep -q '^channel DFQ_LOG_SEAL ' "$tmp/decoded.txt" || fail "no DFQ_LOG_SEAL in transitions.lcmlog"
[ $n -ge 10 ] || fail "only $n DFQ channels in the logs: $(cat "$tmp/decoded.txt")"
echo "lcm-spy's $types types: all $n DFQ channels of the run's logs decode as their types, none undecodable"
grep '^channel ' "$tmp/decoded.txt"
