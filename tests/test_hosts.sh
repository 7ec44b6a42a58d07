#!/usr/bin/env bash
# test_hosts.sh: the simulated hosts of issue 18 (tools/dfq-hosts, docs/fleet.md). Run inside
# a private network namespace of its own (tools/dfq-netns), whose counters show that nothing
# dfq-hosts made ever sent a packet there.
#
#   test_hosts.sh hosts BUILD      three hosts: each has lo and eth0 only, its own address, no
#                                  route but its subnet and 224.0.0.0/4 on eth0; a multicast
#                                  datagram sent on host 3 reaches hosts 1 and 2 through the
#                                  bridge; usage errors exit 2; SIGKILL to dfq-hosts leaves no
#                                  process; the same unprivileged (a user namespace) if root
#   test_hosts.sh two_hosts BUILD  dfq-run --hosts 2 (the worlds and the agent on host 1, the
#                                  trainer and the logger on host 2) against dfq-run on one
#                                  host, the same seed: curve.csv (columns 1-8) and every model
#                                  identical; host 1 sent the transitions (not the evaluation
#                                  world's bus: ttl=0), host 2 the models, across the bridge
#                                  (logs/hosts-traffic.txt)
#   test_hosts.sh daemon_kill BUILD dfq-run --hosts 2, its trainer (on host 2) SIGKILLed: dfq-run
#                                  exits 1 within 10 s naming it, no process of the run left
set -uo pipefail
mode=$1
build=$2
root=$(cd "$(dirname "$0")/.." && pwd)
. "$root/tests/shell_check.sh"
hosts=$root/tools/dfq-hosts
[ "$(readlink /proc/self/ns/net)" != "$(readlink /proc/1/ns/net)" ] || [ "$(id -u)" != 0 ] ||
  die "run me inside tools/dfq-netns (the counters of my namespace are the check)"
counters() { ip -o link; tail -n +3 /proc/net/dev; ip route show table all; }
counters > "$tmp/before"
untouched() { # nothing dfq-hosts made showed up in this namespace, not one packet was sent here
  counters > "$tmp/after"
  diff "$tmp/before" "$tmp/after" > /dev/null ||
    { diff "$tmp/before" "$tmp/after"; fail "this namespace's interfaces, counters or routes changed"; }
}
row() { # FILE HOST IFACE FIELD: one counter of a dfq-hosts --traffic table
  awk -v h="$2" -v i="$3" -v f="$4" '$1 == "host" && $2 == "interface" { for (c = 1; c <= NF; c++) n[$c] = c }
    $1 == h && $2 == i { print $(n[f]) }' "$1"
}

hosts_check() { # PREFIX...: the three-host checks, dfq-hosts run through PREFIX (as a user)
  "$@" "$hosts" --hosts 3 -- bash -c '
    for k in 1 2 3; do
      echo "== host $k"; "$0" --on "$k" ip -o -4 addr show; "$0" --on "$k" ip route show table all
      "$0" --on "$k" ip -o link | cut -d: -f2 | tr -d " "
    done
    echo "== bridge"; ip -o link | cut -d: -f2 | tr -d " " | sed "s/@.*//"; ip route show table main
    "$0" --on 3 bash -c "echo datagram > /dev/udp/239.255.76.67/7667"
    sleep 0.2; "$0" --traffic' "$hosts" > "$tmp/three" 2>&1 || { cat "$tmp/three"; fail "dfq-hosts --hosts 3 failed"; return; }
  for k in 1 2 3; do
    sed -n "/^== host $k/,/^==/p" "$tmp/three" > "$tmp/h$k"
    grep -q "eth0 *inet 10\.77\.0\.$k/24" "$tmp/h$k" || fail "host $k: no address 10.77.0.$k/24 on eth0"
    grep -q '^224\.0\.0\.0/4 dev eth0' "$tmp/h$k" || fail "host $k: no multicast route on eth0"
    ! grep -q '^default\|^224.* dev lo' "$tmp/h$k" || fail "host $k: a default route or multicast on lo"
    [ "$(grep -c 'dev lo\|dev eth0' "$tmp/h$k")" = "$(grep -c 'dev' "$tmp/h$k")" ] || fail "host $k: a route not on lo or eth0"
    [ "$(grep -vc '^==\|dev\|inet' "$tmp/h$k")" = 2 ] && grep -q '^eth0@' "$tmp/h$k" ||
      { cat "$tmp/h$k"; fail "host $k: interfaces other than lo and eth0"; }
  done
  [ "$(sed -n '/^== bridge/,/^host interface/p' "$tmp/three" | grep -c '^lo$\|^br0$\|^host[123]$')" = 5 ] ||
    { cat "$tmp/three"; fail "the bridge's namespace: not lo, br0, host1..3"; }
  ! sed -n '/^== bridge/,/^host interface/p' "$tmp/three" | grep -q '^default\|^224' || fail "a route in the bridge's namespace"
  n=$(wc -c <<< datagram) # the datagram: 9 bytes of UDP data, 51 on the wire
  for k in 1 2; do [ "$(row "$tmp/three" "$k" eth0 rx_bytes)" = $((n + 42)) ] || fail "host $k did not receive the datagram"; done
  [ "$(row "$tmp/three" 3 eth0 tx_bytes)" = $((n + 42)) ] || { cat "$tmp/three"; fail "host 3 sent other than the datagram"; }
  [ "$(row "$tmp/three" 0 host3 rx_bytes)" = $((n + 42)) ] || fail "the bridge's port host3 did not carry it"
}

