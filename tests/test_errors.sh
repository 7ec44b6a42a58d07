#!/usr/bin/env bash
# test_errors.sh: nothing lost, nothing mixed, every failure explained (issue 16). Checks exit
# statuses (usage errors 2, a folder that holds a run too; failures 1) and that messages hold
# the file's name and the
# operating system's reason:
#   - run folders: dfq-experiment (both sensors), dfq-evaluate and dfq-train-ae refuse
#     a folder that holds a run, before any long work; dfq-experiment --resume: 20 episodes
#     straight = 10 + --resume to 20 = the same of an options.txt in the old format (one
#     argument a line) = interrupted (SIGINT) + --resume = killed (SIGKILL) + --resume,
#     curve.csv (its candidate column too) and models byte for byte, a curve.csv without the
#     candidate column resumed in its own columns; a damaged row anywhere in curve.csv refused
#     with the folder unchanged, only a last row without its newline computed again; an
#     interrupted run says so in summary.txt; no -1 sentinel in it; --sensor camera with the
#     renderer's options: 4 episodes = 2 + --resume = --config of its options.txt; camera
#     options refused with the renderer;
#   - dfq-trainer restarted on its run folder with other options lists them and exits 1,
#     unless --force-options;
#   - missing files, folders given as files, a read-only file system (a read-only bind mount),
#     a full disk (a small tmpfs), a file where a folder belongs, permission denied (run as
#     an unprivileged user), a folder that user cannot list refused (not taken for empty);
#     dfq-train-ae checks --out before training, refuses a truncated log and a --train-count
#     beyond the data; dfq-agent refuses an autoencoder as --model;
#   - -h and --help of every program and script in tools/ exit 0 and do nothing else (after
#     other options too); train-autoencoder refuses a bad extra argument before making anything.
# Needs root for the mount namespaces (unshare -m) and setpriv (as CI and ctest run here).
# Usage: test_errors.sh BUILD_DIR
set -u
build=$(cd "$1" && pwd)
root=$(cd "$(dirname "$0")/.." && pwd)
# shellcheck source=shell_check.sh
. "$root/tests/shell_check.sh"
experiment=$build/tools/dfq-experiment
train_ae=$build/tools/dfq-train-ae
agent=$build/daemons/agent/dfq-agent
trainer=$build/daemons/trainer/dfq-trainer
fast=(--first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8 --threads 2)
tiny=(--topology 30x30,20,2 --pretrain-epochs 2 --finetune-epochs 2 --threads 1)
tiny_out=(--out "$tmp/tiny-unused.dfq") # for the checks that fail before training (no model made)

# ---- run folders ----
mkdir -p "$tmp/used" && echo x > "$tmp/used/curve.csv"
expect 2 "$tmp/used already holds a run (curve.csv)" -- "$experiment" --out "$tmp/used" --episodes 5
expect 2 "$tmp/used already holds a run" -- "$experiment" --sensor camera --out "$tmp/used" --episodes 5
if [ -x "$build/tools/dfq-evaluate" ]; then
  expect 2 "$tmp/used already holds a run" -- "$build/tools/dfq-evaluate" --out "$tmp/used"
fi
expect 2 "$tmp/used already holds a run (curve.csv)" -- bash "$root/tools/dfq-combine" --out "$tmp/used" "$tmp/used"
echo x > "$tmp/afile"
expect 1 "cannot create $tmp/afile: Not a directory" -- "$experiment" --out "$tmp/afile"
expect 1 "cannot create $tmp/none/run: No such file or directory" -- "$experiment" --out "$tmp/none/run"
mkdir "$tmp/empty" # an empty folder is used
"$experiment" --out "$tmp/empty" --episodes 1 "${fast[@]}" > /dev/null 2>&1 || fail "an empty --out folder is refused"

"$experiment" --out "$tmp/straight" --episodes 20 "${fast[@]}" > "$tmp/straight.log" 2>&1 ||
  fail "dfq-experiment 20 episodes: $(tail -n 3 "$tmp/straight.log")"
