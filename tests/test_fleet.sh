#!/usr/bin/env bash
# test_fleet.sh: a fleet of two robots and one trainer on three simulated hosts (issue 18,
# docs/fleet.md) and the network's faults. Robot K (dfq-render --world robot-K and dfq-agent
# --fleet, sync mode, its own spool) runs on host K, the trainer on host 3; the test starts
# them itself (a launcher would stop the run when a daemon dies) inside tools/dfq-hosts, run
# inside a tools/dfq-netns namespace of its own (ctest does that).
#
#   test_fleet.sh link_down BUILD [S]   robot 1's link (its bridge port) down for S seconds
#                                       [30] and up again
#   test_fleet.sh robot_host_kill BUILD every process of robot 2's host SIGKILLed, the robot
#                                       started again 3 s later on its spool
#   test_fleet.sh trainer_host_kill BUILD every process of the trainer's host SIGKILLed, the
#                                       trainer started again 3 s later on its run folder
#   test_fleet.sh run BUILD             dfq-run --robots 1 (the fleet's protocol) against dfq-run
#                                       (transition_t): curve.csv and every model identical;
#                                       dfq-run --robots 2 --hosts 3: both robots' transitions
#                                       in the trainer's log, 1..K each, their spools byte for byte
#   test_fleet.sh resume BUILD          dfq-run --robots 2, 6 episodes of robot 1, SIGTERM after
#                                       its 3rd, then dfq-run --resume on the same folder: robot
#                                       1's curve goes on after its last evaluated episode (1..6
#                                       once each), both robots went on, and the trainer's log
#                                       holds each robot's 1..K once (K its spool's highest) and
#                                       every spooled transition byte for byte
#   test_fleet.sh flood BUILD           a trainer and a fleet agent (no world yet) while dfq-flood
#                                       sends malformed, oversized and wrong-type messages on
#                                       DFQ_FLEET_TRANSITION and DFQ_ROBOT_ACK: both survive, each's
#                                       status_t drop counters rise by exactly what was sent on the
#                                       channel it subscribes to (tests/flood_check.sh); then the
#                                       world starts and 3 episodes are stored whole (dfq-log check
#                                       clean, 1..K once each, the spool byte for byte)
#
# Each fault (the first three): the fleet goes on (every robot's stored count grows after the
# fault), the time each robot needed to resume is printed (both watched from the end of the
# fault until the trainer stored a transition the robot made after it; for the robot the fault
# spared: until it stored one more than it had then), and at the end transitions lost = 0:
# the worlds are stopped, every robot's spool is acknowledged, the trainer's log holds each
# robot's transitions 1..K once each (K its spool's highest) and every spooled transition byte
# for byte (dfq-log check --compare).
set -uo pipefail
mode=${1:-}
build=${2:-}
root=$(cd "$(dirname "$0")/.." && pwd)
hosts=$root/tools/dfq-hosts
case "$mode" in
link_down | robot_host_kill | trainer_host_kill | run | resume | flood) ;;
*)
  echo "usage: test_fleet.sh link_down|robot_host_kill|trainer_host_kill|run|resume|flood BUILD_DIR [SECONDS]" >&2
  exit 2
  ;;
