#!/usr/bin/env bash
# test_combine.sh: tools/dfq-combine's table against runs whose figures are known by
# construction: a run that loses a good policy for 30 episodes right after a change of feature
# space (one loss, after a change), one that falls the same way inside a generation (one loss,
# not after a change), one that only falls from a level below the target - 1 (no loss), and one
# flat at -5.0 (no change, no loss); the first episode at the target, the final evaluation,
# the mean of the last 100 and the worst figures.
set -euo pipefail
build=$1
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; cat "$tmp/out" >&2 2> /dev/null || true; exit 1; }

# run NAME LEVEL_BEFORE LEVEL_IN_THE_DIP CHANGE_AT [EVERY]: 300 episodes, the dip at episodes
# 151-180; the generation goes from 1 to 2 after episode CHANGE_AT (0: never); with EVERY the
# 300 rows are the evaluations after every EVERY-th episode (--eval-every), numbered so
run() {
  mkdir -p "$tmp/$1"
  awk -v a="$2" -v d="$3" -v c="$4" -v every="${5:-1}" 'BEGIN {
      print "episode,eval_reward,successes,optimal,generation,observations,transitions,fqi_iterations,seconds"
      for (e = 1; e <= 300; e++) {
        y = (e > 150 && e <= 180) ? d : a; g = (c > 0 && e > c) ? 2 : 1
        printf "%d,%.4f,30,0,%d,%d,%d,10,%d\n", e * every, y, g, 10 * e, 10 * e, e } }' > "$tmp/$1/curve.csv"
}
run after -5.2 -7.0 148
run inside -5.2 -7.0 0
run low -8.0 -10.0 148
run flat -5.0 -5.0 0
run every5 -5.2 -7.0 148 5
bash "$root/tools/dfq-combine" --build "$build" --out "$tmp/c" "$tmp/after" "$tmp/inside" "$tmp/low" "$tmp/flat" \
  "$tmp/every5" \
  > "$tmp/out" 2>&1 || fail "dfq-combine failed"
# row RUN [OUT]: RUN's row of OUT/summary.txt (OUT: c) without its name
row() { awk -v r="$tmp/$1" '$1 == r { $1 = ""; print substr($0, 2) }' "$tmp/${2:-c}/summary.txt"; }
# first, best, final, last100, episodes, changes, losses, after a change
[ "$(row after)" = "1 -5.20 -5.20 -5.20 300 1 1 1" ] || fail "after: $(row after)"
[ "$(row inside)" = "1 -5.20 -5.20 -5.20 300 0 1 0" ] || fail "inside: $(row inside)"
[ "$(row low)" = "never -8.00 -8.00 -8.00 300 1 0 0" ] || fail "low: $(row low)"
[ "$(row flat)" = "1 -5.00 -5.00 -5.00 300 0 0 0" ] || fail "flat: $(row flat)"
# a curve of every 5th episode: its 1 500 episodes, the same loss after a change (windows of
# evaluations), the first at the target its first row's episode
[ "$(row every5)" = "5 -5.20 -5.20 -5.20 1500 1 1 1" ] || fail "every5: $(row every5)"
grep -q "worst final evaluation -8.00, worst mean of the last evaluations -8.00" "$tmp/c/summary.txt" ||
  fail "worst figures: $(tail -n 1 "$tmp/c/summary.txt")"
# the last 150 of a run hold the dip: 30 at -7.0 and 120 at -5.2, a mean of -5.56
bash "$root/tools/dfq-combine" --build "$build" --out "$tmp/c2" --last 150 "$tmp/after" > "$tmp/out" 2>&1 ||
  fail "dfq-combine --last 150 failed"
awk -v r="$tmp/after" '$1 == r && $5 == "-5.56" { ok = 1 } END { exit !ok }' "$tmp/c2/summary.txt" ||
  fail "--last 150: $(cat "$tmp/c2/summary.txt")"
# a run killed while writing its row 302: that unterminated row is left out, with a note, and
# its 301 complete rows count (row 301's -9 the final)
mkdir -p "$tmp/killed"
{ cat "$tmp/flat/curve.csv"; printf '301,-9.0000,0,0,1,3010,3010,10,301\n302,-9.0,0,0'; } > "$tmp/killed/curve.csv"
bash "$root/tools/dfq-combine" --build "$build" --out "$tmp/c3" --last 1 "$tmp/flat" "$tmp/killed" > "$tmp/out" 2>&1 ||
  fail "dfq-combine of a killed run failed"
grep -qF "$tmp/killed/curve.csv: its last row has no newline (a run killed while writing it): left out" "$tmp/out" ||
  fail "no note of the left-out row"
