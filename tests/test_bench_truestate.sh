#!/usr/bin/env bash
# test_bench_truestate.sh: dfq-bench-truestate (bench/bench_truestate.c), FQI on a task's true
# state. Usage errors; the baseline, the constant action 'push right' on MountainCar's 100
# evaluation starts, scores -200 (no start reaches the flag in 200 steps); a short batch-RL run
# with exploring starts (grid 12, 200 episodes, seed 4) ends well above it, its CSV one row a
# fit; the slot car's constant slow throttle scores about the docs' 8.85, and of the feature
# spaces of a perfect encoder (--features) the point on the image and its change learn it,
# the point alone or a noisy change do not. Where PYTHON has
# Gymnasium: the C dynamics give Gymnasium's MountainCar-v0 trajectories digit for digit
# (%.17g of the float64 state) for fixed action sequences that touch the left wall, the speed
# limit and the flag, and the evaluation starts are reset(seed=1000000 + i)'s.
#
#   test_bench_truestate.sh BUILD [PYTHON]
set -uo pipefail
build=$1
python=${2:-}
root=$(cd "$(dirname "$0")/.." && pwd)
. "$root/tests/shell_check.sh"
bin=$build/bench/dfq-bench-truestate

# usage
expect 0 -- "$bin" --help
grep -q -- "--explore-starts" "$tmp/out" || fail "--help lists no --explore-starts"
expect 2 "--grid" -- "$bin" --grid 0
expect 2 "--grid" -- "$bin" --grid 12x
expect 2 "--constant" -- "$bin" --constant 3
expect 2 "--task" -- "$bin" --task cartpole
expect 1 "$tmp/no/such.csv" -- "$bin" --episodes 1 --out "$tmp/no/such.csv"
expect 2 "--out is the curve of a learning run" -- "$bin" --constant 2 --out "$tmp/c.csv"
[ ! -e "$tmp/c.csv" ] || fail "--constant made its --out"
# an existing curve is never overwritten
echo keep > "$tmp/kept.csv"
expect 2 "$tmp/kept.csv exists already" -- "$bin" --episodes 20 --out "$tmp/kept.csv"
[ "$(cat "$tmp/kept.csv")" = keep ] || fail "--out overwrote an existing file"

# the baseline: push right from every evaluation start
expect 0 -- "$bin" --constant 2
grep -q "constant action 2 (right): mean return -200.00, 0 of 100 successes" "$tmp/out" ||
  fail "push right: $(cat "$tmp/out")"

# a short run with exploring starts beats it
expect 0 -- "$bin" --explore-starts --grid 12 --episodes 200 --seed 4 --out "$tmp/curve.csv"
rows=$(tail -n +2 "$tmp/curve.csv" | wc -l)
[ "$rows" -eq 10 ] || fail "curve.csv has $rows rows, want 10 (a fit every 20 episodes)"
head -1 "$tmp/curve.csv" | grep -q "^episodes,transitions,mean_return,successes," ||
  fail "curve.csv header: $(head -1 "$tmp/curve.csv")"
last=$(tail -1 "$tmp/curve.csv")
awk -F, '$1 == 200 && $3 > -180 && $4 >= 50 { ok = 1 } END { exit !ok }' <<< "$last" ||
  fail "200 episodes of grid 12 end at '$last', want a mean return above -180 (push right: -200) and 50 successes"

# the slot car: its own evaluation starts (24, 10 rollouts each)
expect 0 -- "$bin" --task slotcar --constant 1
awk '/constant action 1 \(slow\)/ { v = $7 + 0; ok = v > 8.5 && v < 9.2 } END { exit !ok }' "$tmp/out" ||
  fail "slot car, slow throttle: $(cat "$tmp/out"), want about 8.85 (docs/tasks.md)"
expect 0 -- "$bin" --task slotcar --episodes 20 --fit-every 10
grep -q "^episodes 20, transitions" "$tmp/out" || fail "slot car run: $(cat "$tmp/out")"

# the slot car's feature spaces of a perfect encoder (grid 12 a dimension, 600 episodes, seed 1):
# the point on the image and its change learn the task (11.78, against the slow throttle's
# 8.85); the point alone does not (3.08), nor the point and change with 5 cm of noise on each
# observation's point (-1.79): what a code's change must carry (docs/tasks.md)
features_run() { # want-test message options...
  local want=$1 what=$2; shift 2
  expect 0 -- "$bin" --task slotcar --grid 12 --episodes 600 --seed 1 "$@"
  awk -v want="$want" '/^episodes 600,/ { v = $7 + 0; ok = (want == "high") ? v > 10 : v < 5 }
    END { exit !ok }' "$tmp/out" || fail "$what: $(grep '^episodes 600,' "$tmp/out")"
}
features_run high "point and change" --features point-velocity
features_run low "point alone" --features point
features_run low "point and change, 5 cm noise" --features point-velocity --point-noise 0.05
grep -q "features: point-velocity (4), point noise 0.05 m, velocity gain 1, smoothing 0" "$tmp/out" ||
  fail "the setup line names no features: $(head -3 "$tmp/out")"
