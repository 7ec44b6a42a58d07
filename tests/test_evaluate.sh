#!/usr/bin/env bash
# test_evaluate.sh: dfq-evaluate end to end. `short`: small sizes (a small autoencoder, few
# epochs) in the default suite; `full`: the whole report with its default settings (ctest
# label `slow`), which must also reach the paper's numbers and finish within 20 minutes.
# Both check that every file of the report is written, that every number in its CSV files
# is in range, and --help and bad arguments.
# Usage: test_evaluate.sh PATH/TO/dfq-evaluate short|full [REPORT_DIR]
set -u
EVAL=$1
MODE=$2
# shellcheck source=shell_check.sh
. "$(dirname "$0")/shell_check.sh"
OUT=${3:-$tmp/report}
rm -rf "$OUT" # dfq-evaluate refuses a folder that holds an earlier report

# ---- usage ----
"$EVAL" --help >"$tmp/help" 2>&1 || fail "--help exits non-zero"
grep -q "usage: dfq-evaluate" "$tmp/help" || fail "--help prints no usage"
for bad in "--train 3" "--snapshots 5,2" "--rows ten" "--adapt-noise-copies 65" "--adapt-starts 0" "--row-adapt-copies 65" "--row-candidates 0" "--value-adapt-epochs -1" "--frobnicate 1" "--train"; do
    # shellcheck disable=SC2086
    "$EVAL" $bad --out "$tmp/bad" >/dev/null 2>"$tmp/err"
    rc=$?
    [ "$rc" -eq 2 ] || fail "dfq-evaluate $bad: exit status $rc, want 2"
    [ "$(wc -l <"$tmp/err")" -eq 1 ] || fail "dfq-evaluate $bad: want one line on stderr"
done
# A failure (here the model file) exits 1 with one line naming the file and the reason; the
# model is read before the report folder is made, so no folder is left behind. A bad
# --topology is a usage error, found as early.
"$EVAL" --out "$tmp/failed" --model "$tmp/no-such-model.dfq" >/dev/null 2>"$tmp/err"
rc=$?
[ "$rc" -eq 1 ] || fail "a missing --model file: exit status $rc, want 1"
grep -q "no-such-model.dfq: No such file or directory" "$tmp/err" ||
    fail "a missing --model file: the message does not name the file and reason: $(cat "$tmp/err")"
[ ! -e "$tmp/failed" ] || fail "a missing --model file left a report folder: $(ls -A "$tmp/failed")"
echo garbage >"$tmp/garbage.dfq"
expect 1 "$tmp/garbage.dfq: not a DFQ model file" -- "$EVAL" --out "$tmp/failed" --model "$tmp/garbage.dfq"
[ ! -e "$tmp/failed" ] || fail "a damaged --model file left a report folder"
expect 2 "bad --topology 'bogus': invalid argument" -- "$EVAL" --out "$tmp/failed" --topology bogus
[ ! -e "$tmp/failed" ] || fail "a bad --topology left a report folder"

# ---- the report ----
start=$(date +%s)
if [ "$MODE" = short ]; then
    "$EVAL" --out "$OUT" --train 465 --test 310 --topology "30x30,r9:15x15,r9:8x8,20,2" \
        --pretrain-epochs 20 --pretrain-epochs-local 20 --finetune-epochs 40 --snapshots 0,20,40 --eval-every 5 \
        --task-epochs 300 --head-epochs 100 --adapt-epochs 60 --value-adapt-epochs 60 \
        --adapt-noise-copies 3 --rows 155 \
        --robust-samples 3 --cloud-samples 20 --noise-free-epochs 10 --threads 2 >"$tmp/log" 2>&1
else
    nice -n 19 "$EVAL" --out "$OUT" >"$tmp/log" 2>&1
