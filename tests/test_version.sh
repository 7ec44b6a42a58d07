#!/usr/bin/env bash
# test_version.sh: every program and launcher script answers --version with exactly one line
# "NAME VERSION" on stdout (NAME its file name), nothing on stderr, exit status 0, and --help
# with its usage on stdout and exit status 0, writing no file. Run by ctest on the build tree
# (programs_version) and by test_install.sh on an installed prefix.
# Usage: test_version.sh VERSION PROGRAM...
set -u
version=$1
shift
[ $# -ge 1 ] || { echo "FAIL: no programs given"; exit 1; }
. "$(dirname "$0")/shell_check.sh"
mkdir "$tmp/cwd"
for p in "$@"; do
  name=${p##*/}
  p=$(cd "$(dirname "$p")" && pwd)/$name
  (cd "$tmp/cwd" && timeout 30 "$p" --version) >"$tmp/out" 2>"$tmp/err"
  rc=$?
  [ "$rc" -eq 0 ] || fail "$name --version: exit status $rc ($(head -c 200 "$tmp/err"))"
  [ "$(cat "$tmp/out")" = "$name $version" ] || fail "$name --version printed '$(head -c 200 "$tmp/out")', want '$name $version'"
  [ "$(wc -l <"$tmp/out")" -eq 1 ] || fail "$name --version: want exactly one line"
  [ -s "$tmp/err" ] && fail "$name --version wrote to stderr: $(head -c 200 "$tmp/err")"
  (cd "$tmp/cwd" && timeout 30 "$p" --help) >"$tmp/out" 2>"$tmp/err"
  rc=$?
  [ "$rc" -eq 0 ] || fail "$name --help: exit status $rc ($(head -c 200 "$tmp/err"))"
  [ "$(wc -l <"$tmp/out")" -ge 2 ] || fail "$name --help: no usage on stdout"
  [ -z "$(ls -A "$tmp/cwd")" ] || { fail "$name --help or --version wrote files: $(ls -A "$tmp/cwd")"; rm -rf "$tmp/cwd"/* "$tmp/cwd"/.[!.]*; }
done
finish "$# programs answer --version ($version) and --help"
