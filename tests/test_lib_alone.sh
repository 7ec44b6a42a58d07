#!/usr/bin/env bash
# test_lib_alone.sh: libdfq needs only a C compiler and pthreads (issue 21). Configures and
# builds the tree with -DBUILD_TESTING=OFF -DDFQ_BUILD_PROGRAMS=OFF: nothing but the library
# is built, and pkg-config, Check, libpng, cairo, LCM, OSMesa, OpenCV and Java are not even
# looked for (no trace of them in the cache); it installs without programs. Then a parent project that
# includes the tree with add_subdirectory and sets no build type: its CMAKE_BUILD_TYPE stays
# empty, BUILD_TESTING is not put in its cache, dfq builds no programs, and the consumer of
# examples/consumer/ builds against dfq::dfq_static.
# Usage: test_lib_alone.sh CMAKE GENERATOR SOURCE_DIR
set -u
cmake=$1 generator=$2 src=$3
. "$(dirname "$0")/shell_check.sh"
# the cache entries of the optional dependencies' searches
foreign='^(PKG_CONFIG_EXECUTABLE|CHECK_|PNG_|CAIRO_|LCM|OSMESA|OpenCV|X11_|Java_)'

b=$tmp/alone
"$cmake" -S "$src" -B "$b" -G "$generator" -DBUILD_TESTING=OFF -DDFQ_BUILD_PROGRAMS=OFF >"$tmp/log" 2>&1 &&
  "$cmake" --build "$b" >>"$tmp/log" 2>&1 || { cat "$tmp/log"; die "the library alone does not configure and build"; }
grep -E "$foreign" "$b/CMakeCache.txt" >"$tmp/found" && fail "the library alone looked for: $(cut -d: -f1 "$tmp/found" | tr '\n' ' ')"
[ -f "$b/lib/libdfq.a" ] && [ -f "$b/lib/libdfq.so" ] || fail "no libdfq.a and libdfq.so in $b/lib"
progs=$(find "$b" -type f -perm -u+x -name 'dfq*' ! -name '*.so*')
[ -z "$progs" ] || fail "programs built although DFQ_BUILD_PROGRAMS=OFF: $progs"
"$cmake" --install "$b" --prefix "$tmp/prefix" >>"$tmp/log" 2>&1 || { cat "$tmp/log"; die "cmake --install"; }
[ -f "$tmp/prefix/lib/pkgconfig/dfq.pc" ] && [ -f "$tmp/prefix/include/dfq/dfq_version.h" ] || fail "library, headers or dfq.pc not installed"
[ -e "$tmp/prefix/bin" ] && fail "programs installed: $(ls "$tmp/prefix/bin")"

mkdir "$tmp/parent"
cat >"$tmp/parent/CMakeLists.txt" <<PARENT
cmake_minimum_required(VERSION 3.20)
project(parent LANGUAGES C)
add_subdirectory("$src" dfq)
add_executable(consumer "$src/examples/consumer/consumer.c")
target_link_libraries(consumer PRIVATE dfq::dfq_static)
PARENT
p=$tmp/parent/build
"$cmake" -S "$tmp/parent" -B "$p" -G "$generator" >"$tmp/log" 2>&1 &&
  "$cmake" --build "$p" >>"$tmp/log" 2>&1 || { cat "$tmp/log"; die "a parent project cannot add_subdirectory the tree"; }
bt=$(sed -n 's/^CMAKE_BUILD_TYPE:[A-Z]*=//p' "$p/CMakeCache.txt")
[ -z "$bt" ] || fail "the parent's CMAKE_BUILD_TYPE became '$bt'"
grep -q '^BUILD_TESTING:' "$p/CMakeCache.txt" && fail "dfq put BUILD_TESTING into the parent's cache"
grep -E "$foreign" "$p/CMakeCache.txt" >"$tmp/found" && fail "as a subproject dfq looked for: $(cut -d: -f1 "$tmp/found" | tr '\n' ' ')"
[ -x "$p/consumer" ] || fail "the parent's consumer was not built"
"$p/consumer" --help | grep -q 'usage: dfq-consumer' || fail "the parent's consumer does not run"
[ -z "$(find "$p/dfq" -type f -perm -u+x -name 'dfq-*')" ] || fail "dfq built programs as a subproject"
finish "the library alone builds and installs without programs or their dependencies; as a subproject it leaves the parent's build type alone"