"$experiment" --out "$tmp/resumed" --episodes 10 "${fast[@]}" > /dev/null 2>&1 || fail "dfq-experiment 10 episodes"
expect 2 "already holds 10 episodes" -- "$experiment" --resume "$tmp/resumed" --episodes 10
expect 2 "--resume DIR takes only --episodes N" -- "$experiment" --resume "$tmp/resumed" --noise 0
expect 2 "cannot resume $tmp/used: $tmp/used/options.txt: No such file or directory" -- "$experiment" --resume "$tmp/used"
"$experiment" --resume "$tmp/resumed" --episodes 20 > "$tmp/resume.log" 2>&1 ||
  fail "--resume to 20: $(tail -n 3 "$tmp/resume.log")"
# snapshot DIR: every entry of DIR with its size, time and (files) contents
snapshot() { (cd "$1" && find . -printf '%p %s %T@\n' | sort && find . -type f -exec sha1sum {} + | sort); }
# a damaged curve.csv: refused, nothing changed; only a last row without its newline is cut
cp -r "$tmp/resumed" "$tmp/damaged"
sed -i '3s/^\(2,[^,]*,[^,]*\),.*/\1/' "$tmp/damaged/curve.csv" # row 2 cut short, rows 3..20 intact
snapshot "$tmp/damaged" > "$tmp/damaged.before"
expect 1 "cannot resume from $tmp/damaged/curve.csv: line 3 is damaged" "$tmp/damaged is left as it was" -- \
  "$experiment" --resume "$tmp/damaged" --episodes 21
snapshot "$tmp/damaged" | cmp -s - "$tmp/damaged.before" || fail "a refused --resume changed its folder"
cp -r "$tmp/resumed" "$tmp/garbage"
{ head -c 120 "$tmp/resumed/curve.csv"; echo zz; } > "$tmp/garbage/curve.csv"
snapshot "$tmp/garbage" > "$tmp/garbage.before"
expect 1 "cannot resume from $tmp/garbage/curve.csv: line 2 is damaged" -- "$experiment" --resume "$tmp/garbage" --episodes 21
snapshot "$tmp/garbage" | cmp -s - "$tmp/garbage.before" || fail "a refused --resume changed its folder"
cp -r "$tmp/resumed" "$tmp/cutrow"
head -c -5 "$tmp/resumed/curve.csv" > "$tmp/cutrow/curve.csv" # row 20 without its newline
"$experiment" --resume "$tmp/cutrow" --episodes 20 > "$tmp/cutrow.log" 2>&1 || fail "--resume of a cut row: $(tail -n 3 "$tmp/cutrow.log")"
grep -q "its last row, cut by a kill, is computed again" "$tmp/cutrow.log" || fail "--resume does not say it computes the cut row again"
cmp -s <(cut -d, -f1-8,10 "$tmp/resumed/curve.csv") <(cut -d, -f1-8,10 "$tmp/cutrow/curve.csv") ||
  fail "cutrow: curve.csv differs from the uncut run's"
# a run folder of the code before options.txt was a config file: one argument a line
"$experiment" --out "$tmp/oldform" --episodes 10 "${fast[@]}" > /dev/null 2>&1 || fail "dfq-experiment 10 episodes"
{ echo "# the options of this run, one argument a line (dfq-experiment --resume reads them)"
  printf '%s\n' --episodes 10 "${fast[@]}"; } > "$tmp/oldform/options.txt"
"$experiment" --resume "$tmp/oldform" --episodes 20 > "$tmp/oldform.log" 2>&1 ||
  fail "--resume of an argument-per-line options.txt: $(tail -n 3 "$tmp/oldform.log")"
grep -q "episode   10: .*(replayed, as stored)" "$tmp/resume.log" || fail "--resume does not replay episode 10"
# a curve.csv of the code before its candidate column: resumed in its own 9 columns
"$experiment" --out "$tmp/oldcurve" --episodes 10 "${fast[@]}" > /dev/null 2>&1 || fail "dfq-experiment 10 episodes"
cut -d, -f1-9 "$tmp/oldcurve/curve.csv" > "$tmp/oldcurve.csv" && mv "$tmp/oldcurve.csv" "$tmp/oldcurve/curve.csv"
"$experiment" --resume "$tmp/oldcurve" --episodes 20 > "$tmp/oldcurve.log" 2>&1 ||
  fail "--resume of a curve.csv without the candidate column: $(tail -n 3 "$tmp/oldcurve.log")"
