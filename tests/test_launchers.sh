#!/usr/bin/env bash
# test_launchers.sh: the supervised launchers (tools/dfq-supervise.sh) of issue 16: when a
# daemon dies, on a full disk and on a signal to the launcher, each launcher ends within 10 s
# with a non-zero status and a message naming the cause, and no process of the run is left
# (none in the launcher's PID namespace, none with the run folder in its command line).
#
#   test_launchers.sh daemon_kill BUILD   dfq-run; SIGKILL of the trainer after episode 3
#   test_launchers.sh full_disk BUILD     dfq-run with --out on a 2 MB tmpfs (a private mount
#                                         namespace): the trainer's first model does not fit
#   test_launchers.sh sigterm BUILD       SIGTERM to dfq-run after episode 3; then SIGKILL to a
#                                         second dfq-run (its processes must end all the same)
#   test_launchers.sh ctrl_c BUILD       Ctrl-C on dfq-run's terminal (script(1) gives it one):
#                                         SIGINT to every process of the terminal's foreground group
#   test_launchers.sh refuse BUILD        dfq-run and dfq-soak with a bad value: exit 2 before
#                                         any folder or daemon (the same folder then runs), also
#                                         with the variables of their inner copy set by hand; with
#                                         --out's parent missing: exit 1; dfq-run on a folder
#                                         holding a run: exit 2; --resume on one without: exit 2
#   test_launchers.sh resume BUILD        20 episodes at once, and 20 episodes interrupted by
#                                         SIGTERM after the 8th and resumed (dfq-run --resume):
#                                         the same curve up to the interruption, episodes 1..20
#                                         once each, every transition in the trainer's log once
#   test_launchers.sh camera BUILD        dfq-camera-run; SIGKILL of dfq-camera, then SIGTERM to
#                                         a second dfq-camera-run (Xvfb and all must end)
#   test_launchers.sh camera_refuse BUILD dfq-camera-run on a dfq-experiment run folder (also
#                                         as the copy inside its dfq-netns): exit 2, its files
#                                         untouched; --out under a missing parent: exit 1;
#                                         --out without a value, an unknown option: exit 2;
#                                         --help after another option: the help (no X, no network)
#   test_launchers.sh soak BUILD          dfq-soak; SIGTERM to it during the kill schedule, and
#                                         to a second one during its undisturbed reference run
set -euo pipefail
mode=$1
build=$2
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'if [ -n "${DFQ_TEST_KEEP:-}" ]; then echo "kept $tmp"; else rm -rf "$tmp"; fi' EXIT
fail() { echo "FAIL: $*"; exit 1; }
# the fast settings of test_daemons.sh: first autoencoder at 60 observations, few epochs
fast=(--eval local --noise 0.1 --seed 2 --first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4
      --finetune-epochs 8)
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.2f", b - a }'; }

