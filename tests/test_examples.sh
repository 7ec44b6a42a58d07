#!/usr/bin/env bash
# test_examples.sh: the Python examples of examples/ (LCM's Python bindings and the generated
# dfq package), run by ctest inside a private network namespace (tools/dfq-netns).
# print_curve.py on a short live run of tools/dfq-run and on that run's bus.lcmlog: both print
# the learning curve the agent wrote to curve.csv (same episodes, rewards, successes, optimal
# starts, generations); a message that does not decode is counted, not printed; a missing file
# fails with its name and the reason; no source is a usage error (2). daemon_status.py: a
# dfq-render started here answers with its pid and counts the one request it received; asking
# a daemon that is not there fails (1).
#
#   test_examples.sh BUILD PYTHON
set -euo pipefail
build=$1
python=$2
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
pid=""
cleanup() {
  [ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null
  rm -rf "$tmp"
  return 0
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
export PYTHONPATH=$build/lcmtypes/python
"$python" -c 'import lcm' 2>/dev/null ||
  fail "$python has no module lcm: run tools/install-deps (it makes .venv/) or set DFQ_LCM_PYTHON"
print_curve() { "$python" "$root/examples/print_curve.py" "$@"; }
# waits until a process of this namespace listens on LCM's port 7667 (1DF3) or fails with $1
wait_listening() {
  for _ in $(seq 1 200); do grep -q ':1DF3 ' /proc/net/udp && return 0; sleep 0.05; done
  fail "$1"
}
url="udpm://239.255.76.67:7667?ttl=0"
episodes=5

# live: the subscriber listens before the run starts (its socket on port 7667 = 1DF3 is bound)
print_curve --lcm-url "$url" --count $episodes > "$tmp/live.txt" 2> "$tmp/live.err" &
pid=$!
wait_listening "the live subscriber did not subscribe: $(cat "$tmp/live.err")"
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

# daemon_status.py: the one daemon on the bus answers; nobody else does
"$build/daemons/render/dfq-render" --lcm-url "$url" > "$tmp/render.out" 2>&1 &
pid=$!
wait_listening "dfq-render did not subscribe: $(cat "$tmp/render.out")"
"$python" "$root/examples/daemon_status.py" --lcm-url "$url" > "$tmp/status.txt" ||
  fail "daemon_status.py: exit $?: $(cat "$tmp/status.txt")"
[ "$(wc -l < "$tmp/status.txt")" -eq 1 ] &&
  grep -Eq "^render: pid $pid, up [0-9]+\.[0-9] s, received 1, published [0-9]+, dropped 0 malformed, 0 oversized, 0 out of sequence, 0 unknown, episode 0 step 0 \(" "$tmp/status.txt" ||
  fail "daemon_status.py: $(cat "$tmp/status.txt")"
st=0; "$python" "$root/examples/daemon_status.py" --lcm-url "$url" --daemon trainer --wait 0.3 \
  > "$tmp/none.txt" 2> "$tmp/none.err" || st=$?
[ $st -eq 1 ] && [ ! -s "$tmp/none.txt" ] &&
  grep -q '^daemon_status.py: no daemon answered within 0.3 s$' "$tmp/none.err" ||
  fail "daemon_status.py --daemon trainer: status $st: $(cat "$tmp/none.txt" "$tmp/none.err")"
kill -TERM "$pid"
wait "$pid" || fail "dfq-render: exit status $? after SIGTERM"
pid=""
cat "$tmp/status.txt"
