# The one build for libdfq, its daemons, tools, benchmarks and tests. `ctest` runs every test.
# The library alone needs only a C compiler and pthreads: -DBUILD_TESTING=OFF
# -DDFQ_BUILD_PROGRAMS=OFF (what a parent project gets by default with add_subdirectory).
# Installing, find_package(dfq), pkg-config and the Debian package: docs/install.md.
cmake_minimum_required(VERSION 3.20)
project(dfq VERSION 0.2.0 LANGUAGES C)
# PROJECT_IS_TOP_LEVEL needs CMake 3.21.
string(COMPARE EQUAL "${CMAKE_SOURCE_DIR}" "${PROJECT_SOURCE_DIR}" DFQ_TOP_LEVEL)

set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_C_EXTENSIONS OFF)
if(DFQ_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(DFQ_TOP_LEVEL) # a parent project's cache stays as it is
  option(BUILD_TESTING "Build the tests and register them with ctest (needs Check)" ON)
endif()
option(DFQ_BUILD_PROGRAMS "Build the daemons, tools and benchmarks (need libpng, pkg-config)"
       ${DFQ_TOP_LEVEL})
option(DFQ_INSTALL "Install the library, programs and CMake/pkg-config files" ${DFQ_TOP_LEVEL})
option(DFQ_WERROR "Treat compiler warnings as errors (CI turns this on)" OFF)
option(DFQ_ASAN "Build with AddressSanitizer (and LeakSanitizer)" OFF)
option(DFQ_UBSAN "Build with UndefinedBehaviorSanitizer, aborting on the first report" OFF)
option(DFQ_BUILD_SYSTEM "With the programs: the LCM message types, daemons and LCM tools (need LCM, OSMesa)" ON)
option(DFQ_FUZZ "Build the libFuzzer targets of fuzz/ (needs clang; see tools/fuzz-smoke)" OFF)

set(DFQ_C_ONLY_WARNINGS -Wstrict-prototypes -Wmissing-prototypes)
add_compile_options(-Wall -Wextra -Wshadow ${DFQ_C_ONLY_WARNINGS} -Wvla -Wno-unused-parameter)
# dfq_opencv_library(NAME SOURCE...): the static library NAME of C++ sources that wrap OpenCV
# behind a C header in the calling directory (which has found OpenCV and enabled CXX):
# OpenCV's headers as system headers, without the C-only warnings.
function(dfq_opencv_library name)
  add_library(${name} STATIC ${ARGN})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
  target_include_directories(${name} SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
  target_link_libraries(${name} PRIVATE ${OpenCV_LIBS})
  get_target_property(options ${name} COMPILE_OPTIONS)
  list(REMOVE_ITEM options ${DFQ_C_ONLY_WARNINGS})
  set_target_properties(${name} PROPERTIES COMPILE_OPTIONS "${options}")
endfunction()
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

# dfq's own tests only when it is the top-level project.
set(DFQ_TESTS OFF)
if(BUILD_TESTING AND DFQ_TOP_LEVEL)
  set(DFQ_TESTS ON)
endif()

include(GNUInstallDirs)
include(cmake/dfq_install.cmake)
find_package(Threads REQUIRED)
if(DFQ_BUILD_PROGRAMS OR DFQ_TESTS)
  find_package(PkgConfig REQUIRED)
endif()

add_subdirectory(lib)
if(DFQ_BUILD_PROGRAMS)
  if(DFQ_BUILD_SYSTEM)
    add_subdirectory(lcmtypes)
    add_subdirectory(daemons)
  endif()
  add_subdirectory(tools)
  add_subdirectory(bench)
endif()
if(DFQ_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(DFQ_TESTS OR DFQ_FUZZ)
  add_subdirectory(fuzz)
endif()
if(DFQ_INSTALL)
  include(cmake/dfq_package.cmake)
endif()
