#!/usr/bin/env bash
# test_daemons.sh: the DFQ experiment through the daemons (dfq-render, dfq-trainer, dfq-agent,
# lcm-logger), run by ctest inside a private network namespace (tools/dfq-netns).
#
#   test_daemons.sh noise_free BUILD   the proof of concept (paper IV-C) through tools/dfq-run:
#                                      the optimal policy (-5.1) within 65 episodes
#   test_daemons.sh match BUILD        a noisy run in sync mode with the in-process evaluation
#                                      gives dfq-experiment's learning curve and models, bit for bit,
#                                      and dfq-run-report its value function (with values)
#   test_daemons.sh replay BUILD       a recorded run re-trained from its logs (dfq-log replay
#                                      of the trainer's log and of lcm-logger's, and lcm-logplayer
#                                      into a live trainer; sync and async runs) gives identical models;
#                                      a generation written but never logged is not used by a restart
#   test_daemons.sh kill BUILD         SIGKILL of the trainer in the middle of an autoencoder
#                                      training and a restart lose no transition (sequence numbers)
#   test_daemons.sh agent_kill BUILD   SIGKILL of the agent (and of the trainer) while transitions
#                                      are published but not stored: the restarted agent sends them
#                                      again from its spool, with their numbers and bytes
#   test_daemons.sh probe BUILD        all five daemons (the screen on Xvfb, the camera filming it)
#                                      on one bus while dfq-probe sends every kind of malformed
#                                      datagram to every channel, one channel at a time: every
#                                      daemon survives each channel, counts the drops, answers a
#                                      status request afterwards and exits cleanly
#   test_daemons.sh flood BUILD        a short noisy sync run (daemons_match's settings) twice:
#                                      undisturbed, and while dfq-flood publishes malformed,
#                                      oversized and wrong-type messages (and on DFQ_TASK
#                                      impossible and changed tasks) at DFQ_FLOOD_RATE per s
#                                      (default 20000), round robin on every channel the render,
#                                      trainer and agent subscribe to, from the agent's start (once
#                                      it and the trainer hold the world's task) to its 14th
#                                      episode. Asserts: both runs give dfq-experiment's curve and
#                                      models bit for bit; each daemon's counters (those of
#                                      status_t, printed at exit) hold exactly the malformed (the
#                                      refused tasks among them), oversized and wrong-type
#                                      (unknown) messages sent on its
#                                      channels, after 0 of each in the undisturbed run (if the
#                                      kernel dropped datagrams at a daemon's socket, /proc/net/udp,
#                                      the shortfall must be within those drops, and is stated);
#                                      the agent's step latency (action to observation) under the
#                                      flood: p99 <= LAT_P99_MS (50 ms, or 3 x the undisturbed p99
#                                      on a machine loaded so much that this is more), mean <= 3 x
#                                      the undisturbed mean + 2 ms
#   test_daemons.sh slotcar BUILD      dfq-run --task slotcar --velocity, 3 episodes: the trainer
#                                      takes the task from the world's task_t and records it in its
#                                      log (dfq-log check: 4 actions, 48 x 32 images, success
#                                      rule timeout, every transition of that size, a clean log), a
#                                      trained generation's models load, the evaluations are the
#                                      world's rewards, their successes (on the bus, in curve.csv)
#                                      the starts that ran the whole step cap; dfq-log
#                                      replay gives the same models with --velocity and others
#                                      without; the trainer refuses the maze's world on the bus for
#                                      the run folder and the slot car's for a new run whose
#                                      --topology does not fit its images, and stops (exit 2) after
#                                      --task-timeout; so does replay with such a topology (exit 2)
#   test_daemons.sh frames BUILD       dfq-run --task slotcar --frames 2, 3 episodes, evaluated
#                                      through the training world: the trainer records frames=2,
#                                      its models take 48 x 64 (two 48 x 32 frames); every greedy
#                                      action of the last evaluation (on the bus) is the last
#                                      model's on the pair (previous, current) built here, and
#                                      many differ from those on the image repeated; the report
#                                      encodes one pair per stored observation; dfq-log replay
#                                      gives the same models and refuses a one-frame topology;
#                                      and the maze with --frames 2 in sync mode with the
#                                      in-process evaluation gives dfq-experiment's learning
#                                      curve and models, bit for bit (as match)
#   test_daemons.sh gym BUILD          dfq-run --task gym:MountainCar-v0 (2 evaluation starts, a
#                                      40-step cap, $DFQ_PYTHON): the task recorded (3 actions,
#                                      40 x 30 images, success rule terminal), 80 transitions, a
#                                      trained generation, every evaluation -40 with no success
#                                      (no flag reached, every start at the cap); --explore-starts
#                                      reaches the training world only (its first start moving,
#                                      the evaluation world's log silent about it); refused for
#                                      the maze and for CartPole (unbounded), nothing started
#   test_daemons.sh gl_backends BUILD  the same short noisy run through tools/dfq-run (world
#                                      evaluation: both render daemons draw) with DFQ_GL=osmesa
#                                      and DFQ_GL=egl: the same learning curve and models, bit
#                                      for bit, and each render daemon used the back end asked for
set -euo pipefail
mode=$1
build=$2
root=$(cd "$(dirname "$0")/.." && pwd)
render=$build/daemons/render/dfq-render
trainer=$build/daemons/trainer/dfq-trainer
dfqlog=$build/daemons/trainer/dfq-log
agent=$build/daemons/agent/dfq-agent
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  if [ -n "${DFQ_TEST_KEEP:-}" ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi
}
trap cleanup EXIT
fail() { echo "FAIL: $*"; exit 1; }
# dfq-log check's summary line of LOG. A log whose writer was killed may end in a torn event, so
# check exits 1 (not clean), but the summary still counts the intact records, which is what the
# kill tests compare: its status is not the point there.
log_summary() { "$dfqlog" check "$1" 2>/dev/null || true; }
# the fast settings of the shorter tests: first autoencoder at 60 observations, few epochs
fast=(--first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8)

