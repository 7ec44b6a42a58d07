# shell_check.sh: the assertions shared by shell tests (test_plot_cli.sh, test_version.sh,
# test_install.sh, test_lib_alone.sh, test_deb.sh), sourced: a scratch directory $tmp removed
# at exit, `fail MSG` (counted; the test goes on), `die MSG` (ends the test with status 1)
# and `finish MSG` (status 1 if anything failed, else "PASS: MSG").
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
finish() {
  if [ "$failures" -ne 0 ]; then
    echo "$failures failure(s)"
    exit 1
  fi
  echo "PASS: $*"
}
