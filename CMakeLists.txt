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
# POSIX interfaces (clock_gettime, sigaction, fsync) for the files outside the C11 core.
add_compile_definitions(_POSIX_C_SOURCE=200809L)

find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)

enable_testing()
add_subdirectory(lib)
if(DFQ_BUILD_SYSTEM)
  add_subdirectory(lcmtypes)
  add_subdirectory(daemons)
endif()
add_subdirectory(tools)
add_subdirectory(bench)
add_subdirectory(tests)
