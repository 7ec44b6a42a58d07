# Benchmarks: speed of the library's kernels, FQI and the daemons, printed beside references.

# dfq-bench-render: the render daemon's action -> observation round-trip rate over LCM, and
# (--images) the renderer's own rate with each GL back end.
if(TARGET dfq_daemon_common)
  add_executable(dfq-bench-render bench_render.c)
  target_link_libraries(dfq-bench-render PRIVATE dfq dfq_cli dfq_lcmtypes dfq_daemon_common)
  dfq_program(dfq-bench-render NOINSTALL)
endif()

# dfq-bench-fleet: how many transitions per second one trainer stores durably when K fake
# robots flood it (issue 18; bench/fleet-capacity runs it against a trainer).
if(TARGET dfq_daemon_common)
  add_executable(dfq-bench-fleet bench_fleet.c)
  target_link_libraries(dfq-bench-fleet PRIVATE dfq dfq_cli dfq_lcmtypes dfq_daemon_common)
  dfq_program(dfq-bench-fleet NOINSTALL)
endif()

# dfq-bench-codes: how precisely an autoencoder's codes tell the slot car's position and speed
# (issue 17: the measurement behind the velocity features).
add_executable(dfq-bench-codes bench_codes.c)
target_link_libraries(dfq-bench-codes PRIVATE dfq dfq_cli)
dfq_program(dfq-bench-codes NOINSTALL)

# dfq-bench-fqi: FQI to convergence on 100,000 transitions with a 20 x 20 grid (issue 5).
add_executable(dfq-bench-fqi bench_fqi.c)
target_link_libraries(dfq-bench-fqi PRIVATE dfq dfq_cli)
dfq_program(dfq-bench-fqi NOINSTALL)

# dfq-bench-peak: the FP32 SGEMM peak through OpenBLAS (libopenblas-dev), the reference for the
# kernels' fraction of the peak; built only where OpenBLAS and its cblas.h are found.
find_library(DFQ_OPENBLAS_LIBRARY NAMES openblas)
find_path(DFQ_CBLAS_INCLUDE_DIR cblas.h PATH_SUFFIXES openblas x86_64-linux-gnu/openblas-pthread)
if(DFQ_OPENBLAS_LIBRARY AND DFQ_CBLAS_INCLUDE_DIR)
  add_executable(dfq-bench-peak bench_peak.c)
  target_include_directories(dfq-bench-peak PRIVATE ${DFQ_CBLAS_INCLUDE_DIR})
  target_link_libraries(dfq-bench-peak PRIVATE dfq_cli ${DFQ_OPENBLAS_LIBRARY})
  dfq_program(dfq-bench-peak NOINSTALL)
endif()

# dfq-bench-ae: lange2010 training epochs, encoder throughput, FQI, beside PyTorch (issue 3).
add_executable(dfq-bench-ae bench_ae.c)
target_link_libraries(dfq-bench-ae PRIVATE dfq dfq_cli)
target_compile_definitions(dfq-bench-ae PRIVATE DFQ_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
if(TARGET dfq-bench-peak)
  target_compile_definitions(dfq-bench-ae PRIVATE DFQ_BENCH_PEAK="$<TARGET_FILE:dfq-bench-peak>")
endif()
dfq_program(dfq-bench-ae NOINSTALL)

# dfq-bench-truestate: FQI with the library's averagers on a task's true state, batch RL as DFQ
# does it (issue 17): the reference lines of MountainCar-v0 and the slot car.
add_executable(dfq-bench-truestate bench_truestate.c)
target_link_libraries(dfq-bench-truestate PRIVATE dfq dfq_cli)
dfq_program(dfq-bench-truestate NOINSTALL)
