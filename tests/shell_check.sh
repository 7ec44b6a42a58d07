# shell_check.sh: the assertions shared by the shell tests, sourced by them: a scratch
# directory $tmp removed at exit, `fail MSG` (counted; the test goes on), `die MSG` (ends the
# test with status 1), `expect STATUS TEXT... -- CMD...` (an exit status and messages on
# stderr) and `finish [MSG]` (status 1 if anything failed, else "PASS" or "PASS: MSG").
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
failures=0
fail() {
  echo "FAIL: $*"
  failures=$((failures + 1))
}
die() {
  echo "FAIL: $*"
  exit 1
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
  if [ "$failures" -ne 0 ]; then
    echo "$failures failure(s)"
    exit 1
  fi
  echo "PASS${*:+: $*}"
}