awk -F, 'NF != 9 { bad++ } END { exit bad > 0 }' "$tmp/oldcurve/curve.csv" ||
  fail "--resume of a 9-column curve.csv mixed in other rows"
cmp -s <(cut -d, -f1-8 "$tmp/straight/curve.csv") <(cut -d, -f1-8 "$tmp/oldcurve/curve.csv") ||
  fail "oldcurve: curve.csv differs from the uninterrupted run's"
# the camera sensor takes every option of the renderer's, --resume too
cam=(--sensor camera --size 40x30 --topology 40x30,20,2 --first-training 40 --pretrain-epochs 2 --finetune-epochs 2
     --threads 1 --unhit zero --candidates 2 --starts centres --approximator grid)
"$experiment" --out "$tmp/cam4" --episodes 4 "${cam[@]}" > "$tmp/cam4.log" 2>&1 || fail "camera: $(tail -n 3 "$tmp/cam4.log")"
"$experiment" --out "$tmp/cam2" --episodes 2 "${cam[@]}" > /dev/null 2>&1 || fail "camera, 2 episodes"
"$experiment" --config "$tmp/cam2/options.txt" --episodes 4 --out "$tmp/camconfig" > /dev/null 2>&1 ||
  fail "camera --config options.txt"
"$experiment" --resume "$tmp/cam2" --episodes 4 > "$tmp/cam2.log" 2>&1 || fail "camera --resume: $(tail -n 3 "$tmp/cam2.log")"
grep -q "kept candidate [12] of 2" "$tmp/cam4.log" || fail "camera: --candidates 2 not used"
cmp -s <(cut -d, -f1-8 "$tmp/cam4/curve.csv") <(cut -d, -f1-8 "$tmp/cam2/curve.csv") || fail "camera: resumed curve differs"
cmp -s <(cut -d, -f1-8 "$tmp/cam4/curve.csv") <(cut -d, -f1-8 "$tmp/camconfig/curve.csv") ||
  fail "camera: the run of its --config options.txt differs"