# lcm-logger (the bus into $tmp/bus.lcmlog) and dfq-render with seed $1, in the background
start_world() {
  lcm-logger -f -c '^(?!DFQ_MODEL_CHUNK$).*' "$tmp/bus.lcmlog" > "$tmp/logger.out" 2>&1 &
  pids+=($!)
  "$render" --noise 0.1 --seed "$1" > "$tmp/render.out" 2>&1 &
  pids+=($!)
}
# A real run's log $1 (transitions 1..$2) with one bit flipped in the sync word of its middle
# transition: the checker and replay say so and exit 1, a trainer started on the run folder
# recovers it keeping every other event, the damaged bytes in a quarantine file; a random file
# as the log or the agent's spool is refused and left as it was.
damaged_log_costs_one_event() {
  local log=$1 total=$2 d=$tmp/damaged
  mkdir -p "$d/run"
  cp "$log" "$d/run/transitions.lcmlog"
  # every event and every seal starts with the sync word; events are the even ones
  mapfile -t syncs < <(LC_ALL=C grep -obUaP '\xed\xa1\xda\x01' "$log" | cut -d: -f1)
  local i=$(( ${#syncs[@]} / 4 * 2 )) at
  while [ "$(dd if="$log" bs=1 skip=$(( syncs[i] + 28 )) count=14 status=none)" != DFQ_TRANSITION ]; do
    i=$((i + 2))
  done
  at=${syncs[$i]}
  printf '\x6d' | dd of="$d/run/transitions.lcmlog" bs=1 seek="$at" conv=notrunc status=none
  cp "$d/run/transitions.lcmlog" "$d/flipped.lcmlog"
  if "$dfqlog" check "$d/flipped.lcmlog" > "$d/check.out" 2>&1; then
    cat "$d/check.out"; fail "dfq-log check passed a damaged log"
  fi
  grep -q "offset $at, " "$d/check.out" || { cat "$d/check.out"; fail "dfq-log check did not name offset $at"; }
  if "$dfqlog" replay "$d/flipped.lcmlog" --run "$d/rep" --seed 3 "${fast[@]}" --quiet > "$d/rep.out" 2>&1; then
    fail "dfq-log replay of a log with a gap exited 0"
  fi
  grep -q "misses 1 of transitions" "$d/rep.out" || { cat "$d/rep.out"; fail "dfq-log replay did not name the gap"; }
  "$dfqlog" replay "$d/flipped.lcmlog" --run "$d/rep2" --allow-gaps --seed 3 "${fast[@]}" --quiet \
    > "$d/rep2.out" 2>&1 || { cat "$d/rep2.out"; fail "dfq-log replay --allow-gaps failed"; }
  # a replay into a folder that holds a trainer's run (here the one just replayed) is refused,
  # the folder as it was
  local before; before=$(cd "$d/rep2" && find . -type f -exec md5sum {} + | sort)
  local st=0
  "$dfqlog" replay "$d/flipped.lcmlog" --run "$d/rep2" --allow-gaps --seed 3 "${fast[@]}" --quiet \
    > "$d/rep3.out" 2>&1 || st=$?
  [ "$st" = 2 ] && grep -q "rep2 already holds a run (" "$d/rep3.out" ||
    { cat "$d/rep3.out"; fail "dfq-log replay into a replayed run: status $st"; }
  [ "$(cd "$d/rep2" && find . -type f -exec md5sum {} + | sort)" = "$before" ] ||
    fail "dfq-log replay changed the run it refused"
  "$trainer" --run "$d/run" --lcm-url memq:// --seed 3 "${fast[@]}" --quiet > "$d/resume.out" 2>&1 &
  local p=$!
  for _ in $(seq 1 100); do grep -q "resumed from" "$d/resume.out" && break; sleep 0.1; done
  kill -TERM "$p"
  wait "$p" || { cat "$d/resume.out"; fail "the trainer on the damaged run folder failed"; }
  grep -q "damaged bytes are kept in" "$d/resume.out" || { cat "$d/resume.out"; fail "no quarantine reported"; }
  local left
  left=$("$dfqlog" check "$d/run/transitions.lcmlog" 2>/dev/null | sed -n 's/^[^:]*: \([0-9]*\) transitions.* \([0-9]*\) damaged regions.*/\1 \2/p' || true)
  [ "$left" = "$((total - 1)) 0" ] ||
    fail "after recovery: '$left' (transitions, damaged regions); want $((total - 1)) of $total and 0"
  [ -s "$d/run/transitions.lcmlog.damaged-1" ] || fail "no quarantine file"
  head -c 4096 /dev/urandom > "$d/random.lcmlog"
  cp "$d/random.lcmlog" "$d/random.orig"
  if "$agent" --spool "$d/random.lcmlog" --lcm-url memq:// --episodes 1 > "$d/agent.out" 2>&1; then
    fail "the agent accepted a random file as its spool"
  fi
  cmp -s "$d/random.lcmlog" "$d/random.orig" || fail "the agent changed a random file given as its spool"
  grep -q "not an LCM event log" "$d/agent.out" || { cat "$d/agent.out"; fail "the agent did not say why"; }
  echo "PASS: a flipped sync word at offset $at cost 1 of $total transitions; a random spool refused"
}

# SIGTERM to the restarted trainer PID $1 (it must exit cleanly), then to everything else
stop_restarted() {
  kill -TERM "$1"
  wait "$1" || { cat "$tmp/trainer2.out"; fail "the restarted trainer did not exit cleanly"; }
  sleep 0.3
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  wait || true
  pids=()
}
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

# dfq-experiment with the options of the array named $1, into $tmp/$3, gives the daemons' run
# $tmp/$2: the same learning curve of 16 episodes (its first 8 columns: the later ones are
# wall times) and model files, at least $4 of them, bit for bit; their count into n
as_experiment() {
  local -n exp_opts=$1
  local live=$tmp/$2 ref=$tmp/$3 f
  "$build/tools/dfq-experiment" --out "$ref" "${exp_opts[@]}" > "$ref.out" 2>&1 ||
    { cat "$ref.out"; fail "dfq-experiment failed"; }
  cut -d, -f1-8 "$ref/curve.csv" > "$ref.csv"
  cut -d, -f1-8 "$live/curve.csv" > "$live.csv"
  [ "$(wc -l < "$ref.csv")" -eq 17 ] || fail "dfq-experiment wrote $(wc -l < "$ref.csv") lines"
  diff "$ref.csv" "$live.csv" || fail "the daemons' learning curve differs from dfq-experiment's"
  n=0
  for f in "$ref"/models/*.dfq; do
    cmp "$f" "$live/models/$(basename "$f")" || fail "model $(basename "$f") differs"
    n=$((n + 1))
  done
  [ "$n" -ge "$4" ] || fail "only $n model files to compare"
}

# dfq-log check passes LOG ($1) and names $2; prints its line (transitions: its count)
checked() {
  "$dfqlog" check "$1" > "$tmp/check.out" 2>&1 || { cat "$tmp/check.out"; fail "dfq-log check $1"; }
  grep -q "$2" "$tmp/check.out" || { cat "$tmp/check.out"; fail "dfq-log check does not name $2"; }
  head -n 1 "$tmp/check.out"
}
transitions() { sed -n 's/^[^:]*: \([0-9]*\) transitions, .*/\1/p' "$tmp/check.out"; }
tfast=("${fast[@]}" --threads 1)

case "$mode" in
noise_free)
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --noise 0 --starts centres --grid 500 \
    --finetune-epochs 300 --finetune-delta-max 50 --unhit zero --episodes 65 --stop-at -5.1 --seed 1 > "$tmp/out" 2>&1 || { cat "$tmp/out"; fail "dfq-run failed"; }
  summary=$(head -n 1 "$tmp/run/summary.txt")
  echo "$summary"
  best=$(sed -n 's/.*best \(-[0-9.]*\) (first at episode \([0-9-]*\)).*/\1/p' <<<"$summary")
  first=$(sed -n 's/.*best \(-[0-9.]*\) (first at episode \([0-9-]*\)).*/\2/p' <<<"$summary")
  for f in curve.csv learning_curve.png learning_curve.svg feature_space.png feature_space.svg \
           value_function.png value_function.svg bus.lcmlog transitions.lcmlog updates.csv models/policy-gen1.dfq models/autoencoder-gen1.dfq models/latest.dfq; do
    [ -s "$tmp/run/$f" ] || fail "missing $f"
  done
  "$dfqlog" check "$tmp/run/transitions.lcmlog" || fail "the trainer's log has gaps or duplicates"
  [ "$best" = "-5.10" ] && [ "$first" -le 65 ] || fail "best $best first at episode $first (want -5.10 within 65)"
  echo "PASS: optimal policy (-5.10) at episode $first through the daemons"
  ;;

match)
  opts=(--noise 0.1 --episodes 16 --seed 2 "${fast[@]}")
  # a world that takes 20 ms a step, as a robot does: the same results, each step paced
  "$root/tools/dfq-run" --build "$build" --out "$tmp/live" --eval local --step-period 0.02 "${opts[@]}" \
    > "$tmp/out" 2>&1 || { cat "$tmp/out"; fail "dfq-run failed"; }
  # the world answers each step at least 20 ms after the observation before it, so the agent's
  # acting time is close to 20 ms a step (at least 15 ms here: the agent's own share of a step
  # is not in it; without the period it is about 1 ms a step)
  steps=$(sed -n 's/.*step latency (action to observation): \([0-9]*\) steps.*/\1/p' "$tmp/live/logs/agent.err")
  acting=$(sed -n 's/^agent time .*: acting \([0-9.]*\) s,.*/\1/p' "$tmp/live/summary.txt")
  [ -n "$steps" ] && [ -n "$acting" ] || fail "no step count or acting time in the agent's log and summary"
  awk -v n="$steps" -v a="$acting" 'BEGIN { exit !(a >= 0.75 * 0.02 * n) }' ||
    fail "$steps steps took $acting s of acting with --step-period 0.02"
  as_experiment opts live ref 4
  # dfq-run-report's value function over the codes of the trainer's log is dfq-experiment's
  # over the loop's, and has values ("nan" has no digit): these codes collapse to a box
  # narrower than the approximator's cells, which a widened raster missed everywhere
  cmp "$tmp/ref/value_function.csv" "$tmp/live/value_function.csv" ||
    fail "the daemons' value_function.csv differs from dfq-experiment's"
  grep -q '[0-9]' "$tmp/live/value_function.csv" || fail "value_function.csv is NaN in every cell"
  echo "PASS: 16 episodes at 20 ms a step ($steps steps, $acting s acting), learning curve, $n model files and value function identical to dfq-experiment's"
  ;;

gl_backends)
  for g in osmesa egl; do
    DFQ_GL=$g "$root/tools/dfq-run" --build "$build" --out "$tmp/$g" --noise 0.1 --episodes 16 --seed 2 \
      "${fast[@]}" > "$tmp/$g.out" 2>&1 || { cat "$tmp/$g.out"; fail "dfq-run with DFQ_GL=$g failed"; }
    for log in render render-eval; do
      grep -q "GL back end $g\$" "$tmp/$g/logs/$log.log" || { cat "$tmp/$g/logs/$log.log"; fail "$log did not render with $g"; }
    done
    cut -d, -f1-8 "$tmp/$g/curve.csv" > "$tmp/$g.csv" # the 9th column is wall time
  done
  [ "$(wc -l < "$tmp/osmesa.csv")" -eq 17 ] || fail "the OSMesa run wrote $(wc -l < "$tmp/osmesa.csv") lines"
  diff "$tmp/osmesa.csv" "$tmp/egl.csv" || fail "the EGL run's learning curve differs from the OSMesa run's"
  same_models "$tmp/osmesa" "$tmp/egl"
  echo "PASS: 16 episodes, learning curve and $(ls "$tmp/osmesa/models"/*gen*.dfq | wc -l) model files identical with OSMesa and EGL"
  ;;

replay)
  for m in sync async; do
    "$root/tools/dfq-run" --build "$build" --out "$tmp/$m" --mode "$m" --eval local --noise 0.1 --episodes 14 \
      --seed 3 "${fast[@]}" > "$tmp/$m.out" 2>&1 || { cat "$tmp/$m.out"; fail "dfq-run --mode $m failed"; }
    # the trainer's own log, read directly
    "$dfqlog" replay "$tmp/$m/transitions.lcmlog" --run "$tmp/$m-rep" --seed 3 "${fast[@]}" --quiet \
      > "$tmp/$m-rep.out" 2>&1 || { cat "$tmp/$m-rep.out"; fail "dfq-log replay of the trainer's log failed"; }
    same_models "$tmp/$m" "$tmp/$m-rep"
    # lcm-logger's log of the bus: re-sent transitions, heartbeats and all. lcm-logger listens
    # on UDP like everyone else and may miss a message; the trainer's log is the durable one.
    if "$dfqlog" check "$tmp/$m/transitions.lcmlog" --compare "$tmp/$m/bus.lcmlog" | tail -n 1 |
       grep -q "(0 absent" && [ "$("$dfqlog" check "$tmp/$m/bus.lcmlog" | sed 's/.*crc //')" = \
                                "$("$dfqlog" check "$tmp/$m/transitions.lcmlog" | sed 's/.*crc //')" ]; then
      "$dfqlog" replay "$tmp/$m/bus.lcmlog" --run "$tmp/$m-bus" --seed 3 "${fast[@]}" --quiet \
        > "$tmp/$m-bus.out" 2>&1 || { cat "$tmp/$m-bus.out"; fail "dfq-log replay of the bus log failed"; }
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
  total=$("$dfqlog" check "$tmp/sync/transitions.lcmlog" | sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p')
  want=$(crcs "$tmp/sync" | wc -l)
  played=0
  for attempt in 1 2 3; do
    rm -rf "$tmp/play"
    "$trainer" --run "$tmp/play" --lcm-url "$url" --seed 3 "${fast[@]}" --quiet > "$tmp/play.out" 2>&1 &
    pids=($!)
    sleep 0.5
    lcm-logplayer -s 1 -l "$url" "$tmp/sync/transitions.lcmlog" > /dev/null 2>&1
    sleep 1
    got=$("$dfqlog" check "$tmp/play/transitions.lcmlog" 2>/dev/null |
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
  damaged_log_costs_one_event "$tmp/sync/transitions.lcmlog" "$total"
  # a generation whose model files were written but whose update_t was never logged (the
  # trainer killed between the two): a trainer restarted on the run folder does not use it,
  # since a replay of the log would not make it, and resumes with the newest logged one
  models=$tmp/sync/models
  g=$(ls "$models" | sed -n 's/^autoencoder-gen\([0-9]*\)\.dfq$/\1/p' | sort -n | tail -n 1)
  cp "$models/autoencoder-gen$g.dfq" "$models/autoencoder-gen$((g + 1)).dfq"
  cp "$models/policy-gen$g.dfq" "$models/policy-gen$((g + 1)).dfq"
  "$trainer" --config "$tmp/sync/run.conf" --run "$tmp/sync" > "$tmp/unlogged.out" 2>&1 &
  t=$!
  for _ in $(seq 1 100); do grep -q "resumed from" "$tmp/unlogged.out" && break; sleep 0.1; done
  kill -TERM "$t"
  wait "$t" || { cat "$tmp/unlogged.out"; fail "the trainer restarted beside an unlogged generation failed"; }
  grep -q "policy-gen$((g + 1)).dfq is of generation $((g + 1)), newer than the $g of the log's last update; not used" \
    "$tmp/unlogged.out" && grep -q "resumed with autoencoder generation $g " "$tmp/unlogged.out" ||
    { cat "$tmp/unlogged.out"; fail "the restarted trainer used generation $((g + 1)), which the log does not record"; }
  echo "PASS: an unlogged generation $((g + 1)) is not used by a restart (it resumed with generation $g)"
  ;;

kill)
  run=$tmp/run
  mkdir -p "$run"
  topts=(--run "$run" --seed 4 --updates latest "${fast[@]}" --pretrain-epochs 30 --pretrain-epochs-local 30 --finetune-epochs 60)
  start_world 4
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
  killed_at=$(log_summary "$run/transitions.lcmlog" | sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p')
  echo "trainer killed with $killed_at transitions stored"
  sleep 2 # the agent acts on and keeps what is not acknowledged
  "$trainer" "${topts[@]}" > "$tmp/trainer2.out" 2>&1 &
  t2=$!
  pids+=($t2)
  st=0
  wait "$a" || st=$?
  [ "$st" -eq 0 ] || { cat "$tmp/agent.err"; fail "the agent exited with $st"; }
  stop_restarted "$t2"
  grep -q "resumed from" "$tmp/trainer2.out" || { cat "$tmp/trainer2.out"; fail "the trainer did not resume"; }
  created=$(sed -n 's/.*evaluations, \([0-9]*\) transitions (\([0-9]*\) acknowledged, \([0-9]*\) not).*/\1 \2 \3/p' "$tmp/agent.err")
  read -r n acked left <<<"$created"
  [ "$n" = "$acked" ] && [ "$left" = 0 ] || fail "agent: $created (created, acknowledged, not)"
  check=$("$dfqlog" check "$run/transitions.lcmlog") || { echo "$check"; fail "gaps or duplicates in the log"; }
  echo "$check"
  k=$(sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p' <<<"$check")
  [ "$k" = "$n" ] || fail "the trainer's log holds 1..$k, the agent published 1..$n"
  [ "$killed_at" -lt "$n" ] || fail "the kill came too late ($killed_at of $n)"
  # every transition lcm-logger saw on the bus (it may miss some: UDP) is in the trainer's log
  "$dfqlog" check "$run/transitions.lcmlog" --compare "$tmp/bus.lcmlog" | tail -n 1
  "$dfqlog" check "$run/transitions.lcmlog" --compare "$tmp/bus.lcmlog" > /dev/null ||
    fail "the bus log holds transitions the trainer's log does not"
  echo "PASS: trainer killed at $killed_at of $n transitions; after the restart the log holds 1..$n once each"
  ;;
agent_kill)
  run=$tmp/run
  mkdir -p "$run"
  topts=(--run "$run" --seed 5 --updates latest "${fast[@]}" --quiet)
  aopts=(--mode async --episodes 60 --seed 5 --eval local --spool "$tmp/spool.lcmlog" --curve "$tmp/curve.csv" --quiet)
  start_world 5
  "$trainer" "${topts[@]}" > "$tmp/trainer1.out" 2>&1 &
  t1=$!
  pids+=($t1)
  sleep 0.5
  "$agent" "${aopts[@]}" > "$tmp/agent1.out" 2> "$tmp/agent1.err" &
  a1=$!
  pids+=($a1)
  stored() { log_summary "$1" | sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p'; }
  for _ in $(seq 1 600); do [ "$(stored "$run/transitions.lcmlog")" -ge 40 ] 2>/dev/null && break; sleep 0.1; done
  # the trainer stops answering; the agent (async) acts on and publishes into its socket
  kill -STOP "$t1"
  sleep 1.5
  kill -KILL "$a1" "$t1"
  wait "$a1" 2>/dev/null || true
  wait "$t1" 2>/dev/null || true
  s_kill=$(stored "$run/transitions.lcmlog")
  p_kill=$(log_summary "$tmp/spool.lcmlog" | sed -n 's/.*highest \([0-9]*\),.*/\1/p')
  echo "agent and trainer killed: the trainer stored 1..$s_kill, the agent had numbered 1..$p_kill"
  [ "$p_kill" -gt "$s_kill" ] || fail "nothing was in flight at the kill ($p_kill numbered, $s_kill stored)"
  "$trainer" "${topts[@]}" > "$tmp/trainer2.out" 2>&1 &
  t2=$!
  pids+=($t2)
  sleep 0.3
  st=0
  "$agent" "${aopts[@]}" --resume > "$tmp/agent2.out" 2> "$tmp/agent2.err" || st=$?
  [ "$st" -eq 0 ] || { cat "$tmp/agent2.err"; fail "the restarted agent exited with $st"; }
  stop_restarted "$t2"
  grep -q "transitions of the spool ($((s_kill + 1))\.\.$p_kill) are sent again" "$tmp/agent2.err" ||
    { cat "$tmp/agent2.err"; fail "the restarted agent did not send $((s_kill + 1))..$p_kill again from its spool"; }
  [ "$(awk -F, 'END { print $1 }' "$tmp/curve.csv")" = 60 ] || fail "the resumed curve does not end at episode 60"
  check=$("$dfqlog" check "$run/transitions.lcmlog" --compare "$tmp/spool.lcmlog") ||
    { echo "$check"; fail "the trainer's log lacks a transition of the agent's spool"; }
  echo "$check"
  k=$(sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p' <<<"$check")
  [ "$k" = "$("$dfqlog" check "$tmp/spool.lcmlog" | sed -n 's/.*highest \([0-9]*\),.*/\1/p')" ] ||
    fail "the trainer's log holds 1..$k, the spool more"
  "$dfqlog" check "$run/transitions.lcmlog" --compare "$tmp/bus.lcmlog" | tail -n 1
  "$dfqlog" check "$run/transitions.lcmlog" --compare "$tmp/bus.lcmlog" > /dev/null ||
    fail "the bus holds a transition the trainer's log does not have byte for byte (a number used twice)"
  echo "PASS: agent killed with $((p_kill - s_kill)) transitions not stored; after the restart the log holds 1..$k once each, every published transition byte for byte"
  ;;
flood)
  rate=${DFQ_FLOOD_RATE:-20000}
  lat_p99_ms=${LAT_P99_MS:-50}
  flood=$build/tests/dfq-flood
  url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
  opts=(--noise 0.1 --episodes 16 --seed 2 --first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8)
  loop=(--seed 2 --first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8)

  . "$root/tests/flood_check.sh" # socket_drops, flood_accounted

  run() { # NAME RATE: one run into $tmp/NAME (RATE 0: no flood)
    local name=$1 r=$2 dir=$tmp/$1
    mkdir -p "$dir"
    "$render" --lcm-url "$url" --noise 0.1 --seed 2 > "$dir/render.out" 2>&1 &
    local rp=$!
    "$trainer" --lcm-url "$url" --run "$dir" --updates episode "${loop[@]}" --quiet > "$dir/trainer.out" 2>&1 &
    local tp=$!
    pids=($rp $tp)
    sleep 0.5
    local st=0 ap ad=0 x fp="" done_ep
    "$agent" --lcm-url "$url" --eval local --mode sync --noise 0.1 --episodes 16 --seed 2 --curve "$dir/curve.csv" \
      > "$dir/agent.out" 2> "$dir/agent.err" &
    ap=$!
    pids+=($ap)
    # the flood runs from the agent's first line (it has subscribed) to its 14th episode, so
    # every daemon listens during all of it
    for _ in $(seq 1 100); do grep -q "^dfq-agent:" "$dir/agent.out" 2>/dev/null && break; sleep 0.05; done
    # and after both hold the world's task: the flood's forged tasks on DFQ_TASK must find a
    # task there to differ from (one of them is a valid task, which would be taken first)
    for _ in $(seq 1 200); do holds_task "$dir" && break; sleep 0.05; done
    holds_task "$dir" || fail "$name: the agent or the trainer holds no task after 10 s"
    if [ "$r" != 0 ]; then
      "$flood" --lcm-url "$url" --rate "$r" > "$dir/flood.out" 2>&1 &
      fp=$!
      pids+=($fp)
    fi
    while kill -0 "$ap" 2>/dev/null; do # the agent's socket drops, sampled until it exits
      x=$(socket_drops "$ap")
      [ "$x" -gt "$ad" ] && ad=$x
      done_ep=$(awk -F, 'NR > 1 { e = $1 } END { print e + 0 }' "$dir/curve.csv" 2>/dev/null || echo 0)
      if [ -n "$fp" ] && [ "$done_ep" -ge 14 ]; then
        kill -TERM "$fp"
        wait "$fp" || fail "$name: dfq-flood failed"
        fp=""
      fi
      sleep 0.05
    done
    wait "$ap" || st=$?
    [ "$st" -eq 0 ] || { tail -n 20 "$dir/agent.err"; fail "$name: the agent exited with $st"; }
    [ -z "$fp" ] || fail "$name: the agent finished before its 14th episode was seen; the flood outlasted it"
    sleep 0.5 # the daemons handle what is still queued
    echo "$(socket_drops "$rp") $(socket_drops "$tp") $ad" > "$dir/drops"
    kill -TERM "$tp" "$rp"
    wait "$tp" || { tail "$dir/trainer.out"; fail "$name: the trainer did not exit cleanly"; }
    wait "$rp" || { tail "$dir/render.out"; fail "$name: the render daemon did not exit cleanly"; }
    pids=()
  }

  holds_task() { # DIR: status 0 if the agent and the trainer of the run in DIR took the world's task
    grep -q "the task 'maze' of world 'render'" "$1/agent.err" 2>/dev/null &&
      grep -q "learning the task 'maze' of world 'render'" "$1/trainer.out" 2>/dev/null
  }
  counts() { # LOG: "malformed oversized unknown" of the daemon's exit line
    sed -n 's/.*dropped \([0-9]*\) malformed, \([0-9]*\) oversized, [0-9]* out of sequence, \([0-9]*\) unknown.*/\1 \2 \3/p' "$1" | tail -n 1
  }
  latency() { # AGENT_ERR: "mean p99 max" in ms
    sed -n 's/.*step latency.*: \([0-9]*\) steps, mean \([0-9.]*\) ms, median [0-9.]* ms, p99 \([0-9.]*\) ms, max \([0-9.]*\) ms/\2 \3 \4 \1/p' "$1"
  }
  same_as_reference() { # DIR
    diff <(cut -d, -f1-8 "$tmp/ref/curve.csv") <(cut -d, -f1-8 "$1/curve.csv") > /dev/null ||
      { diff <(cut -d, -f1-8 "$tmp/ref/curve.csv") <(cut -d, -f1-8 "$1/curve.csv") | head; fail "$1: the learning curve differs from dfq-experiment's"; }
    local f n=0
    for f in "$tmp"/ref/models/*.dfq; do
      cmp -s "$f" "$1/models/$(basename "$f")" || fail "$1: model $(basename "$f") differs from dfq-experiment's"
      n=$((n + 1))
    done
    [ "$n" -ge 4 ] || fail "only $n model files to compare"
    echo "$(basename "$1"): learning curve and $n model files identical to dfq-experiment's"
  }

  "$build/tools/dfq-experiment" --out "$tmp/ref" "${opts[@]}" > "$tmp/ref.out" 2>&1 || { cat "$tmp/ref.out"; fail "dfq-experiment failed"; }
  run calm 0
  run flood "$rate"
  same_as_reference "$tmp/calm"
  same_as_reference "$tmp/flood"

  # the undisturbed run drops nothing of these kinds
  for d in render:render.out trainer:trainer.out agent:agent.err; do
    read -r m o u <<<"$(counts "$tmp/calm/${d#*:}")"
    [ "$m $o $u" = "0 0 0" ] || fail "undisturbed run: ${d%%:*} dropped $m malformed, $o oversized, $u unknown"
  done

  # what the flood sent on each daemon's channels
  read -r total secs achieved < <(awk '$1 == "total" { print $2, $3, $4 }' "$tmp/flood/flood.out")
  echo "flood: $total messages in $secs s ($achieved per second; asked for $rate), on 12 channels"
  [ "$total" -gt 0 ] || fail "dfq-flood sent nothing"
  read -r drop_render drop_trainer drop_agent < "$tmp/flood/drops"
  declare -A chans=([render]="DFQ_EPISODE_CONTROL DFQ_ACTION DFQ_STATUS_REQUEST"
                    [trainer]="DFQ_TRANSITION DFQ_FLEET_TRANSITION DFQ_MODEL_REQUEST DFQ_TASK DFQ_STATUS_REQUEST"
                    [agent]="DFQ_OBSERVATION DFQ_TRAINER_STATE DFQ_MODEL_CHUNK DFQ_MODEL DFQ_TASK DFQ_STATUS_REQUEST")
  declare -A logs=([render]=render.out [trainer]=trainer.out [agent]=agent.err)
  declare -A kdrops=([render]=$drop_render [trainer]=$drop_trainer [agent]=$drop_agent)
  bad=0
  for d in render trainer agent; do
    # shellcheck disable=SC2086
    flood_accounted "$d" "$tmp/flood/flood.out" "$(counts "$tmp/flood/${logs[$d]}")" "${kdrops[$d]}" ${chans[$d]} || bad=1
  done
  [ "$bad" = 0 ] || fail "a daemon's counters do not account for the flood"

  read -r mean0 p990 max0 n0 <<<"$(latency "$tmp/calm/agent.err")"
  read -r mean1 p991 max1 n1 <<<"$(latency "$tmp/flood/agent.err")"
  echo "step latency undisturbed: $n0 steps, mean $mean0 ms, p99 $p990 ms, max $max0 ms"
  echo "step latency under the flood: $n1 steps, mean $mean1 ms, p99 $p991 ms, max $max1 ms"
  # the bound: LAT_P99_MS, or 3 x the undisturbed p99 on a machine so loaded that it is higher
  bound=$(awk -v b="$lat_p99_ms" -v p0="$p990" 'BEGIN { print (3 * p0 > b ? 3 * p0 : b) }')
  awk -v p="$p991" -v b="$bound" 'BEGIN { exit !(p <= b) }' || fail "p99 step latency $p991 ms under the flood (bound $bound ms)"
  awk -v m="$mean1" -v m0="$mean0" 'BEGIN { exit !(m <= 3 * m0 + 2) }' || fail "mean step latency $mean1 ms under the flood (bound 3 x $mean0 + 2 ms)"
  echo "PASS: $total bad messages at $achieved/s on every channel: runs identical to dfq-experiment's, every drop counted, p99 step latency $p991 ms (bound $bound ms)"
  ;;
probe)
  # all five daemons on one bus: render, trainer and agent learning, screen drawing on Xvfb,
  # camera filming it; dfq-probe sends every kind of malformed datagram to one channel after
  # the other, and after each channel every daemon must still be running
  probe=$build/tests/dfq-probe
  url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
  command -v Xvfb > /dev/null || fail "Xvfb not found (tools/install-deps)"
  Xvfb -displayfd 3 -screen 0 640x480x24 -nolisten tcp -noreset 3> "$tmp/display" > "$tmp/xvfb.out" 2>&1 &
  pids+=($!)
  for _ in $(seq 1 100); do [ -s "$tmp/display" ] && break; sleep 0.05; done
  disp=:$(head -n 1 "$tmp/display")
  [ "$disp" != ":" ] || fail "Xvfb did not start"
  declare -A dpid
  "$render" --lcm-url "$url" --seed 3 > "$tmp/render.out" 2>&1 &
  dpid[render]=$!
  "$trainer" --lcm-url "$url" --run "$tmp/run" --first-training 100000 --quiet > "$tmp/trainer.out" 2>&1 &
  dpid[trainer]=$!
  "$build/daemons/screen/dfq-screen" --lcm-url "$url" --display "$disp" --seed 3 > "$tmp/screen.out" 2>&1 &
  dpid[screen]=$!
  "$build/daemons/camera/dfq-camera" --lcm-url "$url" --source \
    "ximagesrc display-name=$disp use-damage=0 startx=0 starty=0 endx=319 endy=239 ! video/x-raw,framerate=30/1" \
    > "$tmp/camera.out" 2>&1 &
  dpid[camera]=$!
  "$agent" --lcm-url "$url" --eval none --episodes 0 --quiet > "$tmp/agent.out" 2> "$tmp/agent.err" &
  dpid[agent]=$!
  pids+=("${dpid[@]}")
  five=render,trainer,agent,screen,camera
  "$probe" --lcm-url "$url" --channel none --status $five > "$tmp/status0" ||
    { cat "$tmp/status0"; fail "not every daemon came up"; }
  dead=""
  for c in DFQ_EPISODE_CONTROL DFQ_ACTION DFQ_STATUS_REQUEST DFQ_TRANSITION DFQ_MODEL_REQUEST DFQ_OBSERVATION \
           DFQ_TRAINER_STATE DFQ_MODEL_CHUNK DFQ_MODEL DFQ_DRAWN DFQ_STATUS DFQ_UPDATE DFQ_EVALUATION DFQ_TASK \
           DFQ_FLEET_TRANSITION DFQ_ROBOT_ACK; do
    "$probe" --lcm-url "$url" --channel "$c" --pause 300 | tee -a "$tmp/probe.out"
    for d in render trainer agent screen camera; do
      if [ -n "${dpid[$d]}" ] && ! kill -0 "${dpid[$d]}" 2>/dev/null; then
        st=0; wait "${dpid[$d]}" || st=$?
        echo "CRASH: dfq-$d died (exit status $st) on the probe of $c"; tail -n 3 "$tmp/$d.out"
        dead="$dead $d@$c"
        dpid[$d]=""
      fi
    done
  done
  [ -z "$dead" ] || fail "daemons killed by malformed datagrams:$dead"
  "$probe" --lcm-url "$url" --channel none --status $five > "$tmp/status1" || { cat "$tmp/status1"; fail "a daemon stopped answering"; }
  cat "$tmp/status1"
  # every daemon counted drops: the probe's datagrams went through its screening
  while read -r _ d _ r _ m _ o _ q _ u; do
    read -r _ _ _ r0 _ m0 _ o0 _ _ _ u0 < <(grep "^status $d " "$tmp/status0")
    [ $((m + o + u - m0 - o0 - u0)) -gt 100 ] || fail "dfq-$d counted only $((m + o + u - m0 - o0 - u0)) drops"
  done < "$tmp/status1"
  for d in render trainer agent screen camera; do
    kill -TERM "${dpid[$d]}"
    wait "${dpid[$d]}" || { tail -n 5 "$tmp/$d.out"; fail "dfq-$d did not exit cleanly"; }
  done
  echo "PASS: $(awk '{ s += $3 } END { print s }' "$tmp/probe.out") malformed datagrams on 16 channels: all five daemons survived, answered and exited cleanly"
  ;;
slotcar)
  car=(--task slotcar --velocity --grid 12 --seed 2 "${tfast[@]}")
  topo=48x32,r9:16x11,64,2
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 3 "${car[@]}" > "$tmp/run.out" 2>&1 ||
    { cat "$tmp/run.out"; fail "dfq-run --task slotcar failed"; }
  grep -q "learning the task 'slotcar' of world 'render': 4 actions, 48 x 32 images, step cap 100" \
    "$tmp/run/logs/trainer.log" || { cat "$tmp/run/logs/trainer.log"; fail "the trainer did not take the task"; }
  # a progress line every 30 s of a training, not one an epoch (these trainings take seconds)
  lines=$(grep -c '\] epoch [0-9]*/[0-9]*  error' "$tmp/run/logs/trainer.log" || true)
  [ "$lines" -le 10 ] || fail "the trainer printed $lines progress lines for trainings of seconds"
  checked "$tmp/run/transitions.lcmlog" \
    "task 'slotcar' of world 'render' (4 actions, 48 x 32 images), success: timeout (task2_t)"
  n=$(transitions)
  [ "$n" -ge 20 ] || fail "only $n transitions stored"
  grep -q "dropped 0 malformed" "$tmp/run/logs/trainer.log" || fail "the trainer dropped transitions as malformed"
  [ -f "$tmp/run/models/autoencoder-gen1.dfq" ] || fail "no trained generation"
  "$dfqlog" check-models "$tmp/run/models" --topology "$topo" > "$tmp/models.out" ||
    { cat "$tmp/models.out"; fail "the models do not load"; }
  [ "$(wc -l < "$tmp/run/curve.csv")" -eq 4 ] || fail "curve.csv: $(cat "$tmp/run/curve.csv")"
  # the slot car's rewards are metres of progress: a return of whole steps would be the maze's
  awk -F, 'NR > 1 && $2 != int($2) { frac = 1 } END { exit !frac }' "$tmp/run/curve.csv" ||
    fail "the evaluations are whole numbers (steps, not the world's rewards): $(cat "$tmp/run/curve.csv")"
  # a success is a start that stayed on the track for the whole step cap (the task2_t's rule,
  # SUCCESS_TIMEOUT), not a crash (a terminal state): in every evaluation on the bus and in
  # curve.csv's successes column
  grep -q "the task 'slotcar' of world 'render'.*, success: timeout" "$tmp/run/logs/agent.err" ||
    fail "the agent did not take the slot car's success rule: $(grep task "$tmp/run/logs/agent.err")"
  "$build/tests/eval_outcomes" "$tmp/run/bus.lcmlog" 100 > "$tmp/outcomes.txt" || fail "eval_outcomes"
  [ "$(wc -l < "$tmp/outcomes.txt")" -eq 3 ] && awk '$2 != $3 { bad = 1 } END { exit bad }' "$tmp/outcomes.txt" ||
    fail "successes are not the starts that reached the step cap (episode successes at-cap starts): $(cat "$tmp/outcomes.txt")"
  [ "$(tail -n +2 "$tmp/run/curve.csv" | cut -d, -f1,3)" = "$(awk '{ print $1 "," $2 }' "$tmp/outcomes.txt")" ] ||
    fail "curve.csv's successes are not the evaluations': $(cat "$tmp/run/curve.csv") vs $(cat "$tmp/outcomes.txt")"
  # dfq-run-report's pictures of the car's own states: one row per stored observation (the n
  # transitions and the first image of each of the 3 episodes), the true states of the log's
  # observations (from row to row within an episode the distance is the mean of the two speeds
  # times the step of 0.1 s; a pair across an episode's start or the track's end is exempt),
  # the same in every CSV, and V at every row
  for f in feature_space_position feature_space_speed value_function; do
    for e in png svg csv; do [ -s "$tmp/run/$f.$e" ] || fail "dfq-run-report wrote no $f.$e"; done
  done
  [ ! -e "$tmp/run/feature_space.png" ] || fail "the maze's tiling drawn for the slot car"
  rows=$(($(wc -l < "$tmp/run/value_function.csv") - 1))
  [ "$rows" -eq $((n + 3)) ] || fail "value_function.csv has $rows rows for $n transitions of 3 episodes"
  head -n 1 "$tmp/run/value_function.csv" | grep -qx 'observation,position,speed,V' || fail "value_function.csv's header"
  paste -d, "$tmp/run/feature_space_position.csv" "$tmp/run/feature_space_speed.csv" "$tmp/run/value_function.csv" |
    awk -F, 'NR > 1 && ($4 != $10 || $8 != $11 || $1 != $9 || $2 != $6) { bad++ } END { exit bad > 0 }' ||
    fail "the CSVs disagree on the observations' codes or states"
  awk -F, -v episodes=3 'NR > 2 && $2 >= s - 1 { d = $2 - s; checked++
      if (d - 0.5 * (v + $3) * 0.1 > 1e-5 || 0.5 * (v + $3) * 0.1 - d > 1e-5) broken++ }
    NR > 1 { s = $2; v = $3; if ($4 !~ /nan/) valued++ }
    END { exit !(checked > (NR - 1) / 2 && broken <= episodes - 1 && valued == NR - 1) }' "$tmp/run/value_function.csv" ||
    fail "value_function.csv: the states do not follow the car's dynamics, or V is missing"
  # the log replays to the same models with the run's options, and velocity was in them
  "$dfqlog" replay "$tmp/run/transitions.lcmlog" --run "$tmp/rep" --topology "$topo" "${car[@]:2}" \
    --quiet > "$tmp/rep.out" 2>&1 || { cat "$tmp/rep.out"; fail "dfq-log replay failed"; }
  same_models "$tmp/run" "$tmp/rep"
  blind=()
  for a in "${car[@]:2}"; do [ "$a" = --velocity ] || blind+=("$a"); done
  "$dfqlog" replay "$tmp/run/transitions.lcmlog" --run "$tmp/blind" --topology "$topo" "${blind[@]}" \
    --quiet > "$tmp/blind.out" 2>&1 || { cat "$tmp/blind.out"; fail "dfq-log replay without --velocity failed"; }
  ! cmp -s "$tmp/run/models/latest.dfq" "$tmp/blind/models/latest.dfq" ||
    fail "the models without --velocity equal the run's: velocity did not reach the trainer"
  set +e
  "$dfqlog" replay "$tmp/run/transitions.lcmlog" --run "$tmp/bad" > "$tmp/bad.out" 2>&1
  rc=$?
  set -e
  [ "$rc" -eq 2 ] && grep -q "the task's 48 x 32 images do not fit --topology lange2010" "$tmp/bad.out" ||
    { cat "$tmp/bad.out"; fail "replay with the maze's topology: status $rc"; }
  # the trainer resumed on the run folder with the maze's world on the bus refuses, status 2;
  # so does a new run whose topology does not fit the slot car's images
  refused() { # NAME RENDER_ARGS...: dfq-trainer ${targs[@]} beside dfq-render RENDER_ARGS; its status
    local name=$1 w rc
    shift
    "$render" "$@" > "$tmp/$name-world.out" 2>&1 &
    w=$!
    pids=($w)
    set +e
    timeout 30 "$trainer" "${targs[@]}" > "$tmp/$name.out" 2>&1
    rc=$?
    set -e
    kill -TERM "$w"
    wait "$w" || true
    pids=()
    echo "$rc" > "$tmp/$name.rc"
  }
  targs=(--config "$tmp/run/run.conf" --run "$tmp/run" --quiet --task-timeout 2)
  refused resumed --seed 1
  targs=(--run "$tmp/new" --quiet --task-timeout 2)
  refused new --task slotcar --seed 1
  grep -q "refused the task of world 'render': cannot learn" "$tmp/new.out" ||
    { cat "$tmp/new.out"; fail "the trainer did not refuse the task it cannot learn before it stopped"; }
  [ "$(cat "$tmp/resumed.rc")" = 2 ] && grep -q "holds a run of the task 'slotcar'.*but the bus has the task 'maze'" \
    "$tmp/resumed.out" || { cat "$tmp/resumed.out"; fail "the resumed trainer did not refuse the maze (status $(cat "$tmp/resumed.rc"))"; }
  [ "$(cat "$tmp/new.rc")" = 2 ] && grep -q "cannot learn the task 'slotcar'.*1536 pixels, but --topology lange2010 takes 900" \
    "$tmp/new.out" || { cat "$tmp/new.out"; fail "a trainer of 900 pixels did not refuse the slot car (status $(cat "$tmp/new.rc"))"; }
  # --resume: the new training world numbers its episodes from above the curve's last (3) and
  # the last session's first (as if a session had begun at episode 9 and ended before its
  # first evaluation), and draws its starts and noise from streams of its own
  # (test_render_daemon checks which); --eval-every 3 evaluates after episodes 6 and 7 (the
  # last) only, 4 and 5 a progress line
  [ "$(cat "$tmp/run/world-first-episode")" = 1 ] || fail "world-first-episode of the first session"
  echo 9 > "$tmp/run/world-first-episode"
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --resume --episodes 7 --eval-every 3 \
    > "$tmp/resume.out" 2>&1 || { cat "$tmp/resume.out"; fail "dfq-run --resume of the slot-car run failed"; }
  [ "$(tail -n +2 "$tmp/run/curve.csv" | cut -d, -f1 | tr '\n' ' ')" = "1 2 3 6 7 " ] ||
    fail "resumed curve.csv with --eval-every 3: $(cat "$tmp/run/curve.csv")"
  grep -q "^episode    5: .* steps | model" "$tmp/run/logs/agent.log" || fail "no progress line of episode 5"
  grep -q "^episodes 7 (5 evaluations), final evaluation" "$tmp/run/summary.txt" ||
    fail "summary.txt: $(head -n 1 "$tmp/run/summary.txt")"
  grep -q "serving the slotcar world, seed [0-9]*, episodes from 10 (streams of their own)" "$tmp/run/logs/render.log" &&
    [ "$(cat "$tmp/run/world-first-episode")" = 10 ] ||
    fail "the resumed training world was not told episode 10: $(grep serving "$tmp/run/logs/render.log")"
  ! grep -q "episodes from" "$tmp/run/logs/render-eval.log" || fail "the evaluation world was told a first episode"
  echo "PASS: slot car through the daemons: $n transitions of 48 x 32, task recorded, models replayed; mismatches refused; resumed with streams of its own"
  ;;

frames)
  car=(--task slotcar --frames 2 --grid 12 --seed 2 "${tfast[@]}")
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 3 --eval-world same "${car[@]}" \
    > "$tmp/run.out" 2>&1 || { cat "$tmp/run.out"; fail "dfq-run --task slotcar --frames 2 failed"; }
  grep -qx "frames=2" "$tmp/run/trainer-config.txt" || fail "trainer-config.txt does not record frames=2"
  grep -q "dropped 0 malformed" "$tmp/run/logs/agent.err" || fail "the agent dropped observations as malformed"
  [ "$(wc -l < "$tmp/run/curve.csv")" -eq 4 ] || fail "curve.csv: $(cat "$tmp/run/curve.csv")"
  [ -f "$tmp/run/models/autoencoder-gen1.dfq" ] || fail "no trained generation"
  "$dfqlog" check-models "$tmp/run/models" --topology 48x64,r9:16x22,64,2 > "$tmp/models.out" ||
    { cat "$tmp/models.out"; fail "the models do not load"; }
  starts=$(sed -n 's/.*step cap [0-9]*, \([0-9]*\) evaluation starts.*/\1/p' "$tmp/run/logs/agent.err" | head -n 1)
  [ -n "$starts" ] || fail "no evaluation starts in the agent's log"
  # the last evaluation's episodes (the bus's last), acted on by the last model: the pairs
  # (frames_actions fails unless the model takes two frames of the bus's 48 x 32 images)
  read -r steps agree differ < <("$build/tests/frames_actions" "$tmp/run/bus.lcmlog" "$tmp/run/models/latest.dfq" \
    "$starts") || fail "frames_actions"
  [ "$steps" -ge "$starts" ] && [ "$agree" = "$steps" ] ||
    fail "of $steps greedy actions $agree are the model's on the pairs (previous, current)"
  [ "$differ" -gt 0 ] || fail "no action differs on the image repeated: the test cannot tell the pairs apart"
  # one row per stored observation (the curve's last count), each the code of its pair
  obs=$(tail -n 1 "$tmp/run/curve.csv" | cut -d, -f6)
  rows=$(($(wc -l < "$tmp/run/value_function.csv") - 1))
  [ "$rows" -eq "$obs" ] || fail "value_function.csv has $rows rows for $obs stored observations"
  "$dfqlog" replay "$tmp/run/transitions.lcmlog" --run "$tmp/rep" --topology 48x64,r9:16x22,64,2 "${car[@]:2}" \
    --quiet > "$tmp/rep.out" 2>&1 || { cat "$tmp/rep.out"; fail "dfq-log replay --frames 2 failed"; }
  same_models "$tmp/run" "$tmp/rep"
  set +e
  "$dfqlog" replay "$tmp/run/transitions.lcmlog" --run "$tmp/bad" --topology 48x32,r9:16x11,64,2 "${car[@]:2}" \
    > "$tmp/bad.out" 2>&1
  rc=$?
  set -e
  [ "$rc" -eq 2 ] && grep -q "the task's 48 x 32 images do not fit --topology 48x32" "$tmp/bad.out" ||
    { cat "$tmp/bad.out"; fail "replay --frames 2 with a one-frame topology: status $rc"; }
  echo "PASS: --frames 2 through the daemons: $agree of $steps greedy actions on the pairs ($differ other on" \
       "the image repeated), $obs observations, models replayed"
  maze=(--noise 0.1 --episodes 16 --seed 2 "${fast[@]}" --frames 2 --topology 30x60,r9:15x30,64,2)
  "$root/tools/dfq-run" --build "$build" --out "$tmp/maze" --eval local "${maze[@]}" > "$tmp/maze.out" 2>&1 ||
    { cat "$tmp/maze.out"; fail "dfq-run --frames 2 (maze) failed"; }
  as_experiment maze maze mazeref 2
  echo "PASS: the maze with --frames 2: learning curve and $n model files identical to dfq-experiment's"
  ;;

gym)
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --task gym:MountainCar-v0 --episodes 2 --seed 2 \
    --eval-starts 2 --step-cap 40 --velocity --grid 12 --first-training 40 --explore-starts "${tfast[@]:2}" > "$tmp/run.out" 2>&1 ||
    { cat "$tmp/run.out"; cat "$tmp/run/logs/render.log" 2>/dev/null || true; fail "dfq-run --task gym:MountainCar-v0 failed"; }
  grep -q "learning the task 'MountainCar-v0' of world 'gym': 3 actions, 40 x 30 images, step cap 40" \
    "$tmp/run/logs/trainer.log" || { cat "$tmp/run/logs/trainer.log"; fail "the trainer did not take the task"; }
  checked "$tmp/run/transitions.lcmlog" \
    "task 'MountainCar-v0' of world 'gym' (3 actions, 40 x 30 images), success: terminal (task2_t)"
  n=$(transitions)
  [ "$n" -eq 80 ] || fail "$n transitions stored, want 2 episodes of 40"
  [ -f "$tmp/run/models/autoencoder-gen1.dfq" ] || fail "no trained generation"
  "$dfqlog" check-models "$tmp/run/models" --topology 40x30,r9:20x15,64,2 > "$tmp/models.out" ||
    { cat "$tmp/models.out"; fail "the models do not load"; }
  # dfq-run-report's pictures of the car's true states (the position and velocity Gymnasium
  # gave): a row per stored observation (80 transitions, the first image of each of the 2
  # episodes), each position the last one plus the new velocity (MountainCar's update; exempt:
  # the episode's start and a stop at the left wall), V at every row
  for f in feature_space_position feature_space_velocity value_function; do
    for e in png svg csv; do [ -s "$tmp/run/$f.$e" ] || fail "dfq-run-report wrote no $f.$e"; done
  done
  head -n 1 "$tmp/run/value_function.csv" | grep -qx 'observation,position,velocity,V' || fail "value_function.csv's header"
  awk -F, 'NR > 2 { d = $2 - x - $3; if (d > 1e-5 || d < -1e-5) broken += $2 > -1.19999 }
    NR > 1 { x = $2; if ($4 !~ /nan/) valued++ }
    END { exit !(NR - 1 == 82 && broken <= 1 && valued == NR - 1) }' "$tmp/run/value_function.csv" ||
    fail "value_function.csv: not 82 rows, states that are not MountainCar's, or V missing"
  # --explore-starts: the first training start moves (Gymnasium's own is at rest), the
  # evaluation world has its own starts (evaluated -40 above, from the valley)
  awk -F, 'NR == 2 { exit !($3 != 0 && $3 >= -0.07 && $3 <= 0.07) }' "$tmp/run/value_function.csv" ||
    fail "--explore-starts: the first training start is Gymnasium's: $(sed -n 2p "$tmp/run/value_function.csv")"
  grep -q "exploring training starts" "$tmp/run/logs/render.log" || fail "the training world has no --explore-starts"
  ! grep -q "exploring" "$tmp/run/logs/render-eval.log" || fail "the evaluation world has --explore-starts"
  grep -qz -- "--explore-starts" "$tmp/run/run-options" || fail "--explore-starts not in run-options"
  expect_run() { # TEXT DFQ-RUN-OPTIONS...: refused with exit 2, TEXT said, no folder made
    local text=$1 rc=0
    shift
    "$root/tools/dfq-run" --build "$build" --out "$tmp/refused" "$@" > "$tmp/refused.out" 2>&1 || rc=$?
    [ "$rc" -eq 2 ] && grep -qF -- "$text" "$tmp/refused.out" && [ ! -e "$tmp/refused" ] ||
      fail "dfq-run $*: exit $rc, want 2 and '$text': $(cat "$tmp/refused.out")"
  }
  # the summary and the agent's last report score the curve without the maze's mark of -5.6
  for f in summary.txt logs/agent.log; do
    grep -q "^episodes 2, final evaluation -40.00" "$tmp/run/$f" && ! grep -q "first >=" "$tmp/run/$f" ||
      fail "$f: $(grep "final evaluation" "$tmp/run/$f")"
  done
  expect_run "an option of --task gym:ENV" --task maze --explore-starts
  expect_run "not a bounded box" --task gym:CartPole-v1 --explore-starts
  grep -qF "dfq-run: dfq_gym_world.py refuses the options of the run" "$tmp/refused.out" ||
    fail "the refusal names not the world's script: $(cat "$tmp/refused.out")"
  [ "$(cut -d, -f2 "$tmp/run/curve.csv" | tail -n +2 | sort -u)" = "-40.0000" ] ||
    fail "evaluations: $(cat "$tmp/run/curve.csv")"
  # MountainCar's success is the flag (terminated): none within 40 steps, though every start
  # reached the step cap (the slot car's rule would count them all)
  "$build/tests/eval_outcomes" "$tmp/run/bus.lcmlog" 40 > "$tmp/outcomes.txt" || fail "eval_outcomes"
  [ "$(awk '{ print $2, $3, $4 }' "$tmp/outcomes.txt" | sort -u)" = "0 2 2" ] ||
    fail "successes of the evaluations (episode successes at-cap starts): $(cat "$tmp/outcomes.txt")"
  [ "$(cut -d, -f3 "$tmp/run/curve.csv" | tail -n +2 | sort -u)" = 0 ] || fail "successes: $(cat "$tmp/run/curve.csv")"
  # --resume: the new training world numbers its episodes on from 3 (--first-episode), so
  # episode 3 (observation 82) does not start where episode 1 (observation 0) did
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --resume --episodes 3 > "$tmp/resume.out" 2>&1 ||
    { cat "$tmp/resume.out"; fail "dfq-run --resume of the gym run failed"; }
  first_state() { awk -F, -v o="$1" '$1 == o { print $2, $3 }' "$tmp/run/value_function.csv"; }
  [ -n "$(first_state 82)" ] && [ "$(first_state 82)" != "$(first_state 0)" ] ||
    fail "--resume: episode 3 starts at '$(first_state 82)', episode 1 at '$(first_state 0)'"
  echo "PASS: MountainCar-v0 through the daemons: $n transitions of 40 x 30, 3 actions, task recorded, models load, resumed with new starts"
  ;;

*)
  echo "usage: test_daemons.sh noise_free|match|gl_backends|replay|kill|agent_kill|flood|probe|slotcar|frames|gym BUILD_DIR" >&2
  exit 2
  ;;
esac
