#!/usr/bin/env bash
# test_camera_run.sh: the camera experiment end to end, briefly: in process
# (dfq-experiment --sensor camera) and through the daemons (tools/dfq-camera-run: Xvfb, dfq-screen,
# dfq-camera on ximagesrc, dfq-trainer, dfq-agent), a few episodes with tiny trainings; both run
# folders must hold the curve, models and pictures, and the daemons' loop must run at 15 images
# per second or more. Usage: test_camera_run.sh BUILD_DIR
set -euo pipefail
build=$1
repo=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
tiny=(--pretrain-epochs 2 --pretrain-epochs-local 2 --finetune-epochs 5 --first-training 40)

"$build/tools/dfq-experiment" --sensor camera --out "$tmp/inproc" --episodes 4 "${tiny[@]}" --threads 2 > "$tmp/inproc.log" 2>&1 ||
  { cat "$tmp/inproc.log"; exit 1; }
for f in curve.csv learning_curve.png learning_curve.svg feature_space.png feature_space.svg \
         feature_space.csv observations.png observations.svg summary.txt models/policy-gen1.dfq; do
  [ -s "$tmp/inproc/$f" ] || { echo "in process: missing $f"; cat "$tmp/inproc.log"; exit 1; }
done
[ "$(wc -l < "$tmp/inproc/curve.csv")" -eq 5 ] || { echo "in process: curve.csv should have 4 rows"; exit 1; }

DFQ_BUILD_DIR="$build" "$repo/tools/dfq-camera-run" --out "$tmp/run" --episodes 3 --threads 2 \
  --trainer-args "${tiny[*]}" > "$tmp/run.log" 2>&1 || { cat "$tmp/run.log"; exit 1; }
for f in curve.csv learning_curve.png learning_curve.svg feature_space.png feature_space.svg \
         observations.png observations.svg summary.txt camera-stats.txt camera-timing.csv transitions.lcmlog models/latest.dfq; do
  [ -s "$tmp/run/$f" ] || { echo "daemons: missing $f"; cat "$tmp/run.log"; exit 1; }
done
[ "$(wc -l < "$tmp/run/curve.csv")" -eq 4 ] || { echo "daemons: curve.csv should have 3 rows"; exit 1; }
grep -q '0 world timeouts, 0 episodes given up' "$tmp/run/logs/agent.log" ||
  { echo "daemons: the agent lost steps"; tail "$tmp/run/logs/agent.log"; exit 1; }
rate=$(sed -n 's/^cycle (capture -> next step.s capture), all: .* -> \([0-9.]*\) images\/s end to end$/\1/p' \
  "$tmp/run/camera-stats.txt")
echo "daemons: $rate images/s end to end"
cat "$tmp/run/camera-stats.txt"
awk -v r="$rate" 'BEGIN { exit !(r >= 15) }' || { echo "FAIL: $rate images/s, below 15"; exit 1; }
echo "PASS"
