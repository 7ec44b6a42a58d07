#!/usr/bin/env bash
# test_tool_files.sh: the tools and daemons check what they read and what they write before
# they write anything, never overwrite what a user recorded, and name the file and the
# operating system's reason of a failure:
#   - dfq-agent: a --curve that holds a curve is refused without --resume (exit 2) and left
#     as it was; the curve and the spool are opened only once the buses exist;
#   - dfq-dataset: an existing --out is refused, --png-dir is checked before --out is opened;
#   - dfq-video: a truncated log is refused as dfq-train-ae refuses it, --out checked first;
#   - dfq-run-report, dfq-camera-report, dfq-log, dfq-camera: missing and unreadable inputs
#     and unwritable folders named with the reason; dfq-log replay and the reports write
#     nothing when their input cannot be read;
#   - dfq-train-ae refuses an existing --out; dfq-trainer refuses a bad --topology before it
#     makes its folder, and a folder of dfq-experiment's.
# Usage: test_tool_files.sh BUILD_DIR
set -u
build=$(cd "$1" && pwd)
root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=shell_check.sh
. "$root/tests/shell_check.sh"
agent=$build/daemons/agent/dfq-agent
dataset=$build/tools/dfq-dataset
video=$build/tools/dfq-video
run_report=$build/tools/dfq-run-report
camera_report=$build/tools/dfq-camera-report
dfqlog=$build/daemons/trainer/dfq-log
camera=$build/daemons/camera/dfq-camera
train_ae=$build/tools/dfq-train-ae
trainer=$build/daemons/trainer/dfq-trainer
nobus=(--lcm-url bogus://) # an LCM instance that cannot be made: the agent fails at its buses

# ---- dfq-agent --curve ----
printf '%s\n' "episode,eval_reward" "1,-20" "2,-18" > "$tmp/curve.csv"
cp "$tmp/curve.csv" "$tmp/curve.orig"
expect 2 "$tmp/curve.csv exists already" "--resume continues it" -- \
  "$agent" "${nobus[@]}" --curve "$tmp/curve.csv" --spool "$tmp/spool.lcmlog"
cmp -s "$tmp/curve.csv" "$tmp/curve.orig" || fail "dfq-agent without --resume changed an existing curve"
[ ! -e "$tmp/spool.lcmlog" ] || fail "dfq-agent refused its --curve but made its --spool"
expect 1 "cannot create the LCM instance" -- "$agent" "${nobus[@]}" --curve "$tmp/curve.csv" --resume
cmp -s "$tmp/curve.csv" "$tmp/curve.orig" || fail "dfq-agent --resume that failed at its buses changed the curve"
expect 1 "cannot create the LCM instance" -- "$agent" "${nobus[@]}" --curve "$tmp/new.csv" --spool "$tmp/spool.lcmlog"
[ ! -e "$tmp/new.csv" ] && [ ! -e "$tmp/spool.lcmlog" ] ||
  fail "dfq-agent wrote its curve or spool before its buses existed: $(ls "$tmp")"
: > "$tmp/empty.csv" # an empty file holds no curve: it is used
expect 1 "cannot create the LCM instance" -- "$agent" "${nobus[@]}" --curve "$tmp/empty.csv"
echo "dfq-agent: an existing curve kept"

# ---- dfq-dataset: both outputs checked first ----
echo precious > "$tmp/x.lcmlog"
expect 2 "$tmp/x.lcmlog exists already" -- "$dataset" --out "$tmp/x.lcmlog" --count 5
[ "$(cat "$tmp/x.lcmlog")" = precious ] || fail "dfq-dataset overwrote an existing --out"
expect 1 "cannot create $tmp/none/d: No such file or directory" -- \
  "$dataset" --out "$tmp/y.lcmlog" --count 5 --png-dir "$tmp/none/d"
echo x > "$tmp/afile"
expect 1 "cannot create $tmp/afile: Not a directory" -- "$dataset" --out "$tmp/y.lcmlog" --count 5 --png-dir "$tmp/afile"
[ ! -e "$tmp/y.lcmlog" ] || fail "dfq-dataset wrote --out before it found --png-dir unusable"
"$dataset" --out "$tmp/obs.lcmlog" --count 20 --png-dir "$tmp/png" --png-count 2 > /dev/null 2>&1 ||
  fail "dfq-dataset into a new --out and --png-dir"
[ "$(ls "$tmp/png" | wc -l)" -eq 4 ] || fail "dfq-dataset wrote $(ls "$tmp/png" | wc -l) PNGs, want 4"
echo "dfq-dataset: outputs checked before either is written"

# ---- dfq-video: a damaged log refused, --out checked ----
head -c 3000 "$tmp/obs.lcmlog" > "$tmp/trunc.lcmlog"
if [ -x "$video" ]; then
  expect 1 "$tmp/trunc.lcmlog is damaged: 954 bytes in 1 region" -- "$video" --log "$tmp/trunc.lcmlog" --out "$tmp/t.avi"
  [ ! -e "$tmp/t.avi" ] || fail "dfq-video wrote a video of a damaged log"
  expect 1 "cannot write $tmp/none/x.avi: No such file or directory" -- "$video" --log "$tmp/obs.lcmlog" --out "$tmp/none/x.avi"
  "$video" --log "$tmp/obs.lcmlog" --out "$tmp/v.avi" > "$tmp/video.out" 2>&1 || fail "dfq-video: $(cat "$tmp/video.out")"
  grep -q "20 frames" "$tmp/video.out" || fail "dfq-video: $(cat "$tmp/video.out")"
  echo "dfq-video: a damaged log refused"
fi

# ---- the reports: inputs first, their reasons and paths ----
"$build/tools/dfq-experiment" --out "$tmp/exp" --episodes 3 --first-training 40 --pretrain-epochs 2 \
  --pretrain-epochs-local 2 --finetune-epochs 2 --threads 1 --topology 30x30,20,2 > /dev/null 2>&1 || fail "dfq-experiment"
mkdir -p "$tmp/r1/models" && cp "$tmp/exp/curve.csv" "$tmp/r1/" && cp "$tmp/exp/models/policy-gen1.dfq" "$tmp/r1/models/latest.dfq"
expect 1 "$tmp/r1/transitions.lcmlog: No such file or directory" -- "$run_report" --run "$tmp/r1"
[ -s "$tmp/r1/learning_curve.png" ] || fail "dfq-run-report drew no learning curve of a run without its log"
echo garbage > "$tmp/r1/transitions.lcmlog"
expect 1 "$tmp/r1/transitions.lcmlog: not an LCM event log" -- "$run_report" --run "$tmp/r1"
mkdir "$tmp/e1"
expect 1 "$tmp/e1/curve.csv: No such file or directory" -- "$run_report" --run "$tmp/e1"
expect 1 "$tmp/e1/curve.csv: No such file or directory" -- "$camera_report" --run "$tmp/e1"
[ -z "$(ls -A "$tmp/e1")" ] || fail "a report on an empty folder wrote $(ls -A "$tmp/e1")"
mkdir "$tmp/c1" && cp "$tmp/exp/curve.csv" "$tmp/c1/"
expect 1 "no images from $tmp/none.lcmlog: No such file or directory" -- "$camera_report" --run "$tmp/c1" --log "$tmp/none.lcmlog"
if [ "$(id -u)" = 0 ] && command -v setpriv > /dev/null; then # a folder the report may not write in
  mkdir -m 755 "$tmp/ro" && cp "$tmp/exp/curve.csv" "$tmp/ro/" && chmod 555 "$tmp/ro" && chmod 755 "$tmp"
  expect 1 "cannot write $tmp/ro/learning_curve.png: Permission denied" -- \
    setpriv --reuid 65534 --regid 65534 --clear-groups "$run_report" --run "$tmp/ro"
fi
echo "the reports: their inputs read first, every failure named"

# ---- dfq-log: one message per failure, replay reads its log first ----
expect 1 "cannot read $tmp/none.lcmlog: No such file or directory" -- "$dfqlog" check "$tmp/obs.lcmlog" --compare "$tmp/none.lcmlog"
[ "$(grep -c "$tmp/none.lcmlog" "$tmp/err")" = 1 ] || fail "dfq-log check --compare: $(cat "$tmp/err")"
expect 1 "cannot read $tmp/none.lcmlog: No such file or directory" -- "$dfqlog" replay "$tmp/none.lcmlog" --run "$tmp/l15"
[ ! -e "$tmp/l15" ] || fail "dfq-log replay of a missing log made $(ls -A "$tmp/l15")"
echo "dfq-log: the log read before the run folder is made"

# ---- dfq-camera: a missing source file ----
if [ -x "$camera" ]; then
  expect 1 "cannot open the source '$tmp/nope.avi': No such file or directory" -- "$camera" --source "$tmp/nope.avi"
  echo "dfq-camera: a missing source named with its reason"
fi

# ---- dfq-train-ae, dfq-trainer: an existing model and a run of another tool kept (a trainer
# that accepted its folder would serve: timeout ends it) ----
mkdir "$tmp/ae" && echo model > "$tmp/ae/autoencoder.dfq"
expect 2 "autoencoder.dfq exists already" -- sh -c 'cd "$1" && exec "$2" --data "$3" --topology 30x30,20,2' \
  sh "$tmp/ae" "$train_ae" "$tmp/obs.lcmlog"
[ "$(cat "$tmp/ae/autoencoder.dfq")" = model ] || fail "dfq-train-ae replaced an existing --out"
expect 2 "bad --topology 'bogus': invalid argument" -- timeout 20 "$trainer" --topology bogus --run "$tmp/tr" --lcm-url memq://
[ ! -e "$tmp/tr" ] || fail "dfq-trainer with a bad --topology made $(ls -A "$tmp/tr")"
ls -A "$tmp/exp" > "$tmp/exp.before"
expect 2 "$tmp/exp already holds a run (options.txt)" -- timeout 20 "$trainer" --run "$tmp/exp" --lcm-url memq://
ls -A "$tmp/exp" | cmp -s - "$tmp/exp.before" || fail "dfq-trainer added to a dfq-experiment run: $(ls -A "$tmp/exp")"
echo "dfq-train-ae, dfq-trainer: nothing replaced, nothing made before the checks"

finish
