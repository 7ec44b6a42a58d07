# dfq-supervise.sh: the supervisor of the launchers (tools/dfq-run, dfq-camera-run, dfq-soak),
# sourced by them after tools/dfq-layout.sh (installed beside it, in PREFIX/share/dfq). As s6 or runit do: every daemon is a child started here and reaped here;
# the first that exits unexpectedly is named (exit status or signal, the last lines of its
# log), the others are stopped (SIGTERM, the newest first, SIGKILL after a timeout) and the
# launcher exits 1; SIGINT, SIGTERM or SIGHUP stop everything the same way and the launcher
# exits 128 + the signal's number, saying it was interrupted. Run as PID 1 of a private PID
# namespace (tools/dfq-netns --pid), the last sweep also stops whatever else is in it (tee,
# a daemon's children), and the kernel kills the rest when the launcher ends.
#
#   sup_init PROGRAM                   names the messages; installs the signal and exit traps
#   sup_start NAME LOG CMD...          starts CMD in the background, stdout and stderr onto LOG
#   sup_track NAME PID LOG             supervises a child started otherwise (redirections of its own)
#   sup_forget NAME                    no longer supervised (a daemon the launcher kills on purpose)
#   sup_wait [NAME]                    waits until NAME exits 0 (and forgets it); if NAME fails or
#                                      another daemon ends first, sup_fail reports it and exits 1
#   sup_alive NAME                     whether NAME runs
#   sup_check [NAME]                   exits through sup_fail if a supervised daemon (not NAME) ended
#   sup_stop_all                       stops every daemon; 1 if one exited with a failure
#   sup_logger BUILD                   the lcm-logger the build found (sets sup_lcm_logger)
#   sup_episodes CURVE                 the last episode of a curve.csv (0: none)
#   sup_run_config FILE LOOP_ARRAY     writes the grid-world run's settings for its daemons
#                                      (run.conf: a [PROGRAM] section each, read with --config)
#   sup_stop_line WHY CURVE TOTAL      "STOPPED at episode N of TOTAL: WHY" or "INTERRUPTED at ..."
#   sup_check_options CMD...           CMD --check-options: the daemon parses its options as it
#                                      would run, starts nothing; its status (2: refused) if not 0
# A launcher may define sup_on_stop WHY (called once, after the daemons stopped, with
# "interrupted by SIGTERM" or "trainer (pid P) was killed by signal 9 (KILL)" ...) to record it.

sup_prog=launcher sup_names=() sup_pids=() sup_logs=() sup_stopping="" sup_i=0
sup_stop_timeout=${DFQ_STOP_TIMEOUT:-10}

sup_init() {
  sup_prog=$1
  local s
  for s in INT TERM HUP; do trap "sup_interrupted $s" "$s"; done
  trap 'sup_left_over' EXIT
}

