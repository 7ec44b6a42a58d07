#!/usr/bin/env bash
# test_deb.sh: the Debian package (issue 21). Builds dfq_VERSION_ARCH.deb with CPack from the
# build tree, checks its declared dependencies, installs it with apt-get (root only), runs
# the main job from the INSTALLED programs, outside any source tree:
# `/usr/bin/dfq-run --episodes 20 --out DIR`, checks that curve.csv holds episodes 1..20 with
# evaluations between the optimum and the timeout and that the models were written, and
# removes the package again (also when a check fails; then purged, so that dpkg keeps no
# record of it). ctest label `deb`.
# Usage: test_deb.sh CPACK BUILD_DIR VERSION
set -u
cpack=$1 build=$2 version=$3
skip() { echo "SKIP: $*"; exit 77; } # ctest's SKIP_RETURN_CODE
[ "$(id -u)" -eq 0 ] || skip "installing a package needs root"
command -v apt-get >/dev/null && command -v dpkg-shlibdeps >/dev/null || skip "no apt-get or dpkg-shlibdeps"
if dpkg-query -W -f '${Status}' dfq 2>/dev/null | grep -q 'install ok installed'; then
  skip "a package dfq is installed already; not touching it"
fi
. "$(dirname "$0")/shell_check.sh"
apt=(apt-get -o DPkg::Lock::Timeout=300 -y -q)
cleanup() {
  if dpkg-query -W -f '${Status}' dfq 2>/dev/null | grep -q 'install ok installed'; then
    "${apt[@]}" remove dfq >"$tmp/remove.log" 2>&1 || { echo "FAIL: apt-get remove dfq"; cat "$tmp/remove.log"; }
  fi
  dpkg-query -W dfq >/dev/null 2>&1 && dpkg --purge dfq >/dev/null
  rm -rf "$tmp"
}
trap cleanup EXIT

deb=$tmp/dfq_${version}_$(dpkg --print-architecture).deb
(cd "$build" && "$cpack" -G DEB -B "$tmp" >"$tmp/cpack.log" 2>&1) || { cat "$tmp/cpack.log"; die "cpack -G DEB"; }
[ -f "$deb" ] || die "cpack wrote no $(basename "$deb"): $(ls "$tmp")"
depends=$(dpkg-deb -f "$deb" Depends)
for d in liblcm-bin iproute2 util-linux liblcm1 libosmesa6 libpng16-16 libc6; do
  [[ ", $depends," == *", $d"[\ ,]* ]] || fail "the package does not depend on $d: $depends"
done
"${apt[@]}" install "$deb" >"$tmp/install.log" 2>&1 || { cat "$tmp/install.log"; die "apt-get install ./$(basename "$deb")"; }
[ "$(/usr/bin/dfq-run --version)" = "dfq-run $version" ] || fail "/usr/bin/dfq-run --version: $(/usr/bin/dfq-run --version)"
[ "$(/usr/bin/dfq-trainer --version)" = "dfq-trainer $version" ] || fail "/usr/bin/dfq-trainer --version"
[ "$(pkg-config --modversion dfq)" = "$version" ] ||
  fail "pkg-config does not find the installed dfq $version"

# the main job from the installed programs, from a directory without any build tree
mkdir "$tmp/cwd"
start=$(date +%s)
(cd "$tmp/cwd" && env -u DFQ_BUILD_DIR /usr/bin/dfq-run --episodes 20 --out "$tmp/cwd/run") >"$tmp/run.log" 2>&1 ||
  { tail -n 30 "$tmp/run.log"; die "/usr/bin/dfq-run --episodes 20 failed"; }
echo "dfq-run --episodes 20 from /usr/bin: $(( $(date +%s) - start )) s"
grep -q "^dfq-run: run folder $tmp/cwd/run" "$tmp/run.log" || fail "dfq-run did not use the run folder given"
curve=$tmp/cwd/run/curve.csv
[ "$(head -n 1 "$curve" | cut -d, -f1-2)" = "episode,eval_reward" ] || fail "curve.csv header: $(head -n 1 "$curve")"
awk -F, 'NR > 1 { n++; if ($1 != n || $2 > -5.1 || $2 < -20) bad++ } END { exit !(n == 20 && !bad) }' "$curve" ||
  { cat "$curve"; fail "curve.csv does not hold episodes 1..20 with evaluations in [-20, -5.1]"; }
for f in models/autoencoder-gen1.dfq models/policy-gen1.dfq models/latest.dfq transitions.lcmlog bus.lcmlog \
         learning_curve.png summary.txt; do
  [ -s "$tmp/cwd/run/$f" ] || fail "the run folder has no $f"
done
[ -z "$(ls -A "$tmp/cwd" | grep -v '^run$')" ] || fail "dfq-run wrote outside its run folder: $(ls -A "$tmp/cwd")"

"${apt[@]}" remove dfq >"$tmp/remove.log" 2>&1 || { cat "$tmp/remove.log"; fail "apt-get remove dfq"; }
[ -e /usr/bin/dfq-run ] && fail "/usr/bin/dfq-run is still there after apt-get remove dfq"
finish "$(basename "$deb") (Depends: $depends) installs, runs 20 episodes from /usr/bin, and is removed"
head -n 1 "$tmp/cwd/run/summary.txt" 2>/dev/null || true
