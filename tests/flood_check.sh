# flood_check.sh: what a flood of bad messages (dfq-flood, tests/dfq_flood.c) must leave in a
# daemon's drop counters, sourced by the flood tests (test_daemons.sh flood, test_fleet.sh
# flood): every message sent on a channel the daemon subscribes to is exactly one drop of its
# kind (malformed, oversized, unknown: another type; an impossible or changed task on DFQ_TASK
# is refused as malformed), unless the kernel dropped datagrams at the daemon's sockets
# (/proc/net/udp): then the shortfall must be within those, and is stated.

# socket_drops PID: the datagrams the kernel dropped at the UDP sockets of process PID so far
socket_drops() {
  local p=$1 inodes
  inodes=$(ls -l /proc/"$p"/fd 2>/dev/null | sed -n 's/.*socket:\[\([0-9]*\)\].*/\1/p' | sort -u)
  awk -v list="$(echo $inodes)" 'BEGIN { n = split(list, x, " "); for (i = 1; i <= n; i++) want[x[i]] = 1 }
       NR > 1 && ($10 in want) { d += $NF } END { print d + 0 }' /proc/net/udp
}

# flood_sent FLOOD_OUT KIND CHANNEL...: the sum of dfq-flood's "sent CHANNEL KIND COUNT" lines
flood_sent() {
  local out=$1 kind=$2 c s=0 v
  shift 2
  for c in "$@"; do
    v=$(awk -v c="$c" -v k="$kind" '$1 == "sent" && $2 == c && $3 == k { print $4 }' "$out")
    s=$((s + ${v:-0}))
  done
  echo $s
}

# flood_accounted NAME FLOOD_OUT "M O U" KERNEL_DROPS CHANNEL...: prints what was sent on the
# daemon's channels against what it counted (M malformed, O oversized, U unknown; the
# impossible tasks among the malformed); status 1 if the counts do not account for the flood
flood_accounted() {
  local name=$1 out=$2 m o u lost=$4 sm si so su short
  read -r m o u <<< "$3"
  shift 4
  si=$(flood_sent "$out" impossible "$@")
  sm=$(($(flood_sent "$out" malformed "$@") + si)) so=$(flood_sent "$out" oversized "$@") su=$(flood_sent "$out" wrong "$@")
  echo "$name: sent malformed $sm (impossible tasks $si among them), oversized $so, wrong type $su;" \
    "counted malformed $m, oversized $o, unknown $u (kernel socket drops $lost)"
  [ "$m $o $u" != "$sm $so $su" ] || return 0
  short=$((sm + so + su - m - o - u))
  if [ "$lost" -gt 0 ] && [ "$m" -le "$sm" ] && [ "$o" -le "$so" ] && [ "$u" -le "$su" ] && [ "$short" -le "$lost" ]; then
    echo "  $name: $short flood messages never reached it (its socket dropped $lost datagrams)"
    return 0
  fi
  return 1
}
