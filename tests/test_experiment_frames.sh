#!/usr/bin/env bash
# test_experiment_frames.sh: dfq-experiment --task slotcar --frames 2 (lib/dfq_frames.h)
# briefly in one process: 3 episodes, the autoencoder on the 48 x 64 pairs of consecutive
# 48 x 32 images, one generation trained at 60 observations. It must complete, train, run
# FQI and evaluate through the same pairs (dfq_act, dfq_eval); the single-image topology is
# refused with --frames 2 (exit 2). Usage: test_experiment_frames.sh DFQ_EXPERIMENT_BINARY
set -euo pipefail
bin=$1
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
fail() { echo "FAIL: $*"; cat "$out/log"; exit 1; }
"$bin" --task slotcar --frames 2 --topology 48x64,r9:16x22,64,2 --out "$out/run" --episodes 3 \
  --seed 1 --first-training 60 --pretrain-epochs 2 --pretrain-epochs-local 2 --finetune-epochs 2 \
  --threads 1 > "$out/log" 2>&1 || fail "the run failed"
grep -q "status: complete" "$out/run/summary.txt" || fail "the run did not complete"
# episode 3: generation 1, and FQI ran (iterations > 0)
awk -F, 'NR == 4 { ok = ($1 == 3 && $5 == 1 && $8 > 0) } END { exit !ok }' "$out/run/curve.csv" ||
  fail "no trained generation with FQI: $(tr '\n' ' ' < "$out/run/curve.csv")"
status=0
"$bin" --task slotcar --frames 2 --topology 48x32,r9:16x11,64,2 --out "$out/refused" --episodes 1 \
  --threads 1 > "$out/log" 2>&1 || status=$?
[ "$status" = 2 ] || fail "a single-image topology with --frames 2 gave status $status, not 2"
grep -q "twice that" "$out/log" || fail "the refusal does not say the topology takes twice the pixels"
echo "PASS: --frames 2 on the slot car trained, acted and evaluated on image pairs"
