# The one build for libdfq, its daemons, tools, benchmarks and tests. `ctest` runs every test.
cmake_minimum_required(VERSION 3.20)
project(dfq VERSION 0.1.0 LANGUAGES C)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(DFQ_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(DFQ_ASAN "Build with AddressSanitizer (and LeakSanitizer)" OFF)
option(DFQ_UBSAN "Build with UndefinedBehaviorSanitizer, aborting on the first report" OFF)
option(DFQ_BUILD_SYSTEM "Build the LCM message types, daemons and LCM tools (needs LCM, OSMesa)" ON)
option(DFQ_BUILD_PROGRAMS "Build the tools and benchmarks (the tools need libpng)" ON)
option(DFQ_FUZZ "Build the libFuzzer targets of fuzz/ (needs clang; see tools/fuzz-smoke)" OFF)

add_compile_options(-Wall -Wextra -Wshadow -Wstrict-prototypes -Wmissing-prototypes -Wvla
                    -Wno-unused-parameter)
if(DFQ_WERROR)
  add_compile_options(-Werror)
endif()
if(DFQ_ASAN)
  add_compile_options(-fsanitize=address -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address)
endif()
if(DFQ_UBSAN)
  add_compile_options(-fsanitize=undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  add_link_options(-fsanitize=undefined)
endif()
if(DFQ_FUZZ)
  if(NOT CMAKE_C_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "DFQ_FUZZ needs clang: configure with -DCMAKE_C_COMPILER=clang")
  endif()
  add_compile_options($<$<COMPILE_LANGUAGE:C>:-fsanitize=fuzzer-no-link>) # coverage for libFuzzer
endif()
# POSIX interfaces (clock_gettime, sigaction, fsync) for the files outside the C11 core, and
# 64-bit file offsets and inode numbers on 32-bit targets (else stat and readdir fail there
# with EOVERFLOW on large file systems, and files stop at 2 GiB).
add_compile_definitions(_POSIX_C_SOURCE=200809L _FILE_OFFSET_BITS=64)

find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

enable_testing()
add_subdirectory(lib)
if(DFQ_BUILD_SYSTEM)
  add_subdirectory(lcmtypes)
  add_subdirectory(daemons)
endif()
if(DFQ_BUILD_PROGRAMS)
  add_subdirectory(tools)
  add_subdirectory(bench)
elseif(DFQ_BUILD_SYSTEM)
  message(FATAL_ERROR "DFQ_BUILD_SYSTEM needs DFQ_BUILD_PROGRAMS (the daemons' tests use the tools)")
endif()
add_subdirectory(tests)
add_subdirectory(fuzz)