launch() { # LOG CMD...: starts a launcher in the background (launcher=$!)
  local log=$1
  shift
  "$@" > "$log" 2>&1 &
  launcher=$!
}
until_line() { # FILE PATTERN N: waits (60 s at most) until FILE has N lines matching PATTERN
  local i n
  for i in $(seq 1 600); do
    n=$(grep -c -- "$2" "$1" 2> /dev/null || true)
    [ "${n:-0}" -ge "$3" ] && return 0
    kill -0 "$launcher" 2> /dev/null || { cat "$1"; fail "the launcher ended early"; }
    sleep 0.1
  done
  cat "$1"
  fail "no $3 lines '$2' in $1 within 60 s"
}
pid_of() { # PATTERN: the pid of the one process whose command line matches
  local p
  p=$(pgrep -f -- "$1" | head -n 1)
  [ -n "$p" ] || fail "no process matching '$1'"
  echo "$p"
}
namespace_of() { ps -o pidns= -p "$1" | tr -d ' '; }
left() { # NS STRING: the processes (ps) in PID namespace NS or with STRING in their command lines
  ps -eo pidns=,pid=,args= | awk -v ns="$1" -v s="$2" -v me=$$ '$2 != me && ($1 == ns || index($0, s)) && !/ awk -v ns=/'
}
ends_within() { # SECONDS T0: waits for the launcher; sets status and seconds (from T0)
  local i
  for i in $(seq 1 $(($1 * 20))); do kill -0 "$launcher" 2> /dev/null || break; sleep 0.05; done
  kill -0 "$launcher" 2> /dev/null && { kill -KILL "$launcher"; fail "the launcher did not end within $1 s"; }
  status=0
  wait "$launcher" || status=$?
  seconds=$(since "$2")
}
nothing_left() { # NS STRING: no process of the run within 2 s of the launcher's end
  local i l
  for i in $(seq 1 40); do
    l=$(left "$1" "$2")
    [ -z "$l" ] && return 0
    sleep 0.05
  done
  echo "$l"
  fail "processes of the run outlived the launcher"
}
expect() { # LOG TEXT: the launcher's output says TEXT
  grep -qF -- "$2" "$1" || { cat "$1"; fail "no '$2' in the launcher's output"; }
}
stops() { # LOG STRING PATTERN PROGRAM SIGNAL [NAME]: SIGKILL to the daemon NAME (its command line
  # matches PATTERN): PROGRAM exits 1 naming it; or SIGTERM to PROGRAM: it exits 143 saying so.
  # Within 10 s, and nothing of the run (in its PID namespace, or with STRING) is left.
  local victim ns t0 want=1 text="$4: ${6:-} (pid "
  victim=$(pid_of "$3")
  ns=$(namespace_of "$victim")
  [ "$5" = KILL ] || { victim=$launcher want=143 text="$4: interrupted by SIGTERM; stopping every daemon"; }
  t0=$(now)
  kill "-$5" "$victim"
  ends_within 10 "$t0"
  [ "$status" = "$want" ] || { cat "$1"; fail "$4 exited $status, not $want"; }
  expect "$1" "$text"
  [ "$5" != KILL ] || expect "$1" "was killed by signal 9 (KILL); stopping the other daemons"
  nothing_left "$ns" "$2"
}

case "$mode" in
daemon_kill)
  launch "$tmp/out" "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 300 "${fast[@]}"
  until_line "$tmp/out" '^episode' 3
  stops "$tmp/out" "$tmp/run" "dfq-trainer .*--run $tmp/run" dfq-run KILL trainer
  expect "$tmp/out" "the last lines of $tmp/run/logs/trainer.log:"
  grep -q "^STOPPED at episode [0-9]* of 300: trainer (pid [0-9]*) was killed by signal 9 (KILL); dfq-run --resume --out $tmp/run continues it$" "$tmp/run/summary.txt" ||
    { cat "$tmp/run/summary.txt"; fail "summary.txt does not say why the run stopped"; }
  grep -A6 'was killed' "$tmp/out"
  tail -n 1 "$tmp/run/summary.txt"
  echo "PASS: trainer SIGKILLed: dfq-run exited 1 after $seconds s, nothing of the run left"
  ;;

full_disk)
  mkdir "$tmp/disk"
  ns_cmd=(unshare -m)
  [ "$(id -u)" -eq 0 ] || ns_cmd=(unshare --user --map-root-user -m)
  t0=$(now)
  launch "$tmp/out" "${ns_cmd[@]}" bash -c 'mount -t tmpfs -o size=2m tmpfs "$1" && shift && exec "$@"' _ "$tmp/disk" \
    "$root/tools/dfq-run" --build "$build" --out "$tmp/disk/run" --episodes 300 "${fast[@]}"
  until_line "$tmp/out" '^dfq-agent:' 1
  trainer=$(pid_of "dfq-trainer .*--run $tmp/disk/run")
  ns=$(namespace_of "$trainer")
  while kill -0 "$trainer" 2> /dev/null; do sleep 0.05; done
  t1=$(now)
  ends_within 10 "$t1"
  [ "$status" = 1 ] || { cat "$tmp/out"; fail "dfq-run exited $status, not 1"; }
  expect "$tmp/out" "dfq-run: trainer (pid "
  expect "$tmp/out" "exited with status 1; stopping the other daemons"
  grep -q "dfq-trainer: update failed: cannot write $tmp/disk/run/models/[a-z0-9-]*\.dfq: No space left on device; stopping" "$tmp/out" ||
    { cat "$tmp/out"; fail "the trainer's message does not name the file and the reason"; }
  nothing_left "$ns" "$tmp/disk/run"
  grep -A6 'exited with status 1' "$tmp/out"
  echo "PASS: full disk: the trainer exited 1 naming the file; dfq-run exited 1 $seconds s later" \
       "($(since "$t0") s after its start), nothing of the run left"
  ;;

