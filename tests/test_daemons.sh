#!/usr/bin/env bash
# test_daemons.sh: the DFQ experiment through the daemons (dfq-render, dfq-trainer, dfq-agent,
# lcm-logger), run by ctest inside a private network namespace (tools/dfq-netns).
#
#   test_daemons.sh noise_free BUILD   the proof of concept (paper IV-C) through tools/dfq-run:
#                                      the optimal policy (-5.1) within 65 episodes
#   test_daemons.sh match BUILD        a noisy run in sync mode with the in-process evaluation
#                                      gives dfq-experiment's learning curve and models, bit for bit
#   test_daemons.sh replay BUILD       a recorded run re-trained from its logs (dfq-trainer --replay
#                                      of the trainer's log and of lcm-logger's, and lcm-logplayer
#                                      into a live trainer; sync and async runs) gives identical models
#   test_daemons.sh kill BUILD         SIGKILL of the trainer in the middle of an autoencoder
#                                      training and a restart lose no transition (sequence numbers)
set -euo pipefail
mode=$1
build=$2
root=$(cd "$(dirname "$0")/.." && pwd)
render=$build/daemons/render/dfq-render
trainer=$build/daemons/trainer/dfq-trainer
agent=$build/daemons/agent/dfq-agent
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  if [ -n "${DFQ_TEST_KEEP:-}" ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
# the fast settings of the shorter tests: first autoencoder at 60 observations, few epochs
fast=(--first-training 60 --pretrain-epochs 4 --finetune-epochs 8)

# Model CRCs of every update (seq and model_crc columns of updates.csv).
crcs() { awk -F, 'NR > 1 { print $2, $17 }' "$1/updates.csv"; }
same_models() { # DIR_A DIR_B: identical updates and identical model files
  local a=$1 b=$2 f
  shopt -s nullglob
  [ "$(crcs "$a" | wc -l)" -gt 0 ] || fail "$a has no updates"
  diff <(crcs "$a") <(crcs "$b") > /dev/null || { diff <(crcs "$a") <(crcs "$b") | head; fail "updates of $b differ from $a"; }
  for f in "$a"/models/autoencoder-gen*.dfq "$a"/models/policy-gen*.dfq; do
    cmp -s "$f" "$b/models/$(basename "$f")" || fail "$b/models/$(basename "$f") differs"
  done
}

case "$mode" in
noise_free)
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --noise 0 --starts centres --grid 500 \
    --episodes 65 --stop-at -5.1 --seed 1 > "$tmp/out" 2>&1 || { cat "$tmp/out"; fail "dfq-run failed"; }
  summary=$(head -n 1 "$tmp/run/summary.txt")
  echo "$summary"
  best=$(sed -n 's/.*best \(-[0-9.]*\) (first at episode \([0-9-]*\)).*/\1/p' <<<"$summary")
  first=$(sed -n 's/.*best \(-[0-9.]*\) (first at episode \([0-9-]*\)).*/\2/p' <<<"$summary")
  for f in curve.csv learning_curve.png feature_space.png value_function.png bus.lcmlog transitions.lcmlog \
           updates.csv models/policy-gen1.dfq models/autoencoder-gen1.dfq models/latest.dfq; do
    [ -s "$tmp/run/$f" ] || fail "missing $f"
  done
  "$trainer" --check-log "$tmp/run/transitions.lcmlog" || fail "the trainer's log has gaps or duplicates"
  [ "$best" = "-5.10" ] && [ "$first" -le 65 ] || fail "best $best first at episode $first (want -5.10 within 65)"
  echo "PASS: optimal policy (-5.10) at episode $first through the daemons"
  ;;