fi
rc=$?
elapsed=$(($(date +%s) - start))
tail -n 3 "$tmp/log"
[ "$rc" -eq 0 ] || { fail "dfq-evaluate exit status $rc"; cat "$tmp/log"; }
grep -q "^report written to $OUT/summary.md" "$tmp/log" || fail "the report's path is not printed"

# Every file, non-empty; PNGs with the PNG signature and each with its SVG beside it.
for f in summary.md finetune.csv reconstruction.csv table1.csv pca.csv tasks.csv criteria.csv \
    codes_test.csv adapt.csv adapted_test.csv autoencoder.dfq fig_finetune.png fig_adapt.png fig6ab_reconstructions.png fig6c_noisy_encoder.png \
    fig6c_noise_free_encoder.png fig7_pca.png fig8_class_before.png fig8_class_after.png \
    fig9_topology_before.png fig9_topology_after.png fig10_value_before.png \
    fig10_value_after.png fig5_epoch_0000.png; do
    [ -s "$OUT/$f" ] || { fail "$f missing or empty"; continue; }
    case $f in
    *.png) [ "$(head -c 8 "$OUT/$f" | od -An -tx1 | tr -d ' \n')" = 89504e470d0a1a0a ] ||
        fail "$f is not a PNG"
        xmllint --noout "$OUT/${f%.png}.svg" || fail "${f%.png}.svg missing or not XML" ;;
    esac
done
[ "$(ls "$OUT"/fig5_epoch_*.png 2>/dev/null | wc -l)" -ge 2 ] || fail "fewer than 2 Fig. 5 snapshots"
# Every picture and CSV named in the summary exists.
for f in $(grep -o '([a-z0-9_]*\.png)' "$OUT/summary.md" | tr -d '()'); do
    [ -s "$OUT/$f" ] || fail "summary.md shows $f, which is not there"
done

# in_range FILE COLUMN LO HI: every data row's COLUMN (1-based) is a number in [LO, HI].
in_range() {
    awk -F, -v c="$2" -v lo="$3" -v hi="$4" -v f="$1" '
        NR > 1 && $c != "" {
            if ($c !~ /^-?[0-9.]+(e-?[0-9]+)?$/ || $c + 0 < lo || $c + 0 > hi) {
                printf "FAIL: %s row %d column %d = %s not in [%s, %s]\n", f, NR, c, $c, lo, hi
                bad = 1
            }
            rows++
        }
        END { if (!rows) { printf "FAIL: %s has no data rows in column %d\n", f, c; bad = 1 }
              exit bad }' "$OUT/$1" || failures=$((failures + 1))
}
in_range reconstruction.csv 3 0.5 60
in_range table1.csv 4 0 1
in_range table1.csv 5 0 1
in_range pca.csv 2 0 1
in_range pca.csv 3 0 1
in_range tasks.csv 4 0 1
in_range tasks.csv 5 0 1
in_range criteria.csv 2 0 1000
in_range criteria.csv 3 0 1
in_range criteria.csv 6 0 1
in_range criteria.csv 7 0 1
in_range criteria.csv 8 -1 1
in_range codes_test.csv 5 0 1
in_range codes_test.csv 6 0 1
in_range adapt.csv 6 0 1
in_range adapted_test.csv 9 0 35
in_range adapted_test.csv 13 0 10
n_test=$([ "$MODE" = short ] && echo 310 || echo 3100)
n_train=$([ "$MODE" = short ] && echo 465 || echo 3100)
for f in codes_test.csv adapted_test.csv; do
    [ "$(tail -n +2 "$OUT/$f" | wc -l)" -eq "$n_test" ] || fail "$f does not hold one row per test image"
