#!/usr/bin/env bash
# test_gym_world.sh: the Gymnasium world (daemons/gym/dfq_gym_world.py) with MountainCar-v0,
# inside a private network namespace (ctest runs it through tools/dfq-netns).
# A C agent (tests/task_probe.c) takes the task from the world's task_t through the daemons'
# view and check (a task2_t: MountainCar's success the flag, terminal), plays one evaluation episode (re-seeded with eval_seed + 3) and reads every
# observation through the view and dfq_proto_task_fits; its true states, rewards and ends
# must equal Gymnasium's own run of the same seed and actions, digit for digit. The sensor's
# area average against a brute-force one. Hostile input (undecodable bytes, an action the
# task does not have, a start the world cannot serve, a stale action) is counted and
# dropped; the world still answers; SIGTERM ends it with status 0. CartPole-v1 announces its
# success as the step cap reached (timeout), --success-return R a return of at least R.
# --explore-starts: training starts spread over MountainCar's box and reproducible from the
# seed and the episode's number (--first-episode for the unnumbered ones, and a resumed
# session's draws of its own), the evaluation
# episode still Gymnasium's own; CartPole and Acrobot refused (exit 2).
# --help and usage errors; bench/gym-codes refuses a used, missing or non-folder --out first.
#
#   test_gym_world.sh BUILD PYTHON
set -uo pipefail
build=$1
python=$2
root=$(cd "$(dirname "$0")/.." && pwd)
world="$root/daemons/gym/dfq_gym_world.py"
. "$root/tests/shell_check.sh"
pid=""
trap '[ -n "$pid" ] && kill -KILL "$pid" 2>/dev/null; rm -rf "$tmp"' EXIT
export PYTHONPATH=$build/lcmtypes/python SDL_VIDEODRIVER=dummy SDL_AUDIODRIVER=dummy
"$python" -c 'import lcm, gymnasium, pygame, numpy' 2>/dev/null ||
  die "$python lacks lcm, gymnasium, pygame or numpy: run tools/install-deps (it makes .venv/)"
url="udpm://239.255.76.67:7667?ttl=0"

# usage
expect 0 -- "$python" "$world" --help
grep -q -- "--env" "$tmp/out" || fail "--help lists no --env"
expect 2 "--width" -- "$python" "$world" --width 0
expect 0 -- "$python" "$world" --version
grep -q '^dfq-gym-world ' "$tmp/out" || fail "--version: $(cat "$tmp/out")"
expect 1 "dfq-gym-world:" -- "$python" "$world" --env CarRacing-v3 --lcm-url "$url"
expect 2 "two rules" -- "$python" "$world" --success timeout --success-return 1

"$python" "$world" --env MountainCar-v0 --width 60 --height 40 --eval-seed 777 \
  --status-interval 0.2 --lcm-url "$url" 2> "$tmp/world.err" &
pid=$!
"$build/tests/task_probe" "$url" 3 60 > "$tmp/probe.txt" || die "task_probe: $(cat "$tmp/world.err")"
head -1 "$tmp/probe.txt" |
  grep -qx 'task MountainCar-v0 world gym actions 3 60x40 cap 200 eval 100 mode 1 seed 777 version 2 success terminal' ||
  fail "the announced task: $(head -1 "$tmp/probe.txt")"
[ "$(grep -c '^obs ' "$tmp/probe.txt")" -eq 61 ] || fail "expected 61 observations: $(cat "$tmp/probe.txt")"

# Gymnasium's own run of the same seed and actions
"$python" - > "$tmp/gym.txt" <<'PY' || die "Gymnasium's own run failed"
import gymnasium as gym
env = gym.make("MountainCar-v0")
env.reset(seed=777 + 3)
s = env.unwrapped.state
print("obs 0 -1 0 0 0 %.17g %.17g" % (s[0], s[1]))
for k in range(60):
    _, r, term, trunc, _ = env.step(k % 3)
    s = env.unwrapped.state
    print("obs %d %d %.17g %d %d %.17g %.17g" % (k + 1, k % 3, r, term, int(trunc and not term), s[0], s[1]))