sigterm)
  launch "$tmp/out" "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 300 "${fast[@]}"
  until_line "$tmp/out" '^episode' 3
  stops "$tmp/out" "$tmp/run" "dfq-trainer .*--run $tmp/run" dfq-run TERM
  grep -q "^INTERRUPTED at episode [0-9]* of 300 (SIGTERM)" "$tmp/run/summary.txt" ||
    { cat "$tmp/run/summary.txt"; fail "summary.txt does not say the run was interrupted"; }
  tail -n 1 "$tmp/run/summary.txt"
  echo "PASS: SIGTERM: dfq-run exited 143 after $seconds s, nothing of the run left"
  # SIGKILL: nothing can run in dfq-run's shell, the kernel stops the rest (dfq-netns --pid)
  launch "$tmp/out2" "$root/tools/dfq-run" --build "$build" --out "$tmp/run2" --episodes 300 "${fast[@]}"
  until_line "$tmp/out2" '^episode' 3
  ns=$(namespace_of "$(pid_of "dfq-trainer .*--run $tmp/run2")")
  t0=$(now)
  kill -KILL "$launcher"
  ends_within 10 "$t0"
  [ "$status" = 137 ] || fail "dfq-run exited $status after SIGKILL"
  for _ in $(seq 1 200); do [ -z "$(left "$ns" "$tmp/run2")" ] && break; sleep 0.05; done
  nothing_left "$ns" "$tmp/run2"
  echo "PASS: SIGKILL: every process of the run ended $(since "$t0") s after it"
  ;;

ctrl_c)
  mkfifo "$tmp/tty"
  exec 3<> "$tmp/tty" # what is typed on the terminal
  script -qefc "$(printf '%q ' "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 300 "${fast[@]}")" \
    /dev/null < "$tmp/tty" > "$tmp/out" 2>&1 & # (launch's & would read /dev/null)
  launcher=$!
  until_line "$tmp/out" '^episode' 3
  ns=$(namespace_of "$(pid_of "dfq-trainer .*--run $tmp/run")")
  t0=$(now)
  printf '\003' >&3
  ends_within 10 "$t0"
  [ "$status" = 130 ] || { cat "$tmp/out"; fail "dfq-run exited $status, not 130"; }
  expect "$tmp/out" "dfq-run: interrupted by SIGINT; stopping every daemon"
  grep -q "^INTERRUPTED at episode [0-9]* of 300 (SIGINT)" "$tmp/run/summary.txt" ||
    { cat "$tmp/run/summary.txt"; fail "summary.txt does not say the run was interrupted"; }
  nothing_left "$ns" "$tmp/run"
  tail -n 1 "$tmp/run/summary.txt"
  echo "PASS: Ctrl-C: dfq-run exited 130 after $seconds s, nothing of the run left"
  ;;

