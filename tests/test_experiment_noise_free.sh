#!/usr/bin/env bash
# test_experiment_noise_free.sh: the paper's proof of concept (section IV-C) end to end in one
# process: noise-free images, episodes from the 30 cell centres, a 500 x 500 grid; the greedy
# policy must reach the optimum -5.1 within 65 episodes. Usage: test_experiment_noise_free.sh
# DFQ_EXPERIMENT_BINARY [SEED]
set -euo pipefail
bin=$1
seed=${2:-1}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
# the proof of concept's settings: fine-tuning 300 epochs with RProp's own largest step, and
# Q_0 = 0 for (cell, action) pairs without data, the paper's optimistic start (the defaults
# are tuned to noisy images)
"$bin" --out "$out/run" --episodes 65 --noise 0 --starts centres --grid 500 --seed "$seed" \
  --finetune-epochs 300 --finetune-delta-max 50 --unhit zero --stop-at -5.1 > "$out/log" 2>&1 || { cat "$out/log"; exit 1; }
summary=$(head -n 1 "$out/run/summary.txt")
echo "$summary"
best=$(sed -n 's/.*best \(-[0-9.]*\) (first at episode \([0-9-]*\)).*/\1/p' <<<"$summary")
first=$(sed -n 's/.*best \(-[0-9.]*\) (first at episode \([0-9-]*\)).*/\2/p' <<<"$summary")
for f in curve.csv learning_curve.png learning_curve.svg feature_space.png feature_space.svg \
         value_function.png value_function.svg models/policy-gen1.dfq; do
  [ -s "$out/run/$f" ] || { echo "missing $f"; exit 1; }
done
if [ "$best" != "-5.10" ] || [ "$first" -gt 65 ]; then
  echo "FAIL: best $best first at episode $first (want -5.10 within 65 episodes)"
  exit 1
fi
echo "PASS: optimal policy (-5.10) at episode $first"
