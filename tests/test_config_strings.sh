#!/usr/bin/env bash
# test_config_strings.sh: a path given in a --config file reaches the program intact. The
# strings of a config file live in the parser (dfq_opts); a program that freed it before
# using its options printed (and created) a garbage path. Each program here is pointed at a
# folder that cannot exist and must name that folder in its error (exit 1; timeout: a
# broken build would otherwise run an experiment or an evaluation in a garbage folder).
# Usage: test_config_strings.sh BUILD_DIR
set -u
tools=$1/tools
. "$(dirname "$0")/shell_check.sh"
missing=/nonexistent/config-strings-probe
printf 'run = %s  # the run folder\n' "$missing" > "$tmp/run.conf"
printf 'out = %s\n' "$missing" > "$tmp/out.conf"
cd "$tmp" || die "cannot enter $tmp"
for p in dfq-run-report dfq-camera-report; do
  [ -x "$tools/$p" ] && expect 1 "$missing/curve.csv" -- "$tools/$p" --config "$tmp/run.conf"
done
[ -x "$tools/dfq-experiment" ] && expect 1 "cannot create $missing" -- timeout 60 "$tools/dfq-experiment" --config "$tmp/out.conf" --episodes 1
[ -x "$tools/dfq-evaluate" ] && expect 1 "cannot create $missing" -- timeout 60 "$tools/dfq-evaluate" --config "$tmp/out.conf"
[ -z "$(ls -A "$tmp" | grep -v '\.conf$\|^out$\|^err$')" ] || fail "a folder was made: $(ls "$tmp")"
finish