match)
  opts=(--noise 0.1 --episodes 16 --seed 2 "${fast[@]}")
  "$root/tools/dfq-run" --build "$build" --out "$tmp/live" --eval local "${opts[@]}" > "$tmp/out" 2>&1 ||
    { cat "$tmp/out"; fail "dfq-run failed"; }
  "$build/tools/dfq-experiment" --out "$tmp/ref" "${opts[@]}" > "$tmp/ref.out" 2>&1 ||
    { cat "$tmp/ref.out"; fail "dfq-experiment failed"; }
  cut -d, -f1-8 "$tmp/ref/curve.csv" > "$tmp/ref.csv"
  cut -d, -f1-8 "$tmp/live/curve.csv" > "$tmp/live.csv"
  [ "$(wc -l < "$tmp/ref.csv")" -eq 17 ] || fail "dfq-experiment wrote $(wc -l < "$tmp/ref.csv") lines"
  diff "$tmp/ref.csv" "$tmp/live.csv" || fail "the daemons' learning curve differs from dfq-experiment's"
  n=0
  for f in "$tmp"/ref/models/*.dfq; do
    cmp "$f" "$tmp/live/models/$(basename "$f")" || fail "model $(basename "$f") differs"
    n=$((n + 1))
  done
  [ "$n" -ge 4 ] || fail "only $n model files to compare"
  echo "PASS: 16 episodes, learning curve and $n model files identical to dfq-experiment's"
  ;;

replay)
  for m in sync async; do
    "$root/tools/dfq-run" --build "$build" --out "$tmp/$m" --mode "$m" --eval local --noise 0.1 --episodes 14 \
      --seed 3 "${fast[@]}" > "$tmp/$m.out" 2>&1 || { cat "$tmp/$m.out"; fail "dfq-run --mode $m failed"; }
    # the trainer's own log, read directly
    "$trainer" --run "$tmp/$m-rep" --replay "$tmp/$m/transitions.lcmlog" --seed 3 "${fast[@]}" --quiet \
      > "$tmp/$m-rep.out" 2>&1 || { cat "$tmp/$m-rep.out"; fail "--replay of the trainer's log failed"; }
    same_models "$tmp/$m" "$tmp/$m-rep"
    # lcm-logger's log of the bus: re-sent transitions, heartbeats and all. lcm-logger listens
    # on UDP like everyone else and may miss a message; the trainer's log is the durable one.
    if "$trainer" --check-log "$tmp/$m/transitions.lcmlog" --compare "$tmp/$m/bus.lcmlog" | tail -n 1 |
       grep -q "(0 absent" && [ "$("$trainer" --check-log "$tmp/$m/bus.lcmlog" | sed 's/.*crc //')" = \
                                "$("$trainer" --check-log "$tmp/$m/transitions.lcmlog" | sed 's/.*crc //')" ]; then
      "$trainer" --run "$tmp/$m-bus" --replay "$tmp/$m/bus.lcmlog" --seed 3 "${fast[@]}" --quiet \
        > "$tmp/$m-bus.out" 2>&1 || { cat "$tmp/$m-bus.out"; fail "--replay of the bus log failed"; }
      same_models "$tmp/$m" "$tmp/$m-bus"
      echo "$m run: $(crcs "$tmp/$m" | wc -l) updates reproduced from the trainer's log and from the bus log"
    else
      echo "$m run: $(crcs "$tmp/$m" | wc -l) updates reproduced from the trainer's log (lcm-logger missed" \
           "a transition: bus log not replayed)"
    fi
  done
  # lcm-logplayer into a live trainer (one update per episode: the sync run's schedule). It
  # cannot send again what a socket dropped, and a loaded machine does drop datagrams: larger
  # receive buffers where the kernel allows them, real-time speed, and up to three attempts,
  # each judged by the trainer's own log (all transitions there, or the attempt is void).
  url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
  total=$("$trainer" --check-log "$tmp/sync/transitions.lcmlog" | sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p')
  want=$(crcs "$tmp/sync" | wc -l)
  played=0
  for attempt in 1 2 3; do
    rm -rf "$tmp/play"
    "$trainer" --run "$tmp/play" --lcm-url "$url" --seed 3 "${fast[@]}" --quiet > "$tmp/play.out" 2>&1 &
    pids=($!)
    sleep 0.5
    lcm-logplayer -s 1 -l "$url" "$tmp/sync/transitions.lcmlog" > /dev/null 2>&1
    sleep 1
    got=$("$trainer" --check-log "$tmp/play/transitions.lcmlog" 2>/dev/null |
          sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p')
    if [ "${got:-0}" != "$total" ]; then
      echo "attempt $attempt: the trainer received transitions 1..${got:-0} of $total (UDP dropped one)"
      kill -TERM "${pids[0]}"
      wait "${pids[0]}" || true
      pids=()
      continue
    fi
    for _ in $(seq 1 1500); do
      [ -f "$tmp/play/updates.csv" ] && [ "$(crcs "$tmp/play" | wc -l)" -ge "$want" ] && break
      sleep 0.2
    done
    kill -TERM "${pids[0]}"
    wait "${pids[0]}" || fail "the trainer fed by lcm-logplayer did not exit cleanly"
    pids=()
    played=1
    break
  done
  [ "$played" = 1 ] || fail "lcm-logplayer's transitions did not all arrive in three attempts"
  same_models "$tmp/sync" "$tmp/play"
  echo "PASS: $want updates reproduced through lcm-logplayer too"
  ;;

kill)
  run=$tmp/run
  mkdir -p "$run"
  topts=(--run "$run" --seed 4 --updates latest "${fast[@]}" --pretrain-epochs 30 --finetune-epochs 60)
  lcm-logger -f -c '^(?!DFQ_MODEL_CHUNK$).*' "$tmp/bus.lcmlog" > "$tmp/logger.out" 2>&1 &
  pids+=($!)
  "$render" --noise 0.1 --seed 4 > "$tmp/render.out" 2>&1 &
  pids+=($!)
  "$trainer" "${topts[@]}" > "$tmp/trainer1.out" 2>&1 &
  t1=$!
  pids+=($t1)
  sleep 0.5
  "$agent" --mode async --episodes 60 --seed 4 > "$tmp/agent.out" 2> "$tmp/agent.err" &
  a=$!
  pids+=($a)
  # kill the trainer while it trains its first autoencoder (the agent acts on: async mode)
  for _ in $(seq 1 1200); do grep -q "training autoencoder generation 1" "$tmp/trainer1.out" && break; sleep 0.1; done
  grep -q "training autoencoder generation 1" "$tmp/trainer1.out" || { cat "$tmp/trainer1.out"; fail "no training"; }
  sleep 0.3
  kill -KILL "$t1"
  wait "$t1" 2>/dev/null || true
  killed_at=$("$trainer" --check-log "$run/transitions.lcmlog" | sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p')
  echo "trainer killed with $killed_at transitions stored"
  sleep 2 # the agent acts on and keeps what is not acknowledged
  "$trainer" "${topts[@]}" > "$tmp/trainer2.out" 2>&1 &
  t2=$!
  pids+=($t2)
  st=0
  wait "$a" || st=$?
  [ "$st" -eq 0 ] || { cat "$tmp/agent.err"; fail "the agent exited with $st"; }
  kill -TERM "$t2"
  wait "$t2" || { cat "$tmp/trainer2.out"; fail "the restarted trainer did not exit cleanly"; }
  sleep 0.3
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait || true
  pids=()
  grep -q "resumed from" "$tmp/trainer2.out" || { cat "$tmp/trainer2.out"; fail "the trainer did not resume"; }
  created=$(sed -n 's/.*evaluations, \([0-9]*\) transitions (\([0-9]*\) acknowledged, \([0-9]*\) not).*/\1 \2 \3/p' "$tmp/agent.err")
  read -r n acked left <<<"$created"
  [ "$n" = "$acked" ] && [ "$left" = 0 ] || fail "agent: $created (created, acknowledged, not)"
  check=$("$trainer" --check-log "$run/transitions.lcmlog") || { echo "$check"; fail "gaps or duplicates in the log"; }
  echo "$check"
  k=$(sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p' <<<"$check")
  [ "$k" = "$n" ] || fail "the trainer's log holds 1..$k, the agent published 1..$n"
  [ "$killed_at" -lt "$n" ] || fail "the kill came too late ($killed_at of $n)"
  # every transition lcm-logger saw on the bus (it may miss some: UDP) is in the trainer's log
  "$trainer" --check-log "$run/transitions.lcmlog" --compare "$tmp/bus.lcmlog" | tail -n 1
  "$trainer" --check-log "$run/transitions.lcmlog" --compare "$tmp/bus.lcmlog" > /dev/null ||
    fail "the bus log holds transitions the trainer's log does not"
  echo "PASS: trainer killed at $killed_at of $n transitions; after the restart the log holds 1..$n once each"
  ;;
*)
  echo "usage: test_daemons.sh noise_free|match|replay|kill BUILD_DIR" >&2
  exit 2
  ;;
esac
