# dfq_test_lib.sh: the helpers of the shell tests, sourced by them: a scratch folder removed at
# exit ($tmp), fail() counting failures, expect() checking an exit status and the messages on
# stderr, and finish() ending the test with its verdict.

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0

fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}

# expect STATUS TEXT... -- CMD...: runs CMD (stdout to $tmp/out, stderr to $tmp/err), wants
# exit STATUS and every TEXT in its stderr.
expect() {
  local want=$1 texts=() rc
  shift
  while [ "$1" != -- ]; do texts+=("$1"); shift; done
  shift
  "$@" > "$tmp/out" 2> "$tmp/err"
  rc=$?
  [ "$rc" -eq "$want" ] || fail "$* exits $rc, want $want: $(head -c 300 "$tmp/err")"
  for t in "${texts[@]}"; do
    grep -qF -- "$t" "$tmp/err" || fail "$*: stderr lacks '$t': $(head -c 300 "$tmp/err")"
  done
}

finish() {
  [ "$failures" -eq 0 ] || { echo "$failures failures"; exit 1; }
  echo "PASS"
}
