# fuzz/: fuzz targets for every decoder of outside data (docs/reliability.md).
# camera (with OpenCV: dfq-camera) compiles the camera daemon's handlers in.
# With -DDFQ_FUZZ=ON (clang; tools/fuzz-smoke) each target fuzz_X is a libFuzzer binary.
# In every build the committed corpus fuzz/corpus/X (seeds and the inputs of every crash
# found) is replayed through the same target as the ctest test fuzz_replay_X: without
# libFuzzer by fuzz_replay.c, with it by the libFuzzer binary itself (-runs=0).
set(DFQ_FUZZ_LIB_TARGETS model approx policy)
set(DFQ_FUZZ_DAEMON_TARGETS obslog render)
set(DFQ_FUZZ_PROTO_TARGETS proto translog transfer)
set(targets ${DFQ_FUZZ_LIB_TARGETS})
if(TARGET dfq_proto)
  list(APPEND targets ${DFQ_FUZZ_PROTO_TARGETS})
endif()
if(TARGET dfq-camera)
  enable_language(CXX) # it links dfq_capture (OpenCV)
  list(APPEND targets camera) # the camera daemon's handlers (dfq_camera.c compiled in)
endif()
if(TARGET dfq_daemon_common)
  list(APPEND targets ${DFQ_FUZZ_DAEMON_TARGETS})
  # dfq-fuzz-seeds: writes the seed corpus (make_seeds.c).
  add_executable(dfq-fuzz-seeds make_seeds.c)
  target_link_libraries(dfq-fuzz-seeds PRIVATE dfq_daemon_common dfq_cli) # dfq_cli: --help
endif()

set(supp "LSAN_OPTIONS=suppressions=${PROJECT_SOURCE_DIR}/tests/lsan-osmesa.supp")
if(DFQ_FUZZ)
  add_custom_target(dfq_fuzz)
endif()
foreach(t ${targets})
  if(DFQ_FUZZ)
    add_executable(fuzz_${t} fuzz_${t}.c)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    add_dependencies(dfq_fuzz fuzz_${t})
    set(bin fuzz_${t})
    set(replay_args -runs=0)
  else()
    add_executable(fuzz_${t} fuzz_${t}.c fuzz_replay.c)
    set(bin fuzz_${t})
    set(replay_args "")
  endif()
  target_include_directories(fuzz_${t} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  if(t STREQUAL camera)
    target_link_libraries(fuzz_${t} PRIVATE dfq_world_server dfq_camera_parts dfq_cli dfq_png dfq_capture
                          Threads::Threads)
    set_target_properties(fuzz_${t} PROPERTIES LINKER_LANGUAGE CXX)
  elseif(t IN_LIST DFQ_FUZZ_PROTO_TARGETS)
    target_link_libraries(fuzz_${t} PRIVATE dfq_proto dfq_daemon_common)
  elseif(t STREQUAL render)
    target_link_libraries(fuzz_${t} PRIVATE dfq_world_server dfq_cli) # dfq_render.c compiled in
  elseif(t IN_LIST DFQ_FUZZ_DAEMON_TARGETS)
    target_link_libraries(fuzz_${t} PRIVATE dfq_daemon_common dfq_cli)
  else()
    target_link_libraries(fuzz_${t} PRIVATE dfq)
  endif()
  add_test(NAME fuzz_replay_${t}
           COMMAND ${bin} ${replay_args} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t})
  set_tests_properties(fuzz_replay_${t} PROPERTIES LABELS "unit;fuzz" TIMEOUT 300
                       ENVIRONMENT "${supp}")
endforeach()