esac
if [ "$mode" = run ]; then # dfq-run makes its namespaces and hosts itself
  . "$root/tests/shell_check.sh"
  short=(--seed 2 --first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8 --threads 1)
  "$root/tools/dfq-run" --build "$build" --out "$tmp/plain" --episodes 12 "${short[@]}" > "$tmp/plain.out" 2>&1 ||
    { tail -n 30 "$tmp/plain.out"; die "dfq-run failed"; }
  "$root/tools/dfq-run" --build "$build" --out "$tmp/one" --episodes 12 --robots 1 "${short[@]}" > "$tmp/one.out" 2>&1 ||
    { tail -n 30 "$tmp/one.out"; die "dfq-run --robots 1 failed"; }
  [ "$(awk -F, 'NR > 1' "$tmp/one/curve.csv" | wc -l)" = 12 ] || fail "the fleet's curve has not 12 episodes"
  diff <(cut -d, -f1-8 "$tmp/plain/curve.csv") <(cut -d, -f1-8 "$tmp/one/curve.csv") || fail "the curves differ"
  models=$(cd "$tmp/plain/models" && ls -- *.dfq)
  [ "$(cd "$tmp/one/models" && ls -- *.dfq)" = "$models" ] || fail "other models: $(ls "$tmp/one/models")"
  for m in $models; do cmp "$tmp/plain/models/$m" "$tmp/one/models/$m" || fail "models/$m differs"; done
  "$build/daemons/trainer/dfq-log" check "$tmp/one/transitions.lcmlog" | grep -q "robot robot-1: contiguous" ||
    fail "the --robots 1 log holds no robot's transitions"
  "$root/tools/dfq-run" --build "$build" --out "$tmp/two" --episodes 4 --robots 2 --hosts 3 "${short[@]}" > "$tmp/two.out" 2>&1 ||
    { tail -n 30 "$tmp/two.out"; die "dfq-run --robots 2 --hosts 3 failed"; }
  grep -q '^host 3 ' "$tmp/two/summary.txt" || fail "summary.txt lacks the trainer's host"
  "$build/daemons/trainer/dfq-log" check "$tmp/two/transitions.lcmlog" > "$tmp/check" 2>&1 ||
    { cat "$tmp/check"; fail "the fleet's log is not clean"; }
  for k in 1 2; do
    grep -q "robot robot-$k: contiguous 1\.\.[1-9]" "$tmp/check" || { cat "$tmp/check"; fail "no transitions of robot $k"; }
    "$build/daemons/trainer/dfq-log" check "$tmp/two/transitions.lcmlog" --compare "$tmp/two/robot-$k/agent-spool.lcmlog" \
      > "$tmp/compare" 2>&1 || { cat "$tmp/compare"; fail "robot $k's spool is not in the log byte for byte"; }
  done
  grep "robot robot-" "$tmp/check"
  finish "--robots 1 identical to the plain run ($(wc -w <<< "$models") models); two robots on three hosts, nothing lost"
  exit
fi
if [ "$mode" = resume ]; then # dfq-run makes its namespaces itself
  . "$root/tests/shell_check.sh"
  dfqlog=$build/daemons/trainer/dfq-log run=$tmp/run
  short=(--seed 2 --first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8 --threads 1)
  episodes() { awk -F, 'NR > 1 { e = $1 } END { print e + 0 }' "$run/curve.csv" 2> /dev/null || echo 0; }
  spooled() { # K: the highest transition of robot K's spool
    "$dfqlog" check "$run/robot-$1/agent-spool.lcmlog" 2> /dev/null |
      awk '$2 == "robot" { sub(",", "", $7); print $7; f = 1 } END { if (!f) print 0 }'
  }
  "$root/tools/dfq-run" --build "$build" --out "$run" --episodes 6 --robots 2 "${short[@]}" > "$tmp/first.out" 2>&1 &
  launcher=$!
  for _ in $(seq 1 3000); do [ "$(episodes)" -ge 3 ] && break; kill -0 "$launcher" 2> /dev/null || break; sleep 0.1; done
  kill -TERM "$launcher"
  st=0
  wait "$launcher" || st=$?
  [ "$st" = 143 ] || { tail -n 30 "$tmp/first.out"; die "the interrupted dfq-run exited $st, not 143"; }
  k=$(episodes) made1=$(spooled 1) made2=$(spooled 2)
  [ "$k" -ge 3 ] && [ "$k" -lt 6 ] || die "interrupted after episode $k, not within 3..5"
  grep -q "^INTERRUPTED at episode $k of 6" "$run/summary.txt" || fail "summary.txt: no INTERRUPTED at episode $k"
  echo "interrupted after episode $k of robot 1: spools robot-1 1..$made1, robot-2 1..$made2"
  "$root/tools/dfq-run" --build "$build" --out "$run" --resume > "$tmp/resume.out" 2>&1 ||
    { tail -n 30 "$tmp/resume.out"; die "dfq-run --resume failed"; }
  grep -q "^dfq-run: resuming after episode $k of 6" "$tmp/resume.out" || fail "no resuming line"
  grep -q "^resumed after episode $k$" "$run/summary.txt" || fail "summary.txt does not say it was resumed"
  [ "$(cut -d, -f1 "$run/curve.csv" | tail -n +2 | tr '\n' ' ')" = "$(seq 1 6 | tr '\n' ' ')" ] ||
    { cat "$run/curve.csv"; fail "the resumed curve does not hold episodes 1..6 once each"; }
  "$dfqlog" check "$run/transitions.lcmlog" > "$tmp/check" 2>&1 || { cat "$tmp/check"; fail "the trainer's log is not clean"; }
  for r in 1 2; do
    n=$(spooled "$r")
    made=made$r
    [ "$n" -gt "${!made}" ] || fail "robot $r made nothing after the resume (its spool 1..$n)"
    grep -q "robot robot-$r: contiguous 1\.\.$n, highest $n$" "$tmp/check" ||
      { cat "$tmp/check"; fail "robot $r: the log does not hold its spool's 1..$n once each"; }
    "$dfqlog" check "$run/transitions.lcmlog" --compare "$run/robot-$r/agent-spool.lcmlog" > "$tmp/compare" 2>&1 ||
      { cat "$tmp/compare"; fail "robot $r: its spool is not in the log byte for byte"; }
  done
  grep "robot robot-" "$tmp/check"
  finish "interrupted after episode $k, resumed to 6: robot-1 1..$(spooled 1), robot-2 1..$(spooled 2), nothing lost"
  exit