[ "$(row killed c3)" = "1 -5.00 -9.00 -9.00 301 0 0 0" ] || fail "killed: $(row killed c3)"
grep -q "^301,-9.0000,0.0000,1$" "$tmp/c3/combined.csv" || fail "combined row 301: $(tail -n 1 "$tmp/c3/combined.csv")"
! grep -q "^302," "$tmp/c3/combined.csv" || fail "the unterminated row 302 was combined"

# refused: STATUS TEXT ARGS...: dfq-combine ARGS exits STATUS saying TEXT, and makes no $tmp/no
refused() {
  local want=$1 text=$2 st=0
  shift 2
  bash "$root/tools/dfq-combine" --build "$build" "$@" > "$tmp/out" 2>&1 || st=$?
  [ "$st" = "$want" ] || fail "dfq-combine $*: exit $st, not $want"
  grep -qF -- "$text" "$tmp/out" || fail "dfq-combine $*: no '$text'"
  [ ! -e "$tmp/no" ] || fail "dfq-combine $*: made $tmp/no ($(ls -A "$tmp/no"))"
}
refused 2 "dfq-combine: --target wants a number, not 'abc'" --out "$tmp/no" --target abc "$tmp/flat"
refused 1 "dfq-combine: cannot create $tmp/none/x: No such file or directory" --out "$tmp/none/x" "$tmp/flat"
[ ! -e "$tmp/none" ] || fail "--out under a missing parent made $tmp/none"
mkdir -p "$tmp/folder/curve.csv" "$tmp/empty" "$tmp/header" "$tmp/garbage" "$tmp/badrow" "$tmp/badcell" \
  "$tmp/short" "$tmp/word" "$tmp/onlycut"
: > "$tmp/empty/curve.csv"
head -n 1 "$tmp/flat/curve.csv" > "$tmp/header/curve.csv"
printf 'garbage\n1,2,3\n' > "$tmp/garbage/curve.csv"
{ head -n 3 "$tmp/flat/curve.csv"; echo "3,-5.0,30,0,x,30,30,10,3"; } > "$tmp/badrow/curve.csv"
{ head -n 3 "$tmp/flat/curve.csv"; echo "3,-5.0,x,0,1,30,30,10,3"; } > "$tmp/badcell/curve.csv"
{ head -n 3 "$tmp/flat/curve.csv"; echo "3,-5.0,30,0,1,30"; } > "$tmp/short/curve.csv"
printf 'garbage' > "$tmp/word/curve.csv"
{ head -n 1 "$tmp/flat/curve.csv"; printf '1,-5.0,30'; } > "$tmp/onlycut/curve.csv"
refused 1 "dfq-combine: $tmp/missing/curve.csv: No such file or directory" --out "$tmp/no" "$tmp/flat" "$tmp/missing"
refused 1 "dfq-combine: $tmp/folder/curve.csv: Is a directory" --out "$tmp/no" "$tmp/folder"
refused 1 "dfq-combine: $tmp/empty/curve.csv is empty" --out "$tmp/no" "$tmp/empty"
refused 1 "dfq-combine: $tmp/header/curve.csv holds no episodes" --out "$tmp/no" "$tmp/header"
refused 1 "dfq-combine: $tmp/garbage/curve.csv, line 1: not the header of a learning curve" --out "$tmp/no" "$tmp/garbage"
refused 1 "dfq-combine: $tmp/badrow/curve.csv, line 4: no episode, eval_reward or generation: 3,-5.0,30,0,x" \
  --out "$tmp/no" "$tmp/flat" "$tmp/badrow"
# what dfq-plot would refuse is refused first, naming the run's own file
refused 1 "dfq-combine: $tmp/badcell/curve.csv, line 4, column 3: not a number: x" --out "$tmp/no" "$tmp/badcell"
refused 1 "dfq-combine: $tmp/short/curve.csv, line 4: 6 columns where the header has 9" --out "$tmp/no" "$tmp/short"
refused 1 "dfq-combine: $tmp/word/curve.csv, line 1: not the header of a learning curve" --out "$tmp/no" "$tmp/word"
refused 1 "dfq-combine: $tmp/onlycut/curve.csv holds no episodes, only a row without its newline" \
  --out "$tmp/no" "$tmp/onlycut"
TMPDIR=$tmp/notmp refused 1 "dfq-combine: cannot make a temporary folder in $tmp/notmp" --out "$tmp/no" "$tmp/flat"
echo "PASS: dfq-combine's first, final, last-N, changes and losses on four constructed runs and a killed one; bad inputs refused"
