#!/usr/bin/env bash
# test_plot_cli.sh: dfq-plot end to end. --help; bad arguments give exit status 2 and exactly
# one line on stderr; unreadable or malformed input gives exit status 1; every command writes
# a PNG file with the PNG signature and the expected size and an SVG beside it of the same size
# that xmllint parses; the README's command (no --out) works as written.
# Usage: test_plot_cli.sh PATH/TO/dfq-plot
set -u
PLOT=$(cd "$(dirname "$1")" && pwd)/$(basename "$1")
. "$(dirname "$0")/shell_check.sh"

# expect STATUS ARGS...: runs dfq-plot, checks the exit status and a one-line message.
expect() {
    local want=$1
    shift
    "$PLOT" "$@" >"$tmp/out" 2>"$tmp/err"
    local rc=$?
    if [ "$rc" -ne "$want" ]; then
        fail "exit status $rc, want $want: dfq-plot $* ($(head -c 200 "$tmp/err"))"
    elif [ "$want" -ne 0 ] && [ "$(wc -l <"$tmp/err")" -ne 1 ]; then
        fail "want one line on stderr: dfq-plot $*: $(cat "$tmp/err")"
    fi
}

# png_size FILE: prints "WIDTH HEIGHT" from the IHDR chunk, or nothing if not a PNG.
png_size() {
    local sig
    sig=$(head -c 8 "$1" | od -An -tx1 | tr -d ' \n')
    [ "$sig" = "89504e470d0a1a0a" ] || return 0
    local hex
    hex=$(head -c 24 "$1" | tail -c 8 | od -An -tx1 | tr -d ' \n')
    echo "$((16#${hex:0:8})) $((16#${hex:8:8}))"
}

# figure FILE.png W H: FILE.png has the size W x H (any size when W is empty) and FILE.svg
# beside it is well-formed XML with an <svg> of the same size.
figure() {
    local png=$1 svg=${1%.png}.svg size
    size=$(png_size "$png")
    if [ -z "$size" ]; then
        fail "$png is no PNG"
        return
    fi
    [ -z "${2:-}" ] || [ "$size" = "$2 $3" ] || fail "$png: $size, want $2 $3"
    if ! xmllint --noout "$svg" 2>"$tmp/xml"; then
        fail "$svg is no XML: $(head -c 200 "$tmp/xml")"
        return
    fi
    local w h
    w=$(xmllint --xpath 'string(/*[local-name()="svg"]/@width)' "$svg")
    h=$(xmllint --xpath 'string(/*[local-name()="svg"]/@height)' "$svg")
    [ "${w%px} ${h%px}" = "$size" ] || fail "$svg: ${w}x$h, the PNG is $size"
}

# ---- help and bad arguments ----
expect 0 --help
grep -q "usage: dfq-plot COMMAND" "$tmp/out" || fail "--help does not print the usage"
expect 0 curve --help
expect 2
expect 2 frobnicate --out "$tmp/x.png" a.csv
expect 2 curve --out "$tmp/x.png"
expect 2 curve
expect 2 curve --out "$tmp/x.png" --ref minus-five a.csv
expect 2 curve --out "$tmp/x.png" --colour red a.csv
expect 2 curve --out "$tmp/x.png" --size 10x10 a.csv
expect 2 curve --out
expect 2 scatter --out "$tmp/x.png" --tiles 6 a.csv
expect 2 heatmap --out "$tmp/x.png" --cmap rainbow a.csv
expect 2 heatmap --out "$tmp/x.png" --extent 1,0,0,1 a.csv
expect 2 heatmap --out "$tmp/x.png" a.csv b.csv
expect 2 images --out "$tmp/x.png" a.csv
# a reversed or empty range is refused as --extent's is, not ignored
expect 2 curve --out "$tmp/x.png" --yrange -5,-30 a.csv
expect 2 curve --out "$tmp/x.png" --xrange 5,1 a.csv
expect 2 curve --out "$tmp/x.png" --yrange 3,3 a.csv
expect 2 heatmap --out "$tmp/x.png" --vrange 5,1 a.csv
# a missing value takes no option for it; --help and --version only where an option stands
expect 2 curve --title --version a.csv
expect 2 curve --title --help a.csv
expect 2 curve --out --ref a.csv
"$PLOT" curve --out "$tmp/x.png" -- --version >"$tmp/out" 2>"$tmp/err"
grep -q "dfq-plot [0-9]" "$tmp/out" && fail "'-- --version' printed the version"
"$PLOT" --version >"$tmp/out" 2>"$tmp/err" && grep -q "^dfq-plot [0-9]" "$tmp/out" || fail "--version: $(cat "$tmp/out" "$tmp/err")"
"$PLOT" curve --ref -5 --version >"$tmp/out" 2>"$tmp/err" && grep -q "^dfq-plot [0-9]" "$tmp/out" ||
    fail "curve --ref -5 --version: $(cat "$tmp/out" "$tmp/err")"