refuse)
  # bad values, checked by the daemons (--check-options) before anything is made or started:
  # exit 2, no folder, and the corrected command then runs in that folder
  refused() { # STATUS TEXT FOLDER CMD...: CMD exits STATUS saying TEXT and makes no FOLDER ("": none)
    local want=$1 text=$2 folder=$3 st=0
    shift 3
    mkdir -p "$tmp/tmpdir"
    TMPDIR=$tmp/tmpdir timeout 60 "$@" > "$tmp/bad" 2>&1 || st=$? # (a run let start would time out)
    [ "$st" = "$want" ] || { cat "$tmp/bad"; fail "$* exited $st, not $want"; }
    grep -qF -- "$text" "$tmp/bad" || { cat "$tmp/bad"; fail "$*: no '$text' in its output"; }
    [ -z "$folder" ] || [ ! -e "$folder" ] || fail "$* made $folder"
  }
  refused 2 "bad value 'abc' for noise" "$tmp/run" "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 2 "${fast[@]}" --noise abc
  refused 2 "bad value 'abc' for grid" "$tmp/run" "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 2 "${fast[@]}" --grid abc
  refused 2 "bad value '2' for epsilon" "$tmp/run" "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --epsilon 2
  # what the launchers tell the copy they start again in their namespace, set by hand outside
  # one dfq-netns made, skips no check (in a bare namespace of our own, lo down: were the
  # variables believed, the run would start there, reach no one and not exit 2) and no namespace
  # (below)
  bare_netns=(unshare --net --)
  [ "$(id -u)" = 0 ] || bare_netns=(unshare --user --map-root-user --net --)
  by_hand=("${bare_netns[@]}" env -u DFQ_NETNS_INSIDE DFQ_OPTIONS_CHECKED=1 DFQ_RUN_IN_NETNS=1)
  refused 2 "bad value '2' for epsilon" "$tmp/run" "${by_hand[@]}" "$root/tools/dfq-run" --build "$build" \
    --out "$tmp/run" --epsilon 2
  refused 2 "bad value 'abc' for grid" "$tmp/soak" "${by_hand[@]}" "$root/tools/dfq-soak" --build "$build" \
    --out "$tmp/soak" --grid abc
  refused 2 "bad --topology 'bogus'" "$tmp/run" "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --topology bogus
  refused 2 "bad value 'x' for --step-period" "$tmp/run" "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --step-period x
  refused 2 "bad value 'abc' for grid" "$tmp/soak" "$root/tools/dfq-soak" --build "$build" --out "$tmp/soak" --grid abc
  refused 2 "bad value '11' for noise" "$tmp/soak" "$root/tools/dfq-soak" --build "$build" --out "$tmp/soak" --noise 11
  # an --out whose parent folder is missing: exit 1 at once, nothing made
  refused 1 "cannot create $tmp/nope/deep/run: No such file or directory" "$tmp/nope" \
    "$root/tools/dfq-run" --build "$build" --out "$tmp/nope/deep/run" --episodes 2 "${fast[@]}"
  refused 1 "cannot create $tmp/nope6/a/soak: No such file or directory" "$tmp/nope6" \
    "$root/tools/dfq-soak" --build "$build" --out "$tmp/nope6/a/soak" --episodes 1
  # a file given as --out: "Not a directory", the file as it was; a run right in runs/ makes
  # runs/ itself (dfq_make_out of dfq-layout.sh)
  echo precious > "$tmp/afile"
  refused 1 "cannot create $tmp/afile: Not a directory" "" \
    "$root/tools/dfq-run" --build "$build" --out "$tmp/afile" --episodes 2 "${fast[@]}"
  [ "$(cat "$tmp/afile")" = precious ] || fail "dfq-run changed the file given as --out"
  (
    . "$root/tools/dfq-layout.sh"
    dfq_runs=$tmp/runs # (the project's runs folder, here a new one)
    dfq_make_out test "$tmp/runs/r1" && [ -d "$tmp/runs/r1" ] || fail "dfq_make_out in a new runs folder"
  )
  [ -z "$(ls -A "$tmp/tmpdir")" ] || fail "the check left $(ls "$tmp/tmpdir") in TMPDIR"
  # the corrected command runs, started with those variables in that bare namespace too: it goes
  # into a namespace of its own (believed, it would run in the bare one, lo down, and fail)
  "${by_hand[@]}" "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 2 "${fast[@]}" > "$tmp/out" 2>&1 ||
    { cat "$tmp/out"; fail "dfq-run failed"; }
  st=0
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --episodes 2 "${fast[@]}" > "$tmp/out2" 2>&1 || st=$?
  [ "$st" = 2 ] || { cat "$tmp/out2"; fail "dfq-run on a folder holding a run exited $st, not 2"; }
  grep -qF "dfq-run: $tmp/run holds a run already ($tmp/run/run-options); --resume continues it" "$tmp/out2" ||
    { cat "$tmp/out2"; fail "no message naming the folder"; }
  cat "$tmp/out2"
  st=0
  "$root/tools/dfq-run" --build "$build" --out "$tmp/none" --resume > "$tmp/out3" 2>&1 || st=$?
  [ "$st" = 2 ] || { cat "$tmp/out3"; fail "--resume of nothing exited $st, not 2"; }
  cat "$tmp/out3"
  [ ! -e "$tmp/none" ] || fail "--resume of nothing created $tmp/none"
  echo "PASS: bad values refused before anything started (exit 2), a missing parent of --out (exit 1)," \
       "a folder holding a run refused (exit 2), --resume of none refused (exit 2)"
  ;;

