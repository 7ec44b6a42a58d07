# dfq-layout.sh: where the launcher scripts (dfq-run, dfq-combine, dfq-soak, dfq-camera-run,
# dfq-netns) find the programs, their run folders and the version. Sourced, never run, after
# the script has set `here` to its own directory:
#   if [ -f "$here/dfq-layout.sh" ]; then . "$here/dfq-layout.sh"; else . "$here/../share/dfq/dfq-layout.sh"; fi
# Two layouts:
#   source tree  the scripts in tools/, the programs in a build directory at their paths there
#                (daemons/agent/dfq-agent ...): build/ beside tools/ unless --build DIR; run
#                folders under runs/ of the tree; the version from project() in CMakeLists.txt.
#   installed    the scripts beside the programs in PREFIX/bin, this file in PREFIX/share/dfq
#                beside `version` (written by the build); run folders under ./runs.
# Sets dfq_version, dfq_build (the default build directory: "" when installed), dfq_runs and,
# in the source tree, dfq_root; functions dfq_bin, dfq_need_bins, dfq_print_version,
# dfq_make_dir.
dfq_layout_dir=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
if [ -f "$dfq_layout_dir/version" ]; then
  dfq_build=""
  dfq_runs="$PWD/runs"
  dfq_version=$(cat "$dfq_layout_dir/version")
else
  dfq_root=$(dirname "$dfq_layout_dir")
  dfq_build="$dfq_root/build"
  dfq_runs="$dfq_root/runs"
  dfq_version=$(sed -n 's/^project(dfq VERSION \([0-9.]*\).*/\1/p' "$dfq_root/CMakeLists.txt")
fi

# dfq_bin BUILD PATH: the program at PATH of a build directory (e.g. daemons/agent/dfq-agent):
# BUILD/PATH, or with BUILD empty the installed one beside the script.
dfq_bin() {
  if [ -n "$1" ]; then echo "$1/$2"; else echo "$here/${2##*/}"; fi
}

# dfq_need_bins SCRIPT BUILD PATH...: exits 1 naming the first of the programs that is missing.
dfq_need_bins() {
  local script=$1 build=$2 p b
  shift 2
  for p in "$@"; do
    b=$(dfq_bin "$build" "$p")
    [ -x "$b" ] && continue
    if [ -n "$build" ]; then
      echo "$script: $b not found: build first (cmake --build $build) or give --build DIR" >&2
    else
      echo "$script: $b not found: the installation is incomplete (or give --build DIR)" >&2
    fi
    exit 1
  done
}

# dfq_print_version SCRIPT: "SCRIPT VERSION", as every dfq program answers --version.
dfq_print_version() {
  echo "$1 $dfq_version"
}

# dfq_make_dir SCRIPT DIR: the folder DIR made if it is missing, but not its parents (a
# mistyped --out is no new tree of folders); exits 1 naming DIR and the reason otherwise.
dfq_make_dir() {
  local why
  [ -d "$2" ] && return 0
  why=$(mkdir -- "$2" 2>&1) && return 0
  echo "$1: cannot create $2: ${why##*: }" >&2
  exit 1
}