for f in "$tmp"/cam4/models/*.dfq; do
  cmp -s "$f" "$tmp/cam2/models/$(basename "$f")" || fail "camera: resumed $(basename "$f") differs"
done
[ -s "$tmp/cam2/observations.png" ] || fail "camera: no observations.png"
expect 2 "--barrel is an option of --sensor camera" -- "$experiment" --out "$tmp/nofolder" --barrel 0
expect 2 "the topology takes 4800 inputs, the camera sensor gives 40x30 = 1200 pixels" -- \
  "$experiment" --out "$tmp/nofolder" --sensor camera --size 40x30 --topology 80x60,20,2
expect 2 "bad value 'sonar' for --sensor" -- "$experiment" --out "$tmp/nofolder" --sensor sonar
expect 2 "bad --topology 'garbage': invalid argument" -- "$experiment" --out "$tmp/nofolder" --topology garbage
expect 2 "bad --topology '30x30,0,2': invalid argument" -- "$experiment" --out "$tmp/nofolder" --topology 30x30,0,2
expect 2 "--noise of --sensor camera is at most 1" -- "$experiment" --out "$tmp/nofolder" --sensor camera --noise 2
expect 2 "--task slotcar takes --sensor render" -- "$experiment" --out "$tmp/nofolder" --task slotcar --sensor camera
# the slot car through the same driver: its 48 x 32 images, velocity features
"$experiment" --out "$tmp/car" --task slotcar --topology 48x32,20,2 --velocity --episodes 3 --first-training 60 \
  --pretrain-epochs 2 --finetune-epochs 2 --threads 1 > "$tmp/car.log" 2>&1 || fail "slotcar: $(tail -n 3 "$tmp/car.log")"
[ "$(wc -l < "$tmp/car/curve.csv")" -eq 4 ] && [ -s "$tmp/car/models/policy-gen1.dfq" ] ||
  fail "slotcar: no curve of 3 episodes or no model: $(tail -n 3 "$tmp/car.log")"
grep -q "/24 successes" "$tmp/car.log" || fail "slotcar: not evaluated from its 24 starts"
[ ! -e "$tmp/nofolder" ] || fail "a refused run created its folder"
# start_run NAME ROWS: a 20-episode run in $tmp/NAME, back when curve.csv has ROWS lines
start_run() {
  "$experiment" --out "$tmp/$1" --episodes 20 "${fast[@]}" > "$tmp/$1.log" 2>&1 &
  pid=$!
  for _ in $(seq 200); do
    [ "$(wc -l 2> /dev/null < "$tmp/$1/curve.csv" || echo 0)" -ge "$2" ] && break
    sleep 0.05
  done
}
start_run sigkill 5
kill -KILL "$pid"
wait "$pid" 2> /dev/null
grep -q "^status: INCOMPLETE (running, or killed)" "$tmp/sigkill/summary.txt" || fail "summary.txt after SIGKILL"
"$experiment" --resume "$tmp/sigkill" > "$tmp/resume3.log" 2>&1 || fail "--resume after SIGKILL: $(tail -n 3 "$tmp/resume3.log")"
start_run killed 7 # Ctrl-C after the 6th episode
grep -q "^status: INCOMPLETE (running, or killed) after episode 0 of 20: the run is incomplete" "$tmp/killed/summary.txt" ||
  fail "summary.txt of a running run: $(cat "$tmp/killed/summary.txt")"
kill -INT "$pid"
wait "$pid"
done_before=$(($(wc -l < "$tmp/killed/curve.csv") - 1))
[ "$done_before" -lt 20 ] || fail "the run ended before it could be interrupted"
grep -q "^status: INTERRUPTED after episode $done_before of 20: the run is incomplete; dfq-experiment --resume $tmp/killed continues it" \
  "$tmp/killed/summary.txt" || fail "summary.txt of an interrupted run: $(tail -n 1 "$tmp/killed/summary.txt")"
"$experiment" --resume "$tmp/killed" > "$tmp/resume2.log" 2>&1 || fail "--resume after SIGINT: $(tail -n 3 "$tmp/resume2.log")"
for run in resumed oldform killed sigkill; do
  cmp -s <(cut -d, -f1-8,10 "$tmp/straight/curve.csv") <(cut -d, -f1-8,10 "$tmp/$run/curve.csv") ||
    fail "$run: curve.csv (without its seconds) differs from the uninterrupted run's"
  for f in "$tmp"/straight/models/*.dfq; do
    cmp -s "$f" "$tmp/$run/models/$(basename "$f")" || fail "$run: $(basename "$f") differs"
  done
  grep -q "^status: complete after episode 20 of 20" "$tmp/$run/summary.txt" || fail "$run: summary.txt not complete"
done
[ "$(wc -l < "$tmp/straight/curve.csv")" -eq 21 ] || fail "curve.csv of 20 episodes has $(wc -l < "$tmp/straight/curve.csv") lines"
# the candidate column: 1 where the generation counts up, -1 or 0 where it stays
awk -F, 'NR == 1 { if ($10 != "candidate") exit 1; g = 0; next }
  { if (($5 != g) != ($10 == 1) || ($10 != 0 && $10 != 1 && $10 != -1)) exit 1; g = $5 }' \
  "$tmp/straight/curve.csv" || fail "curve.csv's candidate column does not mark the generations"
grep -q ',1$' "$tmp/straight/curve.csv" || fail "curve.csv marks no new feature space"

n_models=$(ls "$tmp"/straight/models/*.dfq | wc -l)
[ "$n_models" -ge 4 ] || fail "only $n_models models to compare"
grep -q "first >= -5.6 never reached" "$tmp/straight/summary.txt" || fail "no 'never reached': $(head -n 1 "$tmp/straight/summary.txt")"
grep -q "episode -1" "$tmp/straight/summary.txt" && fail "a -1 sentinel in summary.txt"
echo "run folders: refused when used; 20 straight = 10 + resume = SIGINT after $done_before + resume = SIGKILL + resume ($n_models models)"

# ---- dfq-trainer: other options on its run folder ----
# serve_briefly ARGS...: the trainer on $tmp/trainer until it serves, then SIGTERM
serve_briefly() {
  "$trainer" --run "$tmp/trainer" --lcm-url memq:// --quiet "$@" > "$tmp/trainer.out" 2>&1 &
  local pid=$! rc
  for _ in $(seq 200); do
    grep -q "serving" "$tmp/trainer.out" && break
    sleep 0.05
  done
  kill -TERM "$pid"
  wait "$pid"
  rc=$?
  grep -q "serving" "$tmp/trainer.out" && [ "$rc" -eq 0 ] || fail "the trainer $* did not serve: $(cat "$tmp/trainer.out")"
}
serve_briefly --grid 20
expect 2 "$tmp/trainer holds a run with other options" "grid_cells: the run's 20, now 30" "seed: the run's 1, now 4" \
  "--force-options" -- "$trainer" --run "$tmp/trainer" --lcm-url memq:// --grid 30 --seed 4 --quiet
grep -q "^grid_cells=20$" "$tmp/trainer/trainer-config.txt" || fail "a refused trainer rewrote trainer-config.txt"
serve_briefly --grid 30 --force-options
grep -q "^grid_cells=30$" "$tmp/trainer/trainer-config.txt" || fail "--force-options did not rewrite trainer-config.txt"
grep -q "^finetune_stop=" "$tmp/trainer/trainer-config.txt" && fail "trainer-config.txt names the stopping rule that is off"
serve_briefly --grid 30 --finetune-stop 1e-3 --force-options
grep -q "^finetune_stop=0.001$" "$tmp/trainer/trainer-config.txt" && grep -q "^finetune_patience=10$" "$tmp/trainer/trainer-config.txt" ||
  fail "trainer-config.txt does not record --finetune-stop: $(cat "$tmp/trainer/trainer-config.txt")"
head -n 1 "$tmp/trainer/updates.csv" | grep -q ",kept_previous,finetune_epochs$" || fail "updates.csv: no last column finetune_epochs"
grep -q "^kernel_bandwidth=" "$tmp/trainer/trainer-config.txt" && fail "trainer-config.txt names the default bandwidth"
serve_briefly --grid 30 --approximator kernel --force-options # the default bandwidth: no line, as before it was an option
grep -q "^kernel_bandwidth=" "$tmp/trainer/trainer-config.txt" && fail "trainer-config.txt names the default bandwidth"
serve_briefly --grid 30 --approximator kernel
expect 2 "kernel_bandwidth: the run's (none), now 0.029999999999999999" -- \
  "$trainer" --run "$tmp/trainer" --lcm-url memq:// --grid 30 --approximator kernel --bandwidth 0.03 --quiet

# ---- files: missing, folders, read-only, full, permission ----
"$build/tools/dfq-dataset" --count 60 --seed 1 --out "$tmp/obs.lcmlog" > /dev/null 2>&1 || fail "dfq-dataset"
expect 1 "$tmp/missing.lcmlog: No such file or directory" -- "$train_ae" --data "$tmp/missing.lcmlog" "${tiny_out[@]}" "${tiny[@]}"
expect 1 "$tmp/used: Is a directory" -- "$train_ae" --data "$tmp/used" "${tiny_out[@]}" "${tiny[@]}"
expect 1 "cannot write $tmp/used: Is a directory" -- "$train_ae" --data "$tmp/obs.lcmlog" --out "$tmp/used" "${tiny[@]}"
expect 1 "cannot write $tmp/afile/m.dfq: Not a directory" -- "$train_ae" --data "$tmp/obs.lcmlog" --out "$tmp/afile/m.dfq" "${tiny[@]}"
grep -q "training on" "$tmp/out" && fail "dfq-train-ae trained before it found --out unwritable"
expect 1 "--train-count 61 but $tmp/obs.lcmlog holds 60 observations" -- "$train_ae" --data "$tmp/obs.lcmlog" --train-count 61 "${tiny_out[@]}" "${tiny[@]}"
expect 1 "none is left to test on" -- "$train_ae" --data "$tmp/obs.lcmlog" --train-count 60 "${tiny_out[@]}" "${tiny[@]}"
size=$(stat -c %s "$tmp/obs.lcmlog")
head -c $((size - 100)) "$tmp/obs.lcmlog" > "$tmp/cut.lcmlog"
expect 1 "$tmp/cut.lcmlog is damaged" "truncated or corrupt" "59 whole observations besides them" -- \
  "$train_ae" --data "$tmp/cut.lcmlog" --out "$tmp/m.dfq" "${tiny[@]}"
"$train_ae" --data "$tmp/obs.lcmlog" --train-count 50 --out "$tmp/ae.dfq" --report-dir "$tmp/report" \
  --codes "$tmp/codes.csv" "${tiny[@]}" > /dev/null 2>&1 || fail "dfq-train-ae on a whole log"
# --codes: a header, then 50 training and 10 test rows, codes in (0, 1), each image's true
# state: dfq-dataset's images 0..24 are the 25 free pixels of the bottom row (x = 0.1 m and on at
# 5 px/m, y = 0.1 m), 25..49 the next row's; the test rows are images 50..59 (50 at 0.1, 0.5)
awk -F, 'NR == 1 { ok = $0 == "set,observation,z1,z2,x,y"; next }
  { n++; want = n <= 50 ? "train" : "test"; i = n <= 50 ? n - 1 : n - 51
    ok = ok && $1 == want && $2 == i && $3 > 0 && $3 < 1 && $4 > 0 && $4 < 1 && $5 > 0 && $5 < 6 && $6 > 0 && $6 < 6 }
  n == 1 { ok = ok && $5 == 0.1 && $6 == 0.1 } n == 25 { ok = ok && $5 == 5.9 && $6 == 0.1 }
  n == 26 { ok = ok && $5 == 0.1 && $6 == 0.3 }
  n == 51 { ok = ok && $5 == 0.1 && $6 == 0.5 }
  END { exit !(ok && n == 60) }' "$tmp/codes.csv" || fail "dfq-train-ae --codes: $(head -n 3 "$tmp/codes.csv")"
expect 1 "cannot write $tmp/used: Is a directory" -- "$train_ae" --data "$tmp/obs.lcmlog" --train-count 50 \
  --out "$tmp/ae2.dfq" --codes "$tmp/used" "${tiny[@]}"
[ ! -e "$tmp/ae2.dfq" ] || fail "dfq-train-ae trained before finding --codes unwritable"
expect 2 "--codes writes 2-D codes (z1, z2); 30x30,20,5 has 5" -- "$train_ae" --data "$tmp/obs.lcmlog" \
  --train-count 50 --out "$tmp/ae3.dfq" --codes "$tmp/codes5.csv" "${tiny[@]}" --topology 30x30,20,5
expect 2 "bad --topology 'nope': invalid argument" -- "$train_ae" --data "$tmp/obs.lcmlog" --train-count 50 \
  "${tiny_out[@]}" --report-dir "$tmp/report-bad" "${tiny[@]}" --topology nope
[ ! -e "$tmp/report-bad" ] || fail "dfq-train-ae made --report-dir before it refused the topology"
expect 2 "$tmp/report already holds a run (" -- "$train_ae" --data "$tmp/obs.lcmlog" --train-count 50 --report-dir "$tmp/report" "${tiny_out[@]}" "${tiny[@]}"
expect 1 "cannot use the model $tmp/ae.dfq: it is an autoencoder without a Q-function" -- \
  "$agent" --lcm-url memq:// --model "$tmp/ae.dfq"
expect 1 "cannot use the model $tmp/used: Is a directory" -- "$agent" --lcm-url memq:// --model "$tmp/used"
expect 1 "cannot use the model $tmp/nothing.dfq: No such file or directory" -- "$agent" --lcm-url memq:// --model "$tmp/nothing.dfq"

mkdir -p "$tmp/ro" "$tmp/full"
expect 1 "cannot write $tmp/ro/m.dfq: Read-only file system" -- unshare -m sh -c \
  'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" && exec "$2" --data "$3" --out "$1/m.dfq" --threads 1' \
  sh "$tmp/ro" "$train_ae" "$tmp/obs.lcmlog"
expect 1 "cannot write in $tmp/ro: Read-only file system" -- unshare -m sh -c \
  'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" && exec "$2" --out "$1" --episodes 1' \
  sh "$tmp/ro" "$experiment"
# a 64 KiB file system: the empty probe fits, the 148 KB model does not
expect 1 "cannot write $tmp/full/m.dfq: No space left on device" -- unshare -m sh -c \
  'd=$1 b=$2 l=$3; shift 3; mount -t tmpfs -o size=64k tmpfs "$d" && exec "$b" --data "$l" --out "$d/m.dfq" --train-count 50 "$@"' \
  sh "$tmp/full" "$train_ae" "$tmp/obs.lcmlog" "${tiny[@]}"
mkdir -m 755 "$tmp/rootonly"
chmod 755 "$tmp"
expect 1 "cannot write $tmp/rootonly/m.dfq: Permission denied" -- \
  setpriv --reuid 65534 --regid 65534 --clear-groups "$train_ae" --data "$tmp/obs.lcmlog" --out "$tmp/rootonly/m.dfq"
# a folder its user cannot list (write and search only) is not taken for an empty one
mkdir "$tmp/unlisted" && echo x > "$tmp/unlisted/curve.csv" && chown 65534 "$tmp/unlisted/curve.csv" &&
  chmod 333 "$tmp/unlisted" # curve.csv its user could overwrite
expect 1 "cannot list $tmp/unlisted: Permission denied" -- \
  setpriv --reuid 65534 --regid 65534 --clear-groups "$experiment" --out "$tmp/unlisted" --episodes 1 "${tiny[@]}"
chmod 755 "$tmp/unlisted"
[ "$(ls "$tmp/unlisted")" = curve.csv ] && [ "$(cat "$tmp/unlisted/curve.csv")" = x ] ||
  fail "a run into a folder it cannot list changed it: $(ls "$tmp/unlisted")"
if [ -x "$build/daemons/camera/dfq-camera" ]; then # its end-of-run files, before the capture
  expect 1 "cannot write $tmp/none/stats.txt: No such file or directory" -- \
    "$build/daemons/camera/dfq-camera" --source "$tmp/no-video.avi" --stats "$tmp/none/stats.txt"
fi
echo "files: missing, folders, read-only, full, permission named with their reasons"

# ---- -h and --help: exit 0, nothing else ----
mkdir "$tmp/cwd"
for b in tools/dfq-experiment tools/dfq-evaluate tools/dfq-train-ae tools/dfq-dataset \
         tools/dfq-plot tools/dfq-run-report tools/dfq-camera-report tools/dfq-video daemons/agent/dfq-agent \
         daemons/trainer/dfq-trainer daemons/trainer/dfq-log daemons/render/dfq-render daemons/screen/dfq-screen \
         daemons/camera/dfq-camera bench/dfq-bench-ae bench/dfq-bench-fqi bench/dfq-bench-render bench/dfq-bench-fleet; do
  [ -x "$build/$b" ] || continue
  for h in -h --help; do
    (cd "$tmp/cwd" && "$build/$b" $h > "$tmp/help" 2>&1) || fail "$b $h exits non-zero"
    grep -qi "usage" "$tmp/help" || fail "$b $h prints no usage"
  done
done
[ -z "$(ls -A "$tmp/cwd")" ] || fail "-h or --help of a program wrote $(ls -A "$tmp/cwd")"
# The scripts, copied into a scratch tree whose PATH has failing stand-ins for the programs
# they would run: any action shows as a new file or a call.
mkdir -p "$tmp/scripts/tools" "$tmp/bin"
for c in apt-get sudo cmake ctest ninja clang unshare ip; do
  printf '#!/bin/sh\necho "%s $*" >> "%s/called"\nexit 1\n' "$c" "$tmp" > "$tmp/bin/$c"
  chmod +x "$tmp/bin/$c"
done
cp "$root/tools/dfq-layout.sh" "$tmp/scripts/tools/" # what the scripts source
cp "$root/CMakeLists.txt" "$tmp/scripts/"               # where dfq-layout.sh reads the version
for s in quickstart install-deps run-tests train-autoencoder dfq-combine dfq-netns dfq-hosts dfq-camera-run fuzz-smoke; do
  cp "$root/tools/$s" "$tmp/scripts/tools/"
  for h in -h --help; do
    (cd "$tmp/scripts" && PATH="$tmp/bin:$PATH" bash "tools/$s" $h > "$tmp/help" 2>&1) || fail "tools/$s $h exits non-zero"
    grep -q "^$s: " "$tmp/help" || fail "tools/$s $h does not print its help"
  done
done
# --help after other options (the launchers parse them all first): the help too
for c in "dfq-camera-run --episodes 5" "dfq-hosts --hosts 2" "dfq-netns --pid"; do
  (cd "$tmp/scripts" && PATH="$tmp/bin:$PATH" bash "tools/${c%% *}" ${c#* } --help > "$tmp/help" 2>&1) ||
    fail "tools/$c --help exits non-zero"
  grep -q "^${c%% *}: " "$tmp/help" || fail "tools/$c --help does not print its help"
done
[ -e "$tmp/called" ] && fail "--help ran: $(cat "$tmp/called")"
extra=$(cd "$tmp/scripts" && ls -A | grep -v '^tools$\|^CMakeLists.txt$')
[ "$(ls -A "$tmp/scripts/tools" | wc -l)" -eq 10 ] || extra="$extra $(ls -A "$tmp/scripts/tools")"
[ -z "$extra" ] || fail "--help of a script made: $extra"
expect 2 "unknown argument" -- bash "$root/tools/install-deps" --frobnicate
expect 2 "a command is required" -- bash "$root/tools/dfq-netns"
expect 2 "dfq-netns: unknown option --bogus" -- bash "$root/tools/dfq-netns" --bogus
# a write probe a kill left behind (dfq_rundir_create's .write-check-XXXXXX) is no run
mkdir "$tmp/probe-left" && : > "$tmp/probe-left/.write-check-AbC123"
"$build/tools/dfq-dataset" --out "$tmp/probe.lcmlog" --count 2 --png-dir "$tmp/probe-left" --png-count 1 \
  > "$tmp/probe.out" 2>&1 || { cat "$tmp/probe.out"; fail "a left-over write probe made a folder refused"; }
expect 2 "dfq-run: unknown option --bogus" -- bash "$root/tools/dfq-run" --bogus
expect 2 "dfq-run: missing value for --episodes" -- bash "$root/tools/dfq-run" --episodes
# train-autoencoder checks its extra arguments (dfq-train-ae's checks) before it makes its
# folder and the data set; with good ones it trains (in the scratch tree: its runs/)
ln -s "$build" "$tmp/scripts/build"
expect 2 "dfq-train-ae: unknown or ambiguous option --bogus" -- bash "$tmp/scripts/tools/train-autoencoder" --bogus
expect 2 "dfq-train-ae: bad --topology 'nope'" -- bash "$tmp/scripts/tools/train-autoencoder" --topology nope
[ ! -e "$tmp/scripts/runs" ] || fail "train-autoencoder with a bad argument made $(ls -R "$tmp/scripts/runs" | head -c 200)"
expect 0 -- bash "$tmp/scripts/tools/train-autoencoder" --pretrain-epochs 1 --finetune-epochs 1 --threads 1
ls "$tmp"/scripts/runs/autoencoder-*/lange2010.dfq > /dev/null 2>&1 || fail "train-autoencoder made no model: $(tail -n 3 "$tmp/out")"
echo "help: every program and script"

finish