expect 2 "the slot car's only" -- "$bin" --features point
expect 2 "--point-noise: only with --features point or point-velocity" -- \
  "$bin" --task slotcar --point-noise 0.1
expect 2 "--point-noise: only with" -- "$bin" --task slotcar --point-noise 0.1 --check-options
expect 2 "--velocity-smoothing: only with --features point-velocity" -- \
  "$bin" --task slotcar --features point --velocity-smoothing 0.5
expect 2 "--grid CxD is the state's" -- "$bin" --task slotcar --features point --grid 5x7
expect 2 "--samples: one-step samples have no previous step" -- \
  "$bin" --task slotcar --features point-velocity --samples 100
expect 0 -- "$bin" --task slotcar --features point-velocity --velocity-gain 10 --check-options

# the dynamics against Gymnasium's
if [ -z "$python" ] || ! "$python" -c 'import gymnasium, numpy' 2>/dev/null; then
  finish "Gymnasium not found (PYTHON '${python}'): dynamics not compared"
  exit 0
fi
long=$(printf '0%.0s' $(seq 25))$(printf '2%.0s' $(seq 40))$(printf '0%.0s' $(seq 40))$(printf '2%.0s' $(seq 95))
printf '%s\n' "-0.5 0 2220001112" "-1.1 -0.06 0000000000001" "-0.9 0.069 2222" \
  "0.4 0.05 22222" "-0.5 0 $long" > "$tmp/cases.txt"
cat > "$tmp/gym.py" <<'PY'
import sys
import gymnasium
import numpy as np

tmp = sys.argv[1]
env = gymnasium.make("MountainCar-v0")
with open(tmp + "/gym_starts.txt", "w") as f:
    for i in range(100):
        env.reset(seed=1000000 + i)
        s = env.unwrapped.state
        f.write("%d %.17g %.17g\n" % (i, s[0], s[1]))
for k, line in enumerate(open(tmp + "/cases.txt")):
    p, v, actions = line.split()
    env.reset(seed=0)
    env.unwrapped.state = np.array([float(p), float(v)])
    with open("%s/gym_trace%d.txt" % (tmp, k), "w") as f:
        for c in actions:
            _, r, terminated, _, _ = env.unwrapped.step(int(c))
            s = env.unwrapped.state
            f.write("%s %.17g %.17g %.17g %d\n" % (c, s[0], s[1], r, terminated))
            if terminated:
                break
PY
"$python" "$tmp/gym.py" "$tmp" > "$tmp/gym.log" 2>&1 || die "Gymnasium's side: $(cat "$tmp/gym.log")"
"$bin" --list-starts > "$tmp/starts.txt"
cmp -s "$tmp/starts.txt" "$tmp/gym_starts.txt" ||
  fail "evaluation starts differ from reset(seed=1000000 + i): $(diff "$tmp/starts.txt" "$tmp/gym_starts.txt" | head -4)"
k=0
goals=0
while read -r p v actions; do
  "$bin" --trace "$actions" --trace-position "$p" --trace-velocity "$v" > "$tmp/trace$k.txt"
  cmp -s "$tmp/trace$k.txt" "$tmp/gym_trace$k.txt" ||
    fail "trace from ($p, $v) differs from Gymnasium's: $(diff "$tmp/trace$k.txt" "$tmp/gym_trace$k.txt" | head -4)"
  [ -s "$tmp/trace$k.txt" ] || fail "trace from ($p, $v) is empty"
  goals=$((goals + $(awk '$5 == 1' "$tmp/trace$k.txt" | wc -l)))
  k=$((k + 1))
done < "$tmp/cases.txt"
[ "$goals" -eq 2 ] || fail "$goals traces reach the flag, want 2"
grep -q "^0 -1.2 0 " "$tmp/trace1.txt" || fail "the trace from (-1.1, -0.06) does not stop at the wall"
grep -q " 0.070000000000000007 " "$tmp/trace2.txt" || fail "the trace from (-0.9, 0.069) never reaches the speed limit"
finish "dynamics equal Gymnasium's"