PY
diff <(grep '^obs ' "$tmp/probe.txt" | cut -d' ' -f1-8) "$tmp/gym.txt" ||
  fail "the world's episode differs from Gymnasium's own"
[ "$(grep '^obs ' "$tmp/probe.txt" | cut -d' ' -f9 | sort -u | wc -l)" -gt 5 ] ||
  fail "the images do not change as the car moves"

# hostile input: counted, dropped, the world still answers
"$python" - "$url" > "$tmp/status.txt" <<'PY' || die "status: $(cat "$tmp/status.txt")"
import sys, time, lcm
from dfq import action_t, episode_control_t, status_request_t, status_t, channels
lc = lcm.LCM(sys.argv[1])
got = []
lc.subscribe(channels.STATUS, lambda c, d: got.append(status_t.decode(d)))
lc.publish(channels.ACTION, b"\x00garbage")
lc.publish(channels.EPISODE_CONTROL, b"\x01\x02")
a = action_t(); a.episode, a.step, a.action = 1, 60, 7           # no action 7
lc.publish(channels.ACTION, a.encode())
c = episode_control_t(); c.mode = episode_control_t.START_AT      # a gym world cannot
lc.publish(channels.EPISODE_CONTROL, c.encode())
a.action, a.step = 1, 5                                           # stale
lc.publish(channels.ACTION, a.encode())
r = status_request_t(); r.daemon, r.request_id = "gym", 42
end = time.time() + 5
while time.time() < end and not any(s.request_id == 42 for s in got):
    lc.publish(channels.STATUS_REQUEST, r.encode())
    lc.handle_timeout(200)
s = [s for s in got if s.request_id == 42]
if not s:
    sys.exit("no answer to the status request")
print("malformed %d out_of_sequence %d" % (s[-1].dropped_malformed, s[-1].dropped_out_of_sequence))
PY
read -r _ malformed _ stale < "$tmp/status.txt"
[ "$malformed" -ge 4 ] && [ "$stale" -ge 1 ] || fail "hostile input not counted: $(cat "$tmp/status.txt")"
kill -TERM "$pid"
rc=0; wait "$pid" || rc=$?
pid=""
[ $rc -eq 0 ] || fail "SIGTERM: status $rc: $(cat "$tmp/world.err")"
grep -q "stopped" "$tmp/world.err" || fail "no clean stop: $(cat "$tmp/world.err")"

# --explore-starts: training starts (not reseeded) anywhere in the observation box, from the
# seed and the episode's number (named: the same with and without evaluation episodes before them); the
# evaluation start (reseeded) and its steps still Gymnasium's own run
starts() { # FIRST_EPISODE [unnamed]: 40 training starts' true states (episodes FIRST_EPISODE
  # on), one a line; unnamed: the requests leave the numbers to the world, as dfq-agent does
  "$python" - "$url" "$1" "${2:-}" <<'PY'
import sys, lcm
from dfq import episode_control_t, observation_t, channels
lc = lcm.LCM(sys.argv[1])
got, up = {}, []
lc.subscribe(channels.OBSERVATION, lambda c, d: got.setdefault(observation_t.decode(d).episode, observation_t.decode(d)))
lc.subscribe(channels.TASK, lambda c, d: up.append(1))
unnamed = sys.argv[3] == "unnamed"
for _ in range(100):  # the world's heartbeat first: an unnamed request must not be lost
    if up:
        break
    lc.handle_timeout(100)
for e in range(int(sys.argv[2]), int(sys.argv[2]) + 40):
    c = episode_control_t(); c.mode, c.reseed = episode_control_t.START_RANDOM, False
    c.episode = 0 if unnamed else e
    if unnamed:
        got.clear()
    for _ in range(1 if unnamed else 100):  # named: again until answered (repeats are dropped);
        lc.publish(channels.EPISODE_CONTROL, c.encode())  # unnamed: once, each starts an episode
        for _ in range(50 if unnamed else 1):
            lc.handle_timeout(100)
            if got:
                break
        if e in got or (unnamed and got):
            break
    if unnamed and sorted(got) != [e]:
        sys.exit("the world numbered unnamed episode %d as %s" % (e, sorted(got) or "none"))
    o = got.get(e)
    if o is None or o.step != 0 or not o.has_true_state:
        sys.exit("no first observation of training episode %d" % e)
    print("%.17g %.17g" % (o.true_x, o.true_y))
PY
}
explore_world() { # [OPTIONS...]: the world with --explore-starts, seed 5, evaluation seed 777
  "$python" "$world" --env MountainCar-v0 --width 20 --height 20 --eval-seed 777 --seed 5 --explore-starts \
    --status-interval 0.2 --lcm-url "$url" "$@" 2> "$tmp/explore.err" &
  pid=$!
}
stop_world() {
  kill -TERM "$pid"
  wait "$pid" || fail "--explore-starts: status $?: $(cat "$tmp/explore.err")"
  pid=""
}
explore_world
"$build/tests/task_probe" "$url" 3 60 > "$tmp/explore-probe.txt" || die "task_probe, --explore-starts: $(cat "$tmp/explore.err")"
diff <(grep '^obs ' "$tmp/explore-probe.txt" | cut -d' ' -f1-8) "$tmp/gym.txt" ||
  fail "--explore-starts: the evaluation episode differs from Gymnasium's own"