fi
if [ "$mode" = flood ]; then # one host: the namespace ctest's dfq-netns made
  [ "$(readlink /proc/self/ns/net)" != "$(readlink /proc/1/ns/net)" ] || [ "$(id -u)" != 0 ] ||
    { echo "FAIL: run me inside tools/dfq-netns" >&2; exit 1; }
  . "$root/tests/shell_check.sh"
  . "$root/tests/flood_check.sh" # socket_drops, flood_sent, flood_accounted
  url="udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304" wurl="udpm://239.255.76.67:7671?ttl=0"
  dfqlog=$build/daemons/trainer/dfq-log probe=$build/tests/dfq-probe
  loop=(--first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8 --threads 1 --seed 2)
  pids=()
  trap 'kill "${pids[@]}" 2> /dev/null; rm -rf "$tmp"' EXIT
  "$build/daemons/trainer/dfq-trainer" --lcm-url "$url" --run "$tmp/run" --updates latest --quiet "${loop[@]}" \
    > "$tmp/trainer.log" 2>&1 &
  tp=$! pids+=($!)
  # the robot waits for its world's task while the flood runs (it has subscribed to the trainer's bus)
  "$build/daemons/agent/dfq-agent" --fleet --world robot-1 --lcm-url "$wurl" --trainer-lcm-url "$url" --seed 2 \
    --episodes 3 --eval none --threads 1 --task-timeout 300 --spool "$tmp/spool" --curve "$tmp/curve.csv" \
    > "$tmp/agent.log" 2>&1 &
  ap=$! pids+=($!)
  status() { # FILE: both daemons' status_t counters (dfq-probe), a few tries while they start
    local i
    for i in 1 2 3 4 5; do "$probe" --lcm-url "$url" --channel none --status trainer,agent > "$1" && return 0; done
    cat "$1" "$tmp"/*.log
    die "the trainer or the agent does not answer a status request"
  }
  rise() { # DAEMON: "MALFORMED OVERSIZED UNKNOWN" counted between status0 and status1
    awk -v d="$1" '$1 == "status" && $2 == d { m[FILENAME] = $6; o[FILENAME] = $8; u[FILENAME] = $12 }
      END { a = ARGV[1]; b = ARGV[2]; print m[b] - m[a], o[b] - o[a], u[b] - u[a] }' "$tmp/status0" "$tmp/status1"
  }
  status "$tmp/status0"
  kt=$(socket_drops "$tp") ka=$(socket_drops "$ap")
  "$build/tests/dfq-flood" --lcm-url "$url" --rate 1500 --seconds 3 --channels DFQ_FLEET_TRANSITION,DFQ_ROBOT_ACK \
    > "$tmp/flood.out" || die "dfq-flood failed"
  sleep 1 # what is still queued
  for p in trainer:$tp agent:$ap; do kill -0 "${p#*:}" 2> /dev/null || die "the ${p%%:*} died in the flood"; done
  status "$tmp/status1"
  cat "$tmp/flood.out"
  for c in DFQ_FLEET_TRANSITION DFQ_ROBOT_ACK; do
    for k in malformed oversized wrong; do [ "$(flood_sent "$tmp/flood.out" "$k" "$c")" -gt 0 ] || fail "no $k message on $c"; done
  done
  flood_accounted trainer "$tmp/flood.out" "$(rise trainer)" $(($(socket_drops "$tp") - kt)) DFQ_FLEET_TRANSITION ||
    fail "the trainer's counters do not account for the flood on DFQ_FLEET_TRANSITION"
  flood_accounted agent "$tmp/flood.out" "$(rise agent)" $(($(socket_drops "$ap") - ka)) DFQ_ROBOT_ACK ||
    fail "the fleet agent's counters do not account for the flood on DFQ_ROBOT_ACK"
  # right after it: the robot's world starts, 3 episodes, every transition stored once
  "$build/daemons/render/dfq-render" --lcm-url "$wurl" --world robot-1 --seed 2 > "$tmp/render.log" 2>&1 &
  rp=$! pids+=($!)
  for _ in $(seq 1 3000); do kill -0 "$ap" 2> /dev/null || break; sleep 0.1; done
  kill -0 "$ap" 2> /dev/null && { tail "$tmp"/*.log; die "the agent did not finish 3 episodes within 300 s"; }
  st=0
  wait "$ap" || st=$?
  [ "$st" = 0 ] || { tail "$tmp/agent.log"; fail "the agent exited with $st"; }
  kill -TERM "$rp" "$tp"
  wait "$tp" || { tail "$tmp/trainer.log"; fail "the trainer did not exit cleanly"; }
  wait "$rp" || fail "the world did not exit cleanly"
  n=$("$dfqlog" check "$tmp/spool" 2> /dev/null | awk '$2 == "robot" { sub(",", "", $7); print $7 }')
  "$dfqlog" check "$tmp/run/transitions.lcmlog" > "$tmp/check" 2>&1 || { cat "$tmp/check"; fail "the trainer's log is not clean"; }
  grep -q "robot robot-1: contiguous 1\.\.$n, highest $n$" "$tmp/check" ||
    { cat "$tmp/check"; fail "the log does not hold the spool's 1..$n once each"; }
  "$dfqlog" check "$tmp/run/transitions.lcmlog" --compare "$tmp/spool" > "$tmp/compare" 2>&1 ||
    { cat "$tmp/compare"; fail "the spool is not in the log byte for byte"; }
  [ "$(grep -c '^episode *[0-9]*:' "$tmp/agent.log")" = 3 ] || { tail "$tmp/agent.log"; fail "the robot did not run 3 episodes"; }
  finish "$(awk '$1 == "total" { print $2 }' "$tmp/flood.out") bad messages on the fleet's channels, every one counted; then 1..$n stored"
  exit
fi
if [ -z "${DFQ_HOSTS_NETNS:-}" ]; then
  [ "$(readlink /proc/self/ns/net)" != "$(readlink /proc/1/ns/net)" ] || [ "$(id -u)" != 0 ] ||
    { echo "FAIL: run me inside tools/dfq-netns" >&2; exit 1; }
  exec "$hosts" --hosts 3 -- "$0" "$@"
fi
. "$root/tests/shell_check.sh"
outage=${3:-30}
url="udpm://239.255.76.67:7667?ttl=1" # the trainer's bus, across the bridge
dfqlog=$build/daemons/trainer/dfq-log
run=$tmp/run
mkdir -p "$run" "$tmp/logs"
loop=(--first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8 --threads 1 --seed 2)
declare -A pid

start_trainer() {
  nice -n 10 "$hosts" --on 3 "$build/daemons/trainer/dfq-trainer" --lcm-url "$url" --run "$run" --updates latest \
    --quiet "${loop[@]}" >> "$tmp/logs/trainer.log" 2>&1 &
  pid[trainer]=$!
}
start_robot() { # K [--resume]: robot K's world and agent on host K, on its own world bus
  local k=$1 wurl="udpm://239.255.76.67:$((7670 + $1))?ttl=0"
  shift
  nice -n 10 "$hosts" --on "$k" "$build/daemons/render/dfq-render" --lcm-url "$wurl" --world "robot-$k" --seed "$k" \
    >> "$tmp/logs/render-$k.log" 2>&1 &
  pid[render-$k]=$!
  nice -n 10 "$hosts" --on "$k" "$build/daemons/agent/dfq-agent" --fleet --world "robot-$k" --lcm-url "$wurl" \
    --trainer-lcm-url "$url" --seed "$k" --episodes 0 --eval none --threads 1 --spool "$tmp/robot-$k.spool" \
    --curve "$tmp/robot-$k.csv" "$@" >> "$tmp/logs/agent-$k.log" 2>&1 &
  pid[agent-$k]=$!
}
stored() { # K: robot K's transitions the trainer's log holds without a gap (0: none yet)
  "$dfqlog" check "$run/transitions.lcmlog" 2> /dev/null |
    awk -v r="robot-$1:" '$2 == "robot" && $3 == r { split($5, a, "[.,]"); print a[3]; f = 1 } END { if (!f) print 0 }'
}
spooled() { # K: the highest transition of robot K's spool
  "$dfqlog" check "$tmp/robot-$1.spool" 2> /dev/null |
    awk '$2 == "robot" { sub(",", "", $7); print $7; f = 1 } END { if (!f) print 0 }'
}
wait_stored() { # K N SECONDS: until robot K has more than N stored (status 1 if not in time)
  local t0
  t0=$(date +%s)
  while [ "$(stored "$1")" -le "$2" ]; do
    [ $(($(date +%s) - t0)) -le "$3" ] || return 1
    sleep 0.2
  done
}
resume_times() { # SECONDS N1 N2: the seconds from now until robot K has more than NK stored,
  local t0 now k # both robots watched at once, into r1 and r2 ("never" after SECONDS)
  t0=$(date +%s.%N) r1="" r2=""
  while [ -z "$r1" ] || [ -z "$r2" ]; do
    now=$(date +%s.%N)
    for k in 1 2; do
      local -n r=r$k
      [ -z "$r" ] && [ "$(stored "$k")" -gt "$((k == 1 ? $2 : $3))" ] && r=$(awk -v a="$t0" -v b="$now" 'BEGIN { printf "%.1f", b - a }')
    done
    if awk -v a="$t0" -v b="$now" -v m="$1" 'BEGIN { exit !(b - a > m) }'; then
      r1=${r1:-never} r2=${r2:-never}
    fi
    sleep 0.1
  done
}
kill_host() { # K: SIGKILL every process in host K's namespace (but the one that holds it)
  local ns p
  read -r -a nets <<< "$DFQ_HOSTS_NETNS"
  ns=$(readlink "${nets[$(($1 - 1))]}")
  for p in $(ls /proc | grep -E '^[0-9]+$'); do
    [ "$(readlink "/proc/$p/ns/net" 2> /dev/null)" = "$ns" ] || continue
    [ "$(tr '\0' ' ' < "/proc/$p/cmdline" 2> /dev/null)" = "sleep infinity " ] && continue
    kill -KILL "$p" 2> /dev/null
  done
}
show_logs() { for f in "$tmp"/logs/*.log; do echo "== $f"; tail -n 8 "$f"; done; }

start_trainer
sleep 0.5
start_robot 1
start_robot 2
for k in 1 2; do # both robots under way: an update covered some of each
  wait_stored "$k" 40 60 || { show_logs; die "robot $k: fewer than 41 transitions stored within 60 s"; }
done
before1=$(stored 1) before2=$(stored 2)
echo "before the fault: robot-1 $before1, robot-2 $before2 transitions stored"

case "$mode" in
link_down)
  ip link set host1 down || die "cannot take robot 1's link down"
  echo "robot 1's link (bridge port host1) down for $outage s"
  sleep "$outage"
  during1=$(stored 1) during2=$(stored 2) made1=$(spooled 1)
  ip link set host1 up || die "cannot bring robot 1's link up"
  [ "$during2" -gt "$before2" ] || fail "robot 2 stored nothing while robot 1's link was down"
  echo "during the outage: robot-1 made $made1 (stored $during1), robot-2 stored $((during2 - before2)) more"
  resume_times 60 "$made1" "$(spooled 2)"
  grep -q "trainer heard again" "$tmp/logs/agent-1.log" || fail "robot 1 never said it heard the trainer again"
  ;;
robot_host_kill)
  kill_host 2
  wait "${pid[agent-2]}" "${pid[render-2]}" 2> /dev/null
  during1=$(stored 1)
  sleep 3
  made2=$(spooled 2)
  echo "robot 2's host killed (SIGKILL, its spool holds 1..$made2); restarted 3 s later"
  start_robot 2 --resume
  resume_times 60 "$during1" "$made2"
  grep -q "the spool .* holds transitions 1\.\.$made2 of an earlier run" "$tmp/logs/agent-2.log" ||
    fail "the restarted robot 2 did not read its spool back"
  ;;
trainer_host_kill)
  kill_host 3
  wait "${pid[trainer]}" 2> /dev/null
  sleep 3
  made1=$(spooled 1) made2=$(spooled 2)
  echo "the trainer's host killed (SIGKILL); restarted 3 s later (spools: robot-1 1..$made1, robot-2 1..$made2)"
  start_trainer
  resume_times 90 "$made1" "$made2"
  grep -q "resumed from" "$tmp/logs/trainer.log" || fail "the trainer did not resume from its log"
  ;;
esac
echo "time to resume: robot-1 $r1 s, robot-2 $r2 s"
[ "$r1" != never ] && [ "$r2" != never ] || fail "a robot did not resume (or go on) after the fault"

# the end: the worlds stop (no new transitions), every spooled one must be acknowledged
for k in 1 2; do kill -TERM "${pid[render-$k]}" 2> /dev/null; done
for k in 1 2; do wait "${pid[render-$k]}" 2> /dev/null; done
sleep 0.5
for k in 1 2; do
  n=$(spooled "$k")
  for _ in $(seq 1 100); do [ "$(stored "$k")" -ge "$n" ] && break; sleep 0.2; done
  [ "$(stored "$k")" = "$n" ] || fail "robot $k: the trainer stores 1..$(stored "$k") of its spool's 1..$n"
done
for k in 1 2; do kill -TERM "${pid[agent-$k]}" 2> /dev/null; done
for k in 1 2; do wait "${pid[agent-$k]}" 2> /dev/null; done
kill -TERM "${pid[trainer]}" 2> /dev/null
wait "${pid[trainer]}" 2> /dev/null
"$dfqlog" check "$run/transitions.lcmlog" > "$tmp/check" 2>&1 || { cat "$tmp/check"; fail "the trainer's log is not clean"; }
for k in 1 2; do
  n=$(spooled "$k")
  grep -q "robot robot-$k: contiguous 1\.\.$n, highest $n$" "$tmp/check" ||
    { cat "$tmp/check"; fail "robot $k: the log does not hold 1..$n once each"; }
  "$dfqlog" check "$run/transitions.lcmlog" --compare "$tmp/robot-$k.spool" > "$tmp/compare" 2>&1 ||
    { cat "$tmp/compare"; fail "robot $k: its spool is not in the log byte for byte"; }
  grep "of 1 robots, all in" "$tmp/compare"
  lost[$k]=$((n - $(stored "$k")))
done
grep -v "^.*: robot " "$tmp/check" | head -n 1
[ "$failures" = 0 ] || show_logs
finish "$mode: transitions lost = ${lost[1]:-?} (robot-1, 1..$(spooled 1)) and ${lost[2]:-?} (robot-2, 1..$(spooled 2)); resumed after $r1 s and $r2 s"
