#!/usr/bin/env bash
# test_experiment_encoders.sh: dfq-experiment --encoders-from RUN, the replay of an earlier
# run's feature spaces without training an autoencoder. Short runs (25 and 30 episodes, small
# trainings, seed 2):
#   - a run replayed with its own options (--config RUN/options.txt) is the run bit for bit:
#     curve.csv's columns 1-8 and its candidate column, every model file, the final value
#     function; the same for an --accept trial run whose trials are kept and reverted (a
#     reverted candidate is re-read from models/autoencoder-genG-revertedK.dfq, the
#     revert's generation installed again later);
#   - with --grid 10 the replay has the run's generation column, the same rows before the
#     first generation's FQI and other evaluations after it;
#   - refused with exit 2 and the file named: another seed or topology, a missing model, a
#     curve.csv that is not a run's (header, a generation jump, a trial's end without start).
# Usage: test_experiment_encoders.sh DFQ_EXPERIMENT_BINARY
set -euo pipefail
bin=$1
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
fast=(--seed 2 --first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8 --threads 1)
fail() { echo "FAIL: $*"; exit 1; }
run() { # run NAME ARGS...: a run into $out/NAME, its log $out/NAME.log
  local name=$1
  shift
  "$bin" --out "$out/$name" "$@" > "$out/$name.log" 2>&1 || { cat "$out/$name.log"; fail "$name: exit $?"; }
}
same_run() { # same_run A B: curve columns 1-8 and 10, models, value function
  cmp -s <(cut -d, -f1-8,10 "$out/$1/curve.csv") <(cut -d, -f1-8,10 "$out/$2/curve.csv") ||
    fail "$2's curve.csv differs from $1's: $(diff <(cut -d, -f1-8,10 "$out/$1/curve.csv") \
      <(cut -d, -f1-8,10 "$out/$2/curve.csv") | head -n 4 | tr '\n' ' ')"
  [ "$(ls "$out/$1/models")" = "$(ls "$out/$2/models")" ] || fail "$2's models are not $1's: $(ls "$out/$2/models")"
  for f in "$out/$1"/models/*.dfq "$out/$1/value_function.csv"; do
    cmp -s "$f" "$out/$2/${f#"$out/$1/"}" || fail "$2: ${f#"$out/$1/"} differs from $1's"
  done
}

run plain --episodes 25 "${fast[@]}"
[ "$(tail -n 1 "$out/plain/curve.csv" | cut -d, -f5)" -ge 2 ] || fail "the short run has fewer than 2 generations"
run plain-again --config "$out/plain/options.txt" --encoders-from "$out/plain"
grep -q "autoencoder:" "$out/plain-again.log" && fail "the replay trained an autoencoder"
same_run plain plain-again

trial=(--episodes 30 "${fast[@]}" --accept trial --trial-episodes 3 --trial-margin -0.5)
run trial "${trial[@]}"
ls "$out/trial/models/autoencoder-gen3-reverted2.dfq" > /dev/null || fail "no second reverted candidate of generation 3"
run trial-again --config "$out/trial/options.txt" --encoders-from "$out/trial"
same_run trial trial-again
grep -q "back to generation 2 (the trial reverted), as after episode" "$out/trial-again.log" ||
  fail "the replay does not say it reverted"

# another approximator: the same generations, the same random rows before the first FQI
run grid10 --config "$out/plain/options.txt" --encoders-from "$out/plain" --grid 10
cmp -s <(cut -d, -f5 "$out/plain/curve.csv") <(cut -d, -f5 "$out/grid10/curve.csv") ||
  fail "--grid 10: the generation column differs from the run's"
awk -F, 'NR == FNR { row[FNR] = $1 FS $2 FS $3 FS $4 FS $5 FS $6 FS $7 FS $8; gen[FNR] = $5; next }
  FNR > 1 && gen[FNR] == 0 && ($1 FS $2 FS $3 FS $4 FS $5 FS $6 FS $7 FS $8) != row[FNR] { before++ }
  FNR > 1 && gen[FNR] > 0 && ($1 FS $2 FS $3 FS $4 FS $5 FS $6 FS $7 FS $8) != row[FNR] { after++ }
  END { exit !(before == 0 && after > 0) }' "$out/plain/curve.csv" "$out/grid10/curve.csv" ||
  fail "--grid 10 does not differ only after the first generation"

# refusals, before a run folder is made
expect_refusal() { # expect_refusal MESSAGE ARGS...
  local message=$1
  shift
  local rc=0
  "$bin" --out "$out/refused" "$@" > "$out/refused.log" 2>&1 || rc=$?
  [ "$rc" -eq 2 ] || fail "exit $rc, not 2, for $*: $(cat "$out/refused.log")"
  grep -qF -- "$message" "$out/refused.log" || fail "no '$message' for $*: $(cat "$out/refused.log")"
  [ ! -e "$out/refused" ] || fail "a refused replay made its run folder"
}
expect_refusal "its seed ($out/plain/options.txt) is not this run's" --config "$out/plain/options.txt" \
  --encoders-from "$out/plain" --seed 3
expect_refusal "its topology ($out/plain/options.txt) is not this run's" --config "$out/plain/options.txt" \
  --encoders-from "$out/plain" --topology 900,100,2
expect_refusal "$out/nowhere/options.txt" --config "$out/plain/options.txt" --encoders-from "$out/nowhere"
cp -r "$out/plain" "$out/broken"
rm "$out/broken/models/autoencoder-gen2.dfq"
expect_refusal "cannot use $out/broken/models/autoencoder-gen2.dfq, the autoencoder of generation 2" \
  --config "$out/plain/options.txt" --encoders-from "$out/broken"
cp "$out/plain/curve.csv" "$out/broken/curve.csv.good"
sed '1s/^episode,/round,/' "$out/broken/curve.csv.good" > "$out/broken/curve.csv"
expect_refusal "$out/broken/curve.csv:1: not a run's curve.csv: its header" \
  --config "$out/plain/options.txt" --encoders-from "$out/broken"
awk -F, -v OFS=, 'NR > 1 && $5 == 1 && !done { $5 = 3; done = 1 } 1' "$out/broken/curve.csv.good" > "$out/broken/curve.csv"
expect_refusal "not a run's curve.csv: the generation changes by more than one" \
  --config "$out/plain/options.txt" --encoders-from "$out/broken"
awk -F, -v OFS=, 'NR == 3 { $10 = 2 } 1' "$out/broken/curve.csv.good" > "$out/broken/curve.csv"
expect_refusal "$out/broken/curve.csv:3: not a run's curve.csv: a trial ends that did not start" \
  --config "$out/plain/options.txt" --encoders-from "$out/broken"
echo "PASS: replays equal their runs bit for bit (with trials kept and reverted), --grid 10 differs after" \
  "the first generation only, bad runs refused"