starts 2 > "$tmp/starts-1.txt" || fail "--explore-starts: $(cat "$tmp/starts-1.txt")"
stop_world
grep -q "exploring training starts" "$tmp/explore.err" || fail "--explore-starts not said: $(cat "$tmp/explore.err")"
explore_world # again, the training starts without the evaluation episode before them
starts 2 > "$tmp/starts-2.txt" || fail "--explore-starts: $(cat "$tmp/starts-2.txt")"
stop_world
cmp -s "$tmp/starts-1.txt" "$tmp/starts-2.txt" || fail "--explore-starts: the training starts are not reproducible"
# episodes the agent leaves unnumbered: the world numbers them from --first-episode (a resumed
# run's session), and draws their starts from that too: not the first session's starts of the
# same numbers (episodes 2 on above), and the same again from a fresh world of that session
explore_world --first-episode 2
starts 2 unnamed > "$tmp/starts-3.txt" || fail "--first-episode: $(cat "$tmp/starts-3.txt")"
stop_world
explore_world --first-episode 2
starts 2 unnamed > "$tmp/starts-4.txt" || fail "--first-episode: $(cat "$tmp/starts-4.txt")"
stop_world
cmp -s "$tmp/starts-3.txt" "$tmp/starts-4.txt" || fail "--first-episode 2: the starts are not reproducible"
[ "$(paste -d' ' "$tmp/starts-1.txt" "$tmp/starts-3.txt" | awk '$1 == $3 || $2 == $4' | wc -l)" = 0 ] ||
  fail "--first-episode 2: a start of the first session's again"
expect 2 "--first-episode" -- "$python" "$world" --first-episode 0 --check-options
awk '$1 < -1.2 || $1 > 0.6 || $2 < -0.07 || $2 > 0.07 { out++ }
     $1 < -0.6 || $1 > -0.4 || $2 != 0 { spread++ }
     NR == 1 || $1 < x0 { x0 = $1 } NR == 1 || $1 > x1 { x1 = $1 }
     NR == 1 || $2 < v0 { v0 = $2 } NR == 1 || $2 > v1 { v1 = $2 }
     END { exit !(NR == 40 && !out && spread >= 36 && x1 - x0 > 1.2 && v1 - v0 > 0.09) }' "$tmp/starts-1.txt" ||
  fail "--explore-starts: training starts not spread over the box: $(tr '\n' ' ' < "$tmp/starts-1.txt")"