resume)
  dfqlog=$build/daemons/trainer/dfq-log
  "$root/tools/dfq-run" --build "$build" --out "$tmp/whole" --episodes 20 "${fast[@]}" > "$tmp/whole.out" 2>&1 ||
    { cat "$tmp/whole.out"; fail "the uninterrupted run failed"; }
  launch "$tmp/part.out" "$root/tools/dfq-run" --build "$build" --out "$tmp/part" --episodes 20 "${fast[@]}"
  until_line "$tmp/part.out" '^episode' 8
  kill -TERM "$launcher"
  ends_within 10 "$(now)"
  [ "$status" = 143 ] || { cat "$tmp/part.out"; fail "the interrupted run exited $status"; }
  k=$(awk -F, 'NR > 1 { e = $1 } END { print e }' "$tmp/part/curve.csv")
  grep "^INTERRUPTED at episode $k of 20" "$tmp/part/summary.txt" || fail "summary.txt: no INTERRUPTED at episode $k"
  stored=$("$dfqlog" check "$tmp/part/transitions.lcmlog")
  echo "interrupted after episode $k: $stored"
  "$root/tools/dfq-run" --build "$build" --out "$tmp/part" --resume > "$tmp/resume.out" 2>&1 ||
    { cat "$tmp/resume.out"; fail "dfq-run --resume failed"; }
  grep "^dfq-run: resuming after episode $k of 20" "$tmp/resume.out" || fail "no resuming line"
  grep -q "^resumed after episode $k$" "$tmp/part/summary.txt" || fail "summary.txt does not say it was resumed"
  [ "$(cut -d, -f1 "$tmp/part/curve.csv" | tail -n +2 | tr '\n' ' ')" = "$(seq 1 20 | tr '\n' ' ')" ] ||
    { cat "$tmp/part/curve.csv"; fail "the resumed curve does not hold episodes 1..20 once each"; }
  # the same curve up to the interruption (sync mode, the same seeds)
  diff <(cut -d, -f1-8 "$tmp/whole/curve.csv" | head -n $((k + 1))) <(cut -d, -f1-8 "$tmp/part/curve.csv" | head -n $((k + 1))) ||
    fail "the first $k episodes differ from the uninterrupted run's"
  check=$("$dfqlog" check "$tmp/part/transitions.lcmlog" --compare "$tmp/part/agent-spool.lcmlog") ||
    { echo "$check"; fail "the trainer's log lacks a transition of the agent's spool"; }
  echo "$check"
  n=$(sed -n 's/.*contiguous 1\.\.\([0-9]*\),.*/\1/p' <<<"$check" | head -n 1)
  steps=$(grep -h '^episode *[0-9]*: *[0-9]* steps' "$tmp/part/logs/agent.log" | awk '{ s += $3 } END { print s }')
  echo "steps of the agent's episodes (both sessions, the interrupted one's partial episode not counted): $steps; transitions stored: $n"
  [ "$n" -ge "$steps" ] || fail "the trainer stored $n transitions, the agent's episodes had $steps steps"
  same=$(diff <(cut -d, -f1-8 "$tmp/whole/curve.csv") <(cut -d, -f1-8 "$tmp/part/curve.csv") | grep -c '^>' || true)
  echo "uninterrupted and resumed curves: episodes 1..$k identical, $same of the $((20 - k)) later rows differ"
  echo "PASS: interrupted at episode $k (exit 143, summary says so), resumed to 20; curve identical up to $k"
  ;;

