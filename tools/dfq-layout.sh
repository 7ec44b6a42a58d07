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
# in the source tree, dfq_root; functions dfq_bin, dfq_need_bins, dfq_print_version, and for
# a launcher's --out: dfq_refuse_run, dfq_make_out; dfq_usage prints a script's help;
# dfq_inside_own_netns for a launcher started again in its namespace.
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

# dfq_usage: the calling script's help, its header comment (from line 2 to the first line that
# is not a comment) without the "# ".
dfq_usage() {
  sed -n '2,/^[^#]/{/^#/p}' "$0" | sed 's/^# \{0,1\}//'
}

# dfq_refuse_run SCRIPT DIR FILE...: exits 2 if DIR holds one of FILE... (a run's files or
# folders): "SCRIPT: DIR holds a run already (DIR/FILE); choose another --out".
dfq_refuse_run() {
  local script=$1 dir=$2 f
  shift 2
  for f in "$@"; do
    [ -e "$dir/$f" ] || continue
    echo "$script: $dir holds a run already ($dir/$f); choose another --out" >&2
    exit 2
  done
}

# dfq_make_out SCRIPT DIR: DIR made (its parent must exist: no mkdir -p; only the runs folder,
# $dfq_runs, is made when DIR is right in it) unless it is a folder already; else exits 1 with
# "SCRIPT: cannot create DIR: REASON" (the OS's reason).
dfq_make_out() {
  local err parent
  [ -d "$2" ] && return 0
  if [ -e "$2" ]; then # a file where the folder belongs, as dfq_rundir_create says it
    echo "$1: cannot create $2: Not a directory" >&2
    exit 1
  fi
  parent=$(dirname -- "$2")
  if [ ! -e "$parent" ] && [ "$(cd "$(dirname -- "$parent")" 2> /dev/null && pwd)/$(basename -- "$parent")" = "$dfq_runs" ]; then
    mkdir -- "$parent" 2> /dev/null || true
  fi
  err=$(mkdir -- "$2" 2>&1) && return 0
  echo "$1: cannot create $2: ${err##*: }" >&2
  exit 1
}

# dfq_inside_own_netns: true in a network namespace that tools/dfq-netns made (it exports
# DFQ_NETNS_INSIDE, the namespace's identity, to its command), false anywhere else. A
# launcher believes what its environment says it did before it started itself again in its
# namespace (DFQ_RUN_IN_NETNS, DFQ_CAMERA_RUN_INNER, DFQ_OPTIONS_CHECKED) only where this holds:
# set by hand on the machine's own network, they are ignored.
dfq_inside_own_netns() {
  [ -n "${DFQ_NETNS_INSIDE:-}" ] && [ "$DFQ_NETNS_INSIDE" = "$(readlink /proc/self/ns/net)" ]
}
