#!/usr/bin/env bash
# test_experiment_trial.sh: dfq-experiment --accept trial briefly in one process (25 episodes,
# small trainings): trials of 3 episodes; --trial-margin -0.5 reverts every trial that does not
# gain half a step on the episodes before it, so the run shows both decisions. It must
# complete, print each decision, and mark them in curve.csv's candidate column: 1 starts a
# trial (the generation counts up), 2 keeps it, -2 reverts it (the generation counts back
# down). Its value_function.csv must be 100 x 100 with values, not NaN in every cell (the
# short run's codes collapse to a box far narrower than the picture's 1e-3, which the raster
# once sampled: outside the approximator's cells, no support anywhere).
# Usage: test_experiment_trial.sh DFQ_EXPERIMENT_BINARY
set -euo pipefail
bin=$1
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$bin" --out "$out/run" --episodes 25 --seed 2 --first-training 60 --pretrain-epochs 4 \
  --pretrain-epochs-local 4 --finetune-epochs 8 --threads 1 --accept trial --trial-episodes 3 \
  --trial-margin -0.5 > "$out/log" 2>&1 || { cat "$out/log"; exit 1; }
fail() { echo "FAIL: $*"; cat "$out/log"; exit 1; }
grep -q "status: complete" "$out/run/summary.txt" || fail "the run did not complete"
grep -q "generation [0-9]* stays: the trial's 3 training episodes" "$out/log" || fail "no trial kept"
grep -q "back to generation [0-9]*: the trial's 3 training episodes" "$out/log" || fail "no trial reverted"
# every mark against the generation column: 1 up, -2 down, 2 and 0 the same
awk -F, 'NR == 1 { if ($10 != "candidate") exit 1; g = 0; next }
  { d = $5 - g; g = $5
    if (($10 == 1 && d != 1) || ($10 == -2 && d != -1) || (($10 == 0 || $10 == 2) && d != 0)) exit 1
    n[$10]++ }
  END { if (!n[1] || !n[2] || !n[-2]) exit 1 }' "$out/run/curve.csv" ||
  fail "curve.csv's candidate column does not mark the trials: $(cut -d, -f1,5,10 "$out/run/curve.csv" | tr '\n' ' ')"
awk -F, '{ if (NF != 100) bad = 1; for (i = 1; i <= NF; i++) if ($i != "nan" && $i == $i + 0) finite++ }
  END { exit bad || NR != 100 || !finite }' "$out/run/value_function.csv" ||
  fail "value_function.csv is not 100 x 100 or has no finite value: $(head -c 80 "$out/run/value_function.csv")"
grep "stays\|back to" "$out/log"
echo "PASS: trials kept and reverted, marked in curve.csv; the value function has values"