# refused: an unbounded box (CartPole's velocities), a state not of the box's shape (Acrobot)
expect 2 "not a bounded box" -- "$python" "$world" --env CartPole-v1 --explore-starts --lcm-url "$url"
expect 2 "not a bounded box" -- "$python" "$world" --env CartPole-v1 --explore-starts --check-options
expect 2 "no settable state" -- "$python" "$world" --env Acrobot-v1 --explore-starts --check-options
expect 0 -- "$python" "$world" --env MountainCar-v0 --explore-starts --check-options

# the success rule announced: CartPole's by default, a return threshold when asked for
rule() { # ENV EXPECTED WORLD_ARGS...: the success rule task_probe reads from the world's task
  local env=$1 want=$2
  shift 2
  "$python" "$world" --env "$env" --width 20 --height 20 --status-interval 0.2 --lcm-url "$url" "$@" \
    2> "$tmp/rule.err" &
  pid=$!
  "$build/tests/task_probe" "$url" 0 1 > "$tmp/rule.txt" || die "task_probe on $env: $(cat "$tmp/rule.err")"
  kill -TERM "$pid"
  wait "$pid" || fail "$env: status $?: $(cat "$tmp/rule.err")"
  pid=""
  head -1 "$tmp/rule.txt" | grep -q " version 2 success $want\$" || fail "$env $*: $(head -1 "$tmp/rule.txt")"
  grep -qF "success rule $want" "$tmp/rule.err" || fail "$env $*: the world does not name its rule: $(cat "$tmp/rule.err")"
}
rule CartPole-v1 timeout
rule MountainCar-v0 "return >= -150.5" --success-return -150.5

# the sensor's area average against a brute-force one (fractional cell edges)
"$python" - "$world" <<'PY' || fail "the sensor's area average"
import importlib.util, sys
import numpy as np
spec = importlib.util.spec_from_file_location("gw", sys.argv[1]); gw = importlib.util.module_from_spec(spec)
spec.loader.exec_module(gw)
rng = np.random.default_rng(5)
img = rng.random((23, 37))
s = gw.Sensor(np, 10, 7, None, 0.0, 1)
got = s.area_average(img)
want = np.zeros((7, 10))
for r in range(7):
    for c in range(10):
        acc = area = 0.0
        for i in range(23):
            for j in range(37):
                h = max(0.0, min((r + 1) * 23 / 7, i + 1) - max(r * 23 / 7, i))
                w = max(0.0, min((c + 1) * 37 / 10, j + 1) - max(c * 37 / 10, j))
                acc += h * w * img[i, j]; area += h * w
        want[r, c] = acc / area
assert np.allclose(got, want, atol=1e-12), abs(got - want).max()
frame = np.zeros((40, 60, 3), np.uint8); frame[:, 30:] = 255          # half white
g = gw.Sensor(np, 6, 4, None, 0.0, 1).image(frame)
assert (g[:, :3] == 0).all() and (g[:, 3:] == 255).all(), g
PY

# bench/gym-codes checks its folder before it renders or makes anything
codes=(-- "$python" "$root/bench/gym-codes" --build "$build")
mkdir "$tmp/measured" && echo kept > "$tmp/measured/images.lcmlog" && : > "$tmp/afile"
expect 2 "$tmp/measured holds a measurement already ($tmp/measured/images.lcmlog)" "${codes[@]}" --out "$tmp/measured"
[ "$(ls "$tmp/measured")" = images.lcmlog ] && [ "$(cat "$tmp/measured/images.lcmlog")" = kept ] ||
  fail "gym-codes changed a used folder: $(ls "$tmp/measured")"
expect 1 "gym-codes: cannot create $tmp/none/m: No such file or directory" "${codes[@]}" --out "$tmp/none/m"
[ ! -e "$tmp/none" ] || fail "gym-codes made the missing parent $tmp/none"
expect 1 "gym-codes: cannot create $tmp/afile: Not a directory" "${codes[@]}" --out "$tmp/afile"
finish "task, 61 observations equal to Gymnasium's run, hostile input counted, clean stop, exploring starts, success rules, gym-codes' folder"