case "$mode" in
hosts)
  hosts_check
  if [ "$(id -u)" = 0 ] && setpriv --reuid 65534 --regid 65534 --clear-groups test -x "$hosts" 2> /dev/null; then
    hosts_check setpriv --reuid 65534 --regid 65534 --clear-groups
    echo "unprivileged (uid 65534, a user namespace): the same"
  fi
  expect 2 "bad --hosts '1' (2..16)" -- "$hosts" --hosts 1 -- true
  expect 2 "a command is required" -- "$hosts" --hosts 2
  expect 2 "--on and --traffic work only inside dfq-hosts" -- env -u DFQ_HOSTS_NETNS "$hosts" --on 1 true
  expect 2 "no host '3' (hosts 1..2)" -- "$hosts" --hosts 2 -- "$hosts" --on 3 true
  expect 7 -- "$hosts" -- sh -c 'exit 7'
  # SIGKILL: the kernel ends every process (the hosts' holders too), so their namespaces go
  "$hosts" -- sleep 1018 > /dev/null 2>&1 &
  launcher=$!
  for _ in $(seq 1 100); do cmd=$(pgrep -n -f '^sleep 1018$') && break; sleep 0.05; done
  [ -n "${cmd:-}" ] || die "dfq-hosts did not start its command"
  ns=$(ps -o pidns= -p "$cmd" | tr -d ' ')
  [ "$(ps -eo pidns=,args= | awk -v n="$ns" '$1 == n && /sleep infinity/' | wc -l)" = 2 ] || fail "not 2 holders"
  kill -KILL "$launcher"
  wait "$launcher" 2> /dev/null
  for _ in $(seq 1 40); do left=$(ps -eo pidns=,pid=,args= | awk -v n="$ns" '$1 == n'); [ -z "$left" ] && break; sleep 0.05; done
  [ -z "$left" ] || { echo "$left"; fail "processes outlived dfq-hosts's SIGKILL"; }
  untouched
  finish "three hosts, their addresses and routes; a datagram across the bridge; SIGKILL leaves nothing"
  ;;
