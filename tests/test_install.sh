#!/usr/bin/env bash
# test_install.sh: libdfq as another project sees it (issue 21). Installs the build into a
# fresh prefix (cmake --install) and checks its layout: the shared and static library, the
# CMake package, dfq.pc, the public headers (each compiles on its own with only the installed
# include directory, and the kernels' internals are not installed), every installed program
# answers --version and --help (test_version.sh). Then a model is made with the INSTALLED
# dfq-experiment, the consumer of examples/consumer/ is copied out of the tree and built
# against the prefix twice, with find_package(dfq) and with pkg-config (its Makefile), both
# link the installed libdfq.so, and both print exactly the codes that the same source
# compiled in this tree (against the library target, not the installed one) prints.
# Usage: test_install.sh CMAKE BUILD_DIR SOURCE_DIR VERSION IN_TREE_CONSUMER
set -u
cmake=$1 build=$2 src=$3 version=$4 intree=$5
. "$(dirname "$0")/shell_check.sh"
prefix=$tmp/prefix

"$cmake" --install "$build" --prefix "$prefix" >"$tmp/install.log" 2>&1 || { cat "$tmp/install.log"; die "cmake --install"; }
soname=libdfq.so.${version%.*}
for f in lib/libdfq.a lib/$soname lib/libdfq.so lib/pkgconfig/dfq.pc lib/cmake/dfq/dfqConfig.cmake \
         lib/cmake/dfq/dfqConfigVersion.cmake lib/cmake/dfq/dfqTargets.cmake include/dfq/dfq_version.h \
         include/dfq/dfq_autoencoder.h include/dfq/dfq_model.h include/dfq/lcmtypes/dfq_transition_t.h \
         share/dfq/lcmtypes/dfq_transition_t.lcm share/dfq/dfq-layout.sh share/dfq/version \
         share/doc/dfq/README.md share/doc/dfq/docs/install.md bin/dfq-run bin/dfq-netns bin/dfq-agent \
         bin/dfq-trainer bin/dfq-render bin/dfq-run-report bin/dfq-experiment; do
  [ -e "$prefix/$f" ] || fail "not installed: $f"
done
for f in dfq_kernel.h dfq_pool.h dfq_kernel_body.inc; do
  [ -e "$prefix/include/dfq/$f" ] && fail "a private header is installed: $f"
done
objdump -p "$prefix/lib/libdfq.so" | grep -q "SONAME *$soname\$" || fail "libdfq.so has no SONAME $soname"
grep -qx "#define DFQ_VERSION \"$version\"" "$prefix/include/dfq/dfq_version.h" || fail "dfq_version.h lacks DFQ_VERSION $version"
for h in "$prefix"/include/dfq/*.h; do
  echo "#include <${h##*/}>" | cc -std=c11 -Wall -Werror -fsyntax-only -I"$prefix/include/dfq" -x c - 2>"$tmp/h.err" ||
    fail "${h##*/} does not compile on its own: $(head -c 300 "$tmp/h.err")"
done
"$src/tests/test_version.sh" "$version" "$prefix"/bin/* || fail "the installed programs' --version and --help"

# A model from the installed dfq-experiment (a small autoencoder: well under a second).
"$prefix/bin/dfq-experiment" --out "$tmp/run" --episodes 3 --first-training 40 --threads 1 \
  --topology 30x30,r9:15x15,8,2 --pretrain-epochs 30 --pretrain-epochs-local 30 --finetune-epochs 50 \
  >"$tmp/run.log" 2>&1 || { cat "$tmp/run.log"; die "the installed dfq-experiment"; }
model=$tmp/run/models/autoencoder-gen1.dfq
[ -s "$model" ] || die "dfq-experiment wrote no $model"
"$intree" "$model" >"$tmp/intree.txt" || die "the in-tree consumer failed"
[ "$(head -n 1 "$tmp/intree.txt")" = "libdfq $version" ] || fail "in-tree consumer: first line $(head -n 1 "$tmp/intree.txt")"
[ "$(wc -l <"$tmp/intree.txt")" -eq 31 ] || fail "in-tree consumer: want 30 codes"
# the codes are those of a trained encoder: in (0, 1) and not all the same
awk 'NR > 1 { for (i = 3; i <= NF; i++) if ($i <= 0 || $i >= 1) bad++; c[$3 " " $4]++ }
     END { n = 0; for (k in c) n++; exit bad || n < 10 }' "$tmp/intree.txt" ||
  fail "in-tree consumer: codes outside (0, 1) or fewer than 10 different ones"

# find_package(dfq)
cp -r "$src/examples/consumer" "$tmp/cmake-consumer"
"$cmake" -S "$tmp/cmake-consumer" -B "$tmp/cmake-consumer/build" -DCMAKE_PREFIX_PATH="$prefix" \
  -DCMAKE_BUILD_TYPE=Release >"$tmp/cfg.log" 2>&1 && "$cmake" --build "$tmp/cmake-consumer/build" >>"$tmp/cfg.log" 2>&1 ||
  { cat "$tmp/cfg.log"; die "the consumer does not build with find_package(dfq)"; }
# pkg-config
cp -r "$src/examples/consumer" "$tmp/pc-consumer"
make -C "$tmp/pc-consumer" PKG_CONFIG_PATH="$prefix/lib/pkgconfig" >"$tmp/make.log" 2>&1 ||
  { cat "$tmp/make.log"; die "the consumer does not build with pkg-config"; }
for c in "$tmp/cmake-consumer/build/dfq-consumer" "$tmp/pc-consumer/dfq-consumer"; do
  lib=$(ldd "$c" | awk '$1 == "libdfq.so.'"${version%.*}"'" { print $3 }')
  [ "$(readlink -f "$lib")" = "$(readlink -f "$prefix/lib/$soname")" ] || fail "$c links '$lib', not the installed $soname"
  "$c" "$model" >"$tmp/out.txt" || fail "$c failed"
  cmp -s "$tmp/out.txt" "$tmp/intree.txt" || { fail "$c prints other codes than in the tree:"; diff "$tmp/out.txt" "$tmp/intree.txt" | head; }
done
finish "installed into a prefix; find_package and pkg-config consumers print the in-tree codes:"
head -n 3 "$tmp/intree.txt"