camera)
  tiny="--pretrain-epochs 2 --pretrain-epochs-local 2 --finetune-epochs 5 --first-training 40"
  launch "$tmp/out" env DFQ_BUILD_DIR="$build" "$root/tools/dfq-camera-run" --out "$tmp/run" --episodes 200 --threads 1 \
    --trainer-args "$tiny"
  until_line "$tmp/out" '^episode' 2
  stops "$tmp/out" "$tmp/run" "dfq-camera .*--stats $tmp/run/camera-stats.txt" dfq-camera-run KILL dfq-camera
  grep "^STOPPED at episode [0-9]* of 200: dfq-camera (pid [0-9]*) was killed by signal 9 (KILL)$" "$tmp/run/summary.txt" ||
    { cat "$tmp/run/summary.txt"; fail "summary.txt does not say why the run stopped"; }
  echo "PASS: dfq-camera SIGKILLed: dfq-camera-run exited 1 after $seconds s, nothing left (Xvfb included)"
  launch "$tmp/out2" env DFQ_BUILD_DIR="$build" "$root/tools/dfq-camera-run" --out "$tmp/run2" --episodes 200 --threads 1 \
    --trainer-args "$tiny"
  until_line "$tmp/out2" '^episode' 2
  stops "$tmp/out2" "$tmp/run2" "dfq-camera .*--stats $tmp/run2/camera-stats.txt" dfq-camera-run TERM
  grep "^INTERRUPTED at episode [0-9]* of 200 (SIGTERM)$" "$tmp/run2/summary.txt" ||
    { cat "$tmp/run2/summary.txt"; fail "summary.txt does not say the run was interrupted"; }
  echo "PASS: SIGTERM: dfq-camera-run exited 143 after $seconds s, nothing left"
  ;;

