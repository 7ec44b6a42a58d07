#!/usr/bin/env bash
# test_bench_codes.sh: dfq-bench-codes (bench/bench_codes.c), how precisely an autoencoder's
# codes tell the slot car's position and speed. Usage errors; on noise-free images (500 to
# train on, 100 test positions, seed 1) the codes give the position back to within the pixel
# grid (median below 0.06 m: the car is drawn around whole pixels of 0.1 m, none off by more
# than 0.5 m), and one step at 0.5 m/s reads as 0 or 1 m/s (median error 0.50), about 0.5 on
# average (half a pixel's move shows in the images about half of the time): the limit the
# images set (docs/tasks.md).
#
#   test_bench_codes.sh BUILD
set -uo pipefail
build=$1
root=$(cd "$(dirname "$0")/.." && pwd)
. "$root/tests/shell_check.sh"
bin=$build/bench/dfq-bench-codes

expect 0 -- "$bin" --help
grep -q -- "--topology" "$tmp/out" || fail "--help lists no --topology"
expect 2 "--noise" -- "$bin" --noise 2
expect 2 "--train" -- "$bin" --train 1
expect 2 "bad --topology" -- "$bin" --topology 48x32,r9:16x11,64,2x --train 20 --test 10
expect 2 "takes 4096 inputs, the slot car's images 48 x 32 = 1536" -- "$bin" --topology 64x64,2
expect 2 "takes 4096 inputs" -- "$bin" --topology 64x64,2 --check-options
expect 0 -- "$bin" --topology 48x32,r9:16x11,64,4 --check-options
[ ! -s "$tmp/out" ] || fail "--check-options printed: $(head -3 "$tmp/out")"

expect 0 -- "$bin" --noise 0 --train 500 --test 100 --seed 1
grep -q "^code: 2 numbers; read back by the nearest of 1160 mean codes 0.01 m apart" "$tmp/out" ||
  fail "the table: $(cat "$tmp/out")"
awk '/^position:/ { med = $7 + 0; off = $9 + 0; ok = $6 == "median" && med < 0.06 && off == 0 }
  END { exit !ok }' "$tmp/out" ||
  fail "noise-free position: $(grep '^position' "$tmp/out"), want a median below 0.06 m, none off by 0.5 m"
awk '/^speed 0.5 m\/s/ { mean = $11 + 0; ok = $10 == "mean" && mean > 0.3 && mean < 0.7 &&
  / median 0.50 m\/s$/ } END { exit !ok }' "$tmp/out" ||
  fail "noise-free speed 0.5: $(grep '^speed 0.5' "$tmp/out"), want 0 or 1 m/s (median error 0.50), 0.3-0.7 on average"
grep -q "^summary 48x32,r9:16x11,64,2,1," "$tmp/out" || fail "no summary row: $(tail -2 "$tmp/out")"
finish
