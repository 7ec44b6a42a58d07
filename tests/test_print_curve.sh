#!/usr/bin/env bash
# test_print_curve.sh: examples/print_curve.py (LCM's Python bindings and the generated dfq
# package) on a short live run of tools/dfq-run and on that run's bus.lcmlog: both print
# the learning curve the agent wrote to curve.csv (same episodes, rewards, successes, optimal
# starts, generations). Also: a message that does not decode is counted, not printed; a
# missing file fails with its name and the reason; no source is a usage error (2).
# Run by ctest inside a private network namespace (tools/dfq-netns).
#
#   test_print_curve.sh BUILD PYTHON
set -euo pipefail
build=$1
python=$2
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
pid=""
cleanup() {
  [ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
export PYTHONPATH=$build/lcmtypes/python
"$python" -c 'import lcm' 2>/dev/null ||
  fail "$python has no module lcm: run tools/install-deps (it makes .venv/) or set DFQ_LCM_PYTHON"
print_curve() { "$python" "$root/examples/print_curve.py" "$@"; }
url="udpm://239.255.76.67:7667?ttl=0"
episodes=5

# live: the subscriber listens before the run starts (its socket on port 7667 = 1DF3 is bound)
print_curve --lcm-url "$url" --count $episodes > "$tmp/live.txt" 2> "$tmp/live.err" &
pid=$!
for _ in $(seq 1 200); do grep -q ':1DF3 ' /proc/net/udp && break; sleep 0.05; done
grep -q ':1DF3 ' /proc/net/udp || fail "the live subscriber did not subscribe: $(cat "$tmp/live.err")"
"$root/tools/dfq-run" --build "$build" --episodes $episodes --out "$tmp/run" --lcm-url "$url" \
  --eval-lcm-url "udpm://239.255.76.67:7668?ttl=0" > "$tmp/run.out" 2>&1 ||
  fail "dfq-run: $(tail -5 "$tmp/run.out")"
for _ in $(seq 1 100); do kill -0 "$pid" 2>/dev/null || break; sleep 0.05; done
wait "$pid" || fail "live subscriber: exit status $?: $(cat "$tmp/live.err")"
pid=""

# what the agent wrote: episode,eval_reward,successes,optimal,generation,...
awk -F, 'NR > 1 { printf "episode %d: reward %s, %d of 30 starts reached the goal, %d optimal, generation %d\n", $1, $2, $3, $4, $5 }' \
  "$tmp/run/curve.csv" > "$tmp/expected.txt"
[ "$(wc -l < "$tmp/expected.txt")" -eq $episodes ] || fail "curve.csv has not $episodes rows"
cmp -s "$tmp/expected.txt" "$tmp/live.txt" ||
  fail "live output differs from curve.csv: $(diff "$tmp/expected.txt" "$tmp/live.txt")"
print_curve --log "$tmp/run/bus.lcmlog" > "$tmp/log.txt"
cmp -s "$tmp/expected.txt" "$tmp/log.txt" ||
  fail "output on bus.lcmlog differs from curve.csv: $(diff "$tmp/expected.txt" "$tmp/log.txt")"

# a log with a broken evaluation between the first two good ones of the run
"$python" - "$tmp/run/bus.lcmlog" "$tmp/bad.lcmlog" <<'EOF'
import sys
import lcm
good = [e for e in lcm.EventLog(sys.argv[1], "r") if e.channel == "DFQ_EVALUATION"][:2]
out = lcm.EventLog(sys.argv[2], "w", overwrite=True)
out.write_event(good[0].timestamp, good[0].channel, good[0].data)
out.write_event(good[0].timestamp + 1, good[0].channel, good[0].data[:20])  # truncated
out.write_event(good[1].timestamp, good[1].channel, good[1].data)
out.close()
EOF
print_curve --log "$tmp/bad.lcmlog" > "$tmp/bad.txt" 2> "$tmp/bad.err" || fail "bad.lcmlog: exit $?"
head -2 "$tmp/expected.txt" | cmp -s - "$tmp/bad.txt" || fail "bad.lcmlog: $(cat "$tmp/bad.txt")"
grep -q '^print_curve.py: 1 messages on DFQ_EVALUATION did not decode' "$tmp/bad.err" ||
  fail "bad.lcmlog: no count of the dropped message: $(cat "$tmp/bad.err")"

# errors
st=0; print_curve --log "$tmp/missing.lcmlog" 2> "$tmp/err.txt" || st=$?
[ $st -eq 1 ] || fail "missing file: exit status $st"
grep -q "^print_curve.py: $tmp/missing.lcmlog: No such file or directory$" "$tmp/err.txt" ||
  fail "missing file: $(cat "$tmp/err.txt")"
st=0; print_curve --log "$tmp/run/curve.csv" 2> "$tmp/err.txt" || st=$?
[ $st -eq 1 ] && grep -q 'curve.csv: not an LCM log file$' "$tmp/err.txt" ||
  fail "curve.csv as a log: status $st: $(cat "$tmp/err.txt")"
st=0; print_curve 2> /dev/null || st=$?
[ $st -eq 2 ] || fail "no source: exit status $st"
echo "print_curve.py: $episodes evaluations live and from bus.lcmlog match curve.csv"
cat "$tmp/log.txt"