two_hosts)
  short=(--episodes 25 --seed 2 --first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8
         --threads 1)
  t0=$(date +%s)
  "$root/tools/dfq-run" --build "$build" --out "$tmp/one" "${short[@]}" > "$tmp/one.out" 2>&1 ||
    { tail -n 30 "$tmp/one.out"; die "the one-host run failed"; }
  t1=$(date +%s)
  "$root/tools/dfq-run" --build "$build" --out "$tmp/two" --hosts 2 "${short[@]}" > "$tmp/two.out" 2>&1 ||
    { tail -n 30 "$tmp/two.out"; die "the two-host run failed"; }
  t2=$(date +%s)
  echo "one host $((t1 - t0)) s, two hosts $((t2 - t1)) s"
  grep -q 'LCM udpm://239.255.76.67:7667?ttl=1' "$tmp/two.out" || fail "the two-host run was not on ttl=1"
  [ "$(awk -F, 'NR > 1' "$tmp/two/curve.csv" | wc -l)" = 25 ] || fail "the two-host curve has not 25 episodes"
  diff <(cut -d, -f1-8 "$tmp/one/curve.csv") <(cut -d, -f1-8 "$tmp/two/curve.csv") || fail "the curves differ"
  models=$(cd "$tmp/one/models" && ls -- *.dfq)
  [ "$(cd "$tmp/two/models" && ls -- *.dfq)" = "$models" ] || fail "other models: $(ls "$tmp/two/models")"
  [ "$(wc -w <<< "$models")" -ge 3 ] || fail "only $(wc -w <<< "$models") models"
  for m in $models; do cmp "$tmp/one/models/$m" "$tmp/two/models/$m" || fail "models/$m differs"; done
  traffic=$tmp/two/logs/hosts-traffic.txt
  cat "$traffic"
  grep '^host [12] ' "$tmp/two/summary.txt" || fail "summary.txt does not give the hosts' traffic"
  sent1=$(row "$traffic" 1 eth0 tx_bytes) sent2=$(row "$traffic" 2 eth0 tx_bytes)
  # host 1 sends every transition's observations (25 episodes, over 1 MB), host 2 the models
  [ "${sent1:-0}" -gt 1000000 ] || fail "host 1 sent ${sent1:-no} bytes"
  # ... but not the evaluation world's observations (about 17 MB): that bus stays on host 1
  [ "${sent1:-0}" -lt 5000000 ] || fail "host 1 sent $sent1 bytes: the evaluation bus crossed the bridge"
  [ "${sent2:-0}" -gt 100000 ] || fail "host 2 sent ${sent2:-no} bytes"
  [ "$(row "$traffic" 2 eth0 rx_bytes)" -ge "$sent1" ] || fail "host 2 received less than host 1 sent"
  [ "$(row "$traffic" 0 host1 rx_bytes)" = "$sent1" ] || fail "the bridge's port host1 did not carry host 1's bytes"
  untouched
  finish "two hosts identical to one ($(wc -w <<< "$models") models), host 1 sent $sent1 bytes, host 2 $sent2"
  ;;
daemon_kill)
  # supervision across hosts: the trainer (host 2) SIGKILLed after episode 3 ends the run
  "$root/tools/dfq-run" --build "$build" --out "$tmp/run" --hosts 2 --episodes 300 --eval local --seed 2 \
    --first-training 60 --pretrain-epochs 4 --pretrain-epochs-local 4 --finetune-epochs 8 > "$tmp/out" 2>&1 &
  launcher=$!
  for _ in $(seq 1 1200); do
    [ "$(grep -c '^episode' "$tmp/out")" -ge 3 ] && break
    kill -0 "$launcher" 2> /dev/null || { cat "$tmp/out"; die "dfq-run ended early"; }
    sleep 0.1
  done
  trainer=$(pgrep -f "dfq-trainer .*--run $tmp/run") || die "no trainer"
  [ "$(readlink "/proc/$trainer/ns/net")" != "$(readlink "/proc/$(pgrep -f "dfq-agent .*$tmp/run" | head -n 1)/ns/net")" ] ||
    fail "the trainer and the agent share a host"
  ns=$(ps -o pidns= -p "$trainer" | tr -d ' ')
  kill -KILL "$trainer"
  st=0
  for _ in $(seq 1 200); do kill -0 "$launcher" 2> /dev/null || break; sleep 0.05; done
  kill -0 "$launcher" 2> /dev/null && { kill -KILL "$launcher"; die "dfq-run did not end within 10 s"; }
  wait "$launcher" || st=$?
  [ "$st" = 1 ] || { cat "$tmp/out"; fail "dfq-run exited $st, not 1"; }
  grep -q "dfq-run: trainer (pid [0-9]*) was killed by signal 9 (KILL); stopping the other daemons" "$tmp/out" ||
    { cat "$tmp/out"; fail "dfq-run did not name the trainer"; }
  grep -q "^STOPPED at episode [0-9]* of 300: trainer (pid [0-9]*) was killed" "$tmp/run/summary.txt" ||
    fail "summary.txt does not say why the run stopped"
  for _ in $(seq 1 40); do left=$(ps -eo pidns=,pid=,args= | awk -v n="$ns" '$1 == n'); [ -z "$left" ] && break; sleep 0.05; done
  [ -z "$left" ] || { echo "$left"; fail "processes outlived dfq-run"; }
  untouched
  finish "the trainer on host 2 SIGKILLed: dfq-run exited 1 naming it, nothing left"
  ;;
*)
  echo "usage: test_hosts.sh hosts|two_hosts|daemon_kill BUILD_DIR" >&2
  exit 2
  ;;
esac