camera_refuse)
  "$build/tools/dfq-experiment" --out "$tmp/exp" --episodes 1 --first-training 60 --pretrain-epochs 2 \
    --pretrain-epochs-local 2 --finetune-epochs 2 --threads 1 > "$tmp/exp.out" 2>&1 || { cat "$tmp/exp.out"; fail "dfq-experiment failed"; }
  listing() { (cd "$tmp/exp" && find . -printf '%p %s %T@\n' | sort && find . -type f -exec md5sum {} + | sort); }
  before=$(listing)
  camera_run() { # WANT TEXT ARGS...: dfq-camera-run ARGS exits WANT saying TEXT
    local want=$1 text=$2 st=0
    shift 2
    env DFQ_BUILD_DIR="$build" "$@" > "$tmp/out" 2>&1 || st=$?
    [ "$st" = "$want" ] || { cat "$tmp/out"; fail "$* exited $st, not $want"; }
    grep -qF -- "$text" "$tmp/out" || { cat "$tmp/out"; fail "$*: no '$text'"; }
  }
  # outside, and as the copy started again inside its namespace (the display does not exist:
  # a run that started would fail at once)
  for inner in 0 1; do
    wrap=()
    [ "$inner" = 0 ] || wrap=("$root/tools/dfq-netns" --pid env DFQ_CAMERA_RUN_INNER=1)
    camera_run 2 "dfq-camera-run: $tmp/exp holds a run already ($tmp/exp/curve.csv); choose another --out" \
      "${wrap[@]}" "$root/tools/dfq-camera-run" --out "$tmp/exp" --display :dfq-none --episodes 1
    [ "$(listing)" = "$before" ] || { diff <(echo "$before") <(listing); fail "the refused run's folder changed"; }
  done
  camera_run 1 "dfq-camera-run: cannot create $tmp/none/run: No such file or directory" \
    "$root/tools/dfq-camera-run" --out "$tmp/none/run" --display :dfq-none --episodes 1
  [ ! -e "$tmp/none" ] || fail "--out under a missing parent made $tmp/none"
  camera_run 2 "dfq-camera-run: --out needs a value" "$root/tools/dfq-camera-run" --episodes 1 --out
  # a bad value for a daemon: refused by that daemon (--check-options) before anything is made
  camera_run 2 "bad value '2' for epsilon" "$root/tools/dfq-camera-run" --out "$tmp/cam1" --display :dfq-none --epsilon 2
  camera_run 2 "bad value 'abc' for --grid" "$root/tools/dfq-camera-run" --out "$tmp/cam1" --display :dfq-none \
    --trainer-args "--grid abc"
  # the check gives each daemon what the run gives it: the agent's --curve with --resume too
  # (the run then starts, and ends at the missing display)
  camera_run 1 "cannot open the X display ':dfq-none'" "$root/tools/dfq-camera-run" --out "$tmp/cam2" \
    --display :dfq-none --episodes 1 --agent-args "--resume"
  camera_run 2 "bad value 'abc' for --crop" "$root/tools/dfq-camera-run" --out "$tmp/cam1" --display :dfq-none --crop abc
  camera_run 2 "bad --fps 'abc'" "$root/tools/dfq-camera-run" --out "$tmp/cam1" --display :dfq-none --fps abc
  camera_run 2 "bad --trainer-nice '30'" "$root/tools/dfq-camera-run" --out "$tmp/cam1" --display :dfq-none --trainer-nice 30
  [ ! -e "$tmp/cam1" ] || fail "dfq-camera-run made $tmp/cam1 for options a daemon refuses"
  camera_run 2 "dfq-camera-run: unknown option --bogus" "$root/tools/dfq-camera-run" --episodes 1 --bogus
  camera_run 0 "dfq-camera-run: the paper's camera experiment" "$root/tools/dfq-camera-run" --episodes 5 --help
  echo "PASS: a folder holding a run refused (exit 2, its files untouched), a missing parent (exit 1), bad options (exit 2, the daemons' too), a late --help"
  ;;

soak)
  launch "$tmp/out" "$root/tools/dfq-soak" --build "$build" --out "$tmp/soak" --episodes 100 --interval 1:2 \
    --restart-delay 0.2:0.5 --first-training 60 --pretrain-epochs 4 --finetune-epochs 8
  until_line "$tmp/out" 'kill [0-9]*:' 2
  stops "$tmp/out" "$tmp/soak" "dfq-agent .*--curve $tmp/soak/run/curve.csv" dfq-soak TERM
  grep "^dfq-soak: interrupted by SIGTERM at [0-9.]* s, episode [0-9]*; no checks$" "$tmp/soak/soak.txt" ||
    fail "soak.txt does not say the soak was interrupted"
  echo "PASS: SIGTERM during the kill schedule: dfq-soak exited 143 after $seconds s, nothing left"
  # its undisturbed reference run (a dfq-run of its own) stops as quickly
  launch "$tmp/out2" "$root/tools/dfq-soak" --build "$build" --out "$tmp/soak2" --episodes 8 --trainer-kills 1 \
    --agent-kills 0 --render-kills 0 --interval 1:1 --restart-delay 0.2:0.2 --evals 1 --first-training 60 \
    --pretrain-epochs 4 --finetune-epochs 8
  until_line "$tmp/out2" 'the undisturbed run' 1
  until_line "$tmp/soak2/reference/logs/agent.log" '^episode' 1
  stops "$tmp/out2" "$tmp/soak2" "dfq-agent .*--curve $tmp/soak2/reference/curve.csv" dfq-soak TERM
  echo "PASS: SIGTERM during the undisturbed run: dfq-soak exited 143 after $seconds s, nothing left"
  ;;
*)
  echo "usage: test_launchers.sh daemon_kill|full_disk|sigterm|ctrl_c|refuse|resume|camera|camera_refuse|soak BUILD_DIR" >&2
  exit 2
  ;;
esac