done
# Early stopping: each adapted net keeps the weights of its best check, the first start and
# epoch with the highest rate on the check images in adapt.csv (main encoder), and afterwards
# scores that rate on the check images again (summary.md).
for t in "6x6 tiles" "optimal value"; do
    best=$(awk -F, -v n="$n_train" -v t="$t" '$1 == t && $2 == n && $6 > r { r = $6; s = $3; e = $4 }
           END { printf "start %d of [0-9]*, epoch %d, %.2f %%", s, e, 100 * r }' "$OUT/adapt.csv")
    grep -qE "kept( here)?: $best on the check images" "$OUT/summary.md" ||
        fail "$t: summary.md does not keep the best check in adapt.csv ($best)"
done
# The adapted classifier's rate in tasks.csv is its share of correct rows in adapted_test.csv.
# So is the value net's (class: the optimal number of steps).
for t in "6x6 tiles:3:9" "optimal value:4:13"; do
    IFS=: read -r name label nearest <<<"$t"
    share=$(awk -F, -v l="$label" -v c="$nearest" 'NR > 1 { n++; ok += ($l == $c) }
            END { printf "%.4f", ok / n }' "$OUT/adapted_test.csv")
    [ "$share" = "$(awk -F, -v t="$name" '$1 == t && $2 == "DL adapted" { print $5 }' "$OUT/tasks.csv")" ] ||
        fail "$name: adapted_test.csv's correct share $share differs from tasks.csv's adapted rate"
done
# Cumulative explained variance increases and the summary has the main table.
awk -F, 'NR > 2 && $3 + 1e-9 < prev { exit 1 } NR > 1 { prev = $3 }' "$OUT/pca.csv" ||
    fail "pca.csv: cumulative variance decreases"
grep -q "^## Main table" "$OUT/summary.md" || fail "summary.md has no main table"
grep -q "^## Closing note" "$OUT/summary.md" || fail "summary.md has no closing note"
# The test error must have fallen during fine-tuning (the curve is real).
awk -F, 'NR > 1 && $5 != "nan" && $5 != "" { if (!first) first = $5; last = $5 }
         END { exit !(last < first) }' "$OUT/finetune.csv" ||
    fail "finetune.csv: the test error did not fall during fine-tuning"

if [ "$MODE" = short ]; then
    # A check with every image right ends adapting (no later epoch could be kept) and the
    # further starts (none could beat it). Noise-free images that the 2-3-2 net fits within
    # 800 epochs with the portable kernels (the same arithmetic on every x86-64 processor; the
    # vector kernels round otherwise): the run must stop at the first perfect check of start 1
    # and run no start 2. Should another build never reach a perfect check, the test checks
    # the other side instead: no stop, start 2 run.
    DFQ_ISA=portable "$EVAL" --out "$tmp/perfect" --train 465 --test 310 --noise 0 \
        --topology "30x30,r9:15x15,r9:8x8,20,2" --pretrain-epochs 20 --pretrain-epochs-local 20 \
        --finetune-epochs 40 --snapshots 0,40 --eval-every 5 --task-epochs 50 --head-epochs 100 \
        --adapt-epochs 800 --adapt-delta-max 0.05 --adapt-noise-copies 0 --value-adapt-epochs 5 \
        --rows '' --robust-samples 3 --cloud-samples 20 --noise-free-epochs 5 --threads 2 \
        >"$tmp/perfect.log" 2>&1 || fail "the noise-free run failed: $(tail -n 2 "$tmp/perfect.log")"
    csv=$tmp/perfect/adapt.csv
    first=$(awk -F, '$1 == "6x6 tiles" && $3 == 1 && $6 == 1 && $4 < 800 { print $4; exit }' "$csv")
    last1=$(awk -F, '$1 == "6x6 tiles" && $3 == 1 { e = $4 } END { print e }' "$csv")
    starts=$(awk -F, '$1 == "6x6 tiles" { s[$3] = 1 } END { print length(s) }' "$csv")
    if [ -n "$first" ]; then
        [ "$last1" = "$first" ] || fail "start 1 adapted on to epoch $last1 after a perfect check at $first"
        [ "$starts" = 1 ] || fail "start 2 was run after a perfect start 1"
        grep -q "every check image right at adapting epoch $first of 800: stopped" "$tmp/perfect.log" ||
            fail "the stop at epoch $first is not printed"
        grep -q "6x6 tiles: start 2 not run" "$tmp/perfect.log" || fail "the skipped start 2 is not printed"
        grep -q "start 1 of 2, epoch $first, 100.00 % on the check images: right on every one, so adapting stopped there and the other starts were not run" \
            "$tmp/perfect/summary.md" || fail "summary.md does not say why adapting and the starts ended"
        echo "perfect check at adapting epoch $first of 800: adapting and the starts ended there"
    else
        echo "note: no perfect check within 800 epochs on this build; checking that nothing stopped"
        [ "$last1" = 800 ] && [ "$starts" = 2 ] || fail "adapting stopped without a perfect check (start 1 to $last1, $starts starts)"
        ! grep -q "stopped, as no later epoch" "$tmp/perfect.log" || fail "a stop is printed without a perfect check"
    fi
fi

if [ "$MODE" = full ]; then
    # The paper's numbers (issue 7's "what it must show"): each one the report reaches must be
    # marked reached in summary.md, each one it misses marked **short** (the report never
    # claims more than it measured). The time limit: 20 minutes.
    # paper_check LABEL VALUE OP BOUND SUMMARY-ROW-PATTERN
    paper_check() {
        local ok
        ok=$(awk -v v="$2" -v b="$4" -v op="$3" 'BEGIN { print (op == "<=" ? v <= b : v >= b) }')
        local row
        row=$(grep -F "$5" "$OUT/summary.md" | head -n 1)
        [ -n "$row" ] || { fail "summary.md has no row '$5'"; return; }
        if [ "$ok" = 1 ]; then
            echo "paper reached: $1 = $2 ($3 $4)"
            case $row in *"**short**"*) fail "$1 reached but marked short" ;; esac
        else
            echo "short of the paper: $1 = $2 (paper $3 $4)"
            case $row in *"**short**"*) ;; *) fail "$1 = $2 misses $4 but is not marked short" ;; esac
        fi
    }
    re=$(awk -F, '$1 == "fine-tuning" && $2 == "noisy image" { print $3 }' "$OUT/reconstruction.csv")
    paper_check "reconstruction error" "$re" "<=" 7.3 "error per test image after fine-tuning"
    rate() { awk -F, -v t="$1" -v f="$2" '$1 == t && $2 == f { print $5 }' "$OUT/tasks.csv"; }
    paper_check "classification, fixed" "$(rate "6x6 tiles" "DL fixed")" ">=" 0.8010 "2-25-25-2 on fixed"
    paper_check "classification, adapted" "$(rate "6x6 tiles" "DL adapted")" ">=" 0.9946 "adapted, task net 2-3-2"
    paper_check "value, fixed" "$(rate "optimal value" "DL fixed")" ">=" 0.7865 "fixed encoder, task net 2-17-17-1"
    paper_check "value, adapted" "$(rate "optimal value" "DL adapted")" ">=" 0.9945 "adapted, task net 2-12-1"
    dl=$(rate "6x6 tiles" "DL fixed")
    for k in 2 4; do
        p=$(rate "6x6 tiles" "PCA $k")
        if awk -v p="$p" -v d="$dl" 'BEGIN { exit !(p < d) }'; then
            echo "as in the paper: PCA $k ($p) worse than DL ($dl)"
        else
            echo "unlike the paper: PCA $k ($p) not worse than DL ($dl)"
            grep -F "first $k principal components" "$OUT/summary.md" | grep -q "not worse" ||
                fail "PCA $k not worse than DL but not marked so"
        fi
    done
    [ "$elapsed" -le 1200 ] || fail "the report took $elapsed s (limit 1200 s; load $(cut -d' ' -f1-3 /proc/loadavg))"
    echo "full report: $elapsed s"
fi

if [ "$failures" -ne 0 ]; then
    echo "$failures failed"
    exit 1
fi
echo "test_evaluate $MODE: all checks passed ($elapsed s)"