sup_left_over() { # the launcher ends another way (set -e, exit 1): its daemons stop first
  [ ${#sup_pids[@]} -eq 0 ] || sup_stop_all || true
}

sup_index() { # NAME: its index in the tables into sup_i (status 1: not supervised). No $(...):
  local i      # a Ctrl-C reaches a command substitution's subshell too, and would end it
  for i in "${!sup_names[@]}"; do [ "${sup_names[$i]}" = "$1" ] && { sup_i=$i; return 0; }; done
  return 1
}

sup_track() {
  local i idx=("${!sup_names[@]}")
  if sup_index "$1"; then
    i=$sup_i
  else # after the newest (forgotten ones leave holes)
    i=0
    [ ${#idx[@]} -eq 0 ] || i=$((idx[-1] + 1))
  fi
  sup_names[$i]=$1 sup_pids[$i]=$2 sup_logs[$i]=$3
}

sup_start() {
  local name=$1 log=$2
  shift 2
  "$@" >> "$log" 2>&1 &
  sup_track "$name" $! "$log"
}

sup_forget() {
  sup_index "$1" || return 0
  unset "sup_names[$sup_i]" "sup_pids[$sup_i]" "sup_logs[$sup_i]"
}

sup_alive() { sup_index "$1" && kill -0 "${sup_pids[$sup_i]}" 2> /dev/null; }

sup_pid() { sup_index "$1" && echo "${sup_pids[$sup_i]}"; }

sup_describe() { # STATUS: "exited with status N" or "was killed by signal N (NAME)"
  if [ "$1" -gt 128 ] && [ "$1" -lt 160 ]; then
    echo "was killed by signal $(($1 - 128)) ($(kill -l "$(($1 - 128))" 2> /dev/null || echo '?'))"
  else
    echo "exited with status $1"
  fi
}

sup_fail() { # INDEX STATUS: a daemon ended unexpectedly: name it, stop the rest, exit 1
  local i=$1 why
  # a Ctrl-C reaches the daemons and the launcher together: one that stopped on it is no
  # failure, and the launcher's trap, pending, runs after this sleep (and exits)
  sleep 0.1
  why="${sup_names[$i]} (pid ${sup_pids[$i]}) $(sup_describe "$2")"
  echo "$sup_prog: $why; stopping the other daemons" >&2
  if [ -s "${sup_logs[$i]}" ]; then
    echo "$sup_prog: the last lines of ${sup_logs[$i]}:" >&2
    tail -n 5 "${sup_logs[$i]}" | sed 's/^/    /' >&2
  fi
  sup_forget "${sup_names[$i]}"
  sup_end "$why" 1
}

sup_interrupted() { # SIGNAL
  [ -z "$sup_stopping" ] || return 0
  echo "$sup_prog: interrupted by SIG$1; stopping every daemon" >&2
  sup_end "interrupted by SIG$1" $((128 + $(kill -l "$1")))
}

sup_end() { # WHY STATUS: records WHY (sup_on_stop), stops everything, exits STATUS
  sup_stopping=1
  trap '' INT TERM HUP
  sup_stop_all || true
  if declare -F sup_on_stop > /dev/null; then sup_on_stop "$1" || true; fi
  echo "$sup_prog: stopped ($1)" >&2
  exit "$2"
}

sup_check() { # exits through sup_fail if a supervised daemon other than NAME has ended
  local i st
  for i in "${!sup_pids[@]}"; do
    [ "${sup_names[$i]}" != "${1:-}" ] || continue
    if ! kill -0 "${sup_pids[$i]}" 2> /dev/null; then
      st=0
      wait "${sup_pids[$i]}" 2> /dev/null || st=$?
      sup_fail "$i" "$st"
    fi
  done
}

sup_wait() { # (bash reaps its children at once; `wait -n` misses those it reaped already)
  local main=${1:-} st
  while :; do
    sup_check "$main"
    if [ -n "$main" ] && ! sup_alive "$main"; then
      st=0
      wait "${sup_pids[$sup_i]}" 2> /dev/null || st=$?
      [ "$st" -eq 0 ] || sup_fail "$sup_i" "$st"
      sup_forget "$main"
      return 0
    fi
    sleep 0.2
  done
}

sup_stop_all() {
  local i k rc=0 st p
  local idx=("${!sup_pids[@]}")
  for ((k = ${#idx[@]} - 1; k >= 0; k--)); do
    i=${idx[$k]}
    p=${sup_pids[$i]}
    kill -TERM "$p" 2> /dev/null || true
    for ((st = 0; st < sup_stop_timeout * 20; st++)); do kill -0 "$p" 2> /dev/null || break; sleep 0.05; done
    if kill -0 "$p" 2> /dev/null; then
      echo "$sup_prog: ${sup_names[$i]} (pid $p) did not stop within $sup_stop_timeout s; killing it" >&2
      kill -KILL "$p" 2> /dev/null || true
    fi
    st=0
    wait "$p" 2> /dev/null || st=$?
    if [ "$st" -ne 0 ]; then
      echo "$sup_prog: ${sup_names[$i]} $(sup_describe "$st") (see ${sup_logs[$i]})" >&2
      rc=1
    fi
  done
  sup_names=() sup_pids=() sup_logs=()
  sup_sweep
  return $rc
}

sup_sweep() { # as PID 1 of the launcher's own PID namespace: whatever else is left in it
  [ "$BASHPID" = 1 ] || return 0
  kill -TERM -1 2> /dev/null || return 0
  local n
  for n in $(seq 1 40); do
    kill -0 -1 2> /dev/null || return 0
    sleep 0.05
  done
  kill -KILL -1 2> /dev/null || true
}

sup_logger() { # BUILD: the lcm-logger CMake found at configure time: BUILD/tools/dfq-programs.sh,
  local conf=$1/tools/dfq-programs.sh lcm_logger="" # or installed beside this file
  [ -n "$1" ] || conf=$dfq_layout_dir/dfq-programs.sh
  # shellcheck disable=SC1090
  [ -f "$conf" ] && . "$conf"
  if [ -n "$lcm_logger" ] && [ -x "$lcm_logger" ]; then
    sup_lcm_logger=$lcm_logger
    return 0
  fi
  sup_lcm_logger=$(command -v lcm-logger) || {
    echo "$sup_prog: lcm-logger not found (tools/install-deps installs it)" >&2
    return 1
  }
  echo "$sup_prog: warning: $conf names no lcm-logger (configure the build again);" \
       "using $sup_lcm_logger from PATH" >&2
}

sup_episodes() { # CURVE: the last episode a learning curve (curve.csv) holds
  [ -f "$1" ] && awk -F, 'NR > 1 && $1 ~ /^[0-9]+$/ { e = $1 } END { print e + 0 }' "$1" || echo 0
}

sup_stop_line() { # WHY CURVE TOTAL: the line a summary ends with when the run did not end
  case "$1" in
    interrupted*) echo "INTERRUPTED at episode $(sup_episodes "$2") of $3 (${1#interrupted by })" ;;
    *) echo "STOPPED at episode $(sup_episodes "$2") of $3: $1" ;;
  esac
}

sup_run_config() { # FILE LOOP_ARRAY: the settings of a grid-world run of dfq-render, dfq-trainer
  # (the loop's options: the array named LOOP_ARRAY, as --name value and flags) and dfq-agent,
  # from the launcher's variables noise, seed, updates, episodes, mode, starts, epsilon, eval,
  # stop_at, eval_every; the daemons read their own [PROGRAM] section with --config FILE
  local -n sup_loop=$2
  local i=0 o
  {
    echo "# the settings of this run; each daemon reads its section (--config FILE)"
    printf '[dfq-render]\nnoise = %s\nseed = %s\n' "$noise" "$seed"
    printf '[dfq-trainer]\nseed = %s\nupdates = %s\n' "$seed" "$updates"
    while [ $i -lt ${#sup_loop[@]} ]; do
      o=${sup_loop[$i]#--}
      case "$o" in
        no-transfer|warm-start|always-replace|whole-models|velocity) echo "$o = yes"; i=$((i + 1)) ;;
        *) echo "$o = ${sup_loop[$((i + 1))]}"; i=$((i + 2)) ;;
      esac
    done
    printf '[dfq-agent]\nepisodes = %s\nmode = %s\nstarts = %s\nepsilon = %s\neval = %s\n' \
      "$episodes" "$mode" "${starts:-random}" "${epsilon:-0.2}" "${eval:-world}"
    printf 'noise = %s\nseed = %s\n' "$noise" "$seed"
    [ -z "${stop_at:-}" ] || echo "stop-at = $stop_at"
    [ -z "${eval_every:-}" ] || echo "eval-every = $eval_every"
  } > "$1"
}

sup_check_options() { # CMD...: whether a daemon takes these options (docs/daemons.md, "Options")
  local st=0 name=${1##*/}
  case "$name" in python*) name=${2##*/} ;; esac # (a daemon run by its interpreter: the script)
  "$@" --check-options > /dev/null || st=$?
  [ "$st" -eq 0 ] && return 0
  echo "$sup_prog: $name refuses the options of the run (above); nothing was started" >&2
  return "$st"
}