[ -e "$tmp/x.png" ] && fail "a failed call left $tmp/x.png"
[ -e "$tmp/x.svg" ] && fail "a failed call left $tmp/x.svg"

# ---- inputs ----
for r in 1 2 3; do
    {
        echo "episode,avg_reward"
        for e in $(seq 0 50); do echo "$e,-$((17 - e / 4 - r % 2)).$r"; done
    } >"$tmp/run$r.csv"
done
printf 'z1,z2,class\n0.1,0.2,0\n0.5,0.5,14\n0.9,0.8,35\n0.3,0.3,-1\n' >"$tmp/features.csv"
printf '1,2,3\n4,nan,6\n7,8,\n' >"$tmp/grid.csv"
printf 'epoch,train,test\n0,17,18\n100,9,10\n200,7.3,8\n' >"$tmp/recon.csv"
awk 'BEGIN { for (k = 0; k < 4; k++) { s = ""; for (i = 0; i < 900; i++) s = s (i ? "," : "") ((i + k) % 7) / 6; print s } }' >"$tmp/images.csv"

expect 1 curve --out "$tmp/x.png" "$tmp/missing.csv"
expect 1 curve --out "$tmp/x.png" --y reward "$tmp/run1.csv"
printf 'episode,avg_reward\n1,-3\n2,oops\n' >"$tmp/bad.csv"
expect 1 curve --out "$tmp/x.png" "$tmp/bad.csv"
grep -q "bad.csv:3" "$tmp/err" || fail "the message does not name the bad line: $(cat "$tmp/err")"
expect 1 scatter --out "$tmp/x.png" --tiles 2x2 "$tmp/features.csv"
expect 1 curve --out "$tmp/no/such/dir/x.png" "$tmp/run1.csv"
grep -qF "cannot write $tmp/no/such/dir/x.png: No such file or directory" "$tmp/err" ||
    fail "no reason for the output: $(cat "$tmp/err")"
mkdir "$tmp/folder"
expect 1 curve --out "$tmp/x.png" "$tmp/folder"
grep -qF "cannot read $tmp/folder: Is a directory" "$tmp/err" || fail "no reason for the input: $(cat "$tmp/err")"
[ -e "$tmp/x.png" ] && fail "a failed call left $tmp/x.png"
[ -e "$tmp/x.svg" ] && fail "a failed call left $tmp/x.svg"

# ---- pictures ----
expect 0 curve --out "$tmp/curve.png" --title "3 runs" --ref -5.1 "$tmp"/run*.csv
figure "$tmp/curve.png" 800 520
expect 0 curve --out "$tmp/curve2.png" --size 640x400 --x episode --y avg_reward "$tmp/run1.csv"
figure "$tmp/curve2.png" 640 400
expect 0 lines --out "$tmp/lines.png" --markers "$tmp/recon.csv"
figure "$tmp/lines.png"
expect 0 scatter --out "$tmp/scatter.png" "$tmp/features.csv"
figure "$tmp/scatter.png"
expect 0 heatmap --out "$tmp/heat.png" --cmap grey --label V --top-first "$tmp/grid.csv"
figure "$tmp/heat.png"
expect 0 images --out "$tmp/images.png" --image-width 30 --cols 2 --scale 2 --spacing 3 "$tmp/images.csv"
# 2 x 2 images of 60 x 60 pixels with 3 pixels around each
figure "$tmp/images.png" 129 129

# ---- the README's command, as written: run folders' curve.csv, no --out (curve.png and
# curve.svg in the current directory) ----
for r in 1 2 3; do
    mkdir -p "$tmp/readme/RUN$r"
    sed '1s/.*/episode,eval_reward/' "$tmp/run$r.csv" >"$tmp/readme/RUN$r/curve.csv"
done
(cd "$tmp/readme" && "$PLOT" curve --ref -5.1 --x episode --y eval_reward RUN*/curve.csv) \
    >"$tmp/out" 2>"$tmp/err" || fail "the README's dfq-plot curve command: $(cat "$tmp/err")"
figure "$tmp/readme/curve.png" 800 520
cmp -s "$tmp/readme/curve.png" "$tmp/curve.png" && fail "the README's curve is the titled one?"

finish "all dfq-plot checks"
