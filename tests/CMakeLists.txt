# Every test of the project, registered with ctest. Labels: `unit` (Check unit tests),
# `integration` (daemons over LCM in a private network namespace), `slow` (excluded from
# the default run: ctest -LE slow).
pkg_check_modules(CHECK REQUIRED IMPORTED_TARGET check)

# dfq_add_test(NAME SOURCES file... [LIBS lib...] [LABELS label...] [TIMEOUT seconds] [NETNS])
# NETNS runs the test inside a private network namespace (tools/dfq-netns), for LCM.
function(dfq_add_test name)
  cmake_parse_arguments(T "NETNS" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${name} ${T_SOURCES} ${CMAKE_CURRENT_SOURCE_DIR}/dfq_check.c)
  target_link_libraries(${name} PRIVATE dfq PkgConfig::CHECK ${T_LIBS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE DFQ_TEST_DATA_DIR="${CMAKE_CURRENT_SOURCE_DIR}/data")
  if(CMAKE_C_COMPILER_ID STREQUAL "GNU" AND CMAKE_SYSTEM_PROCESSOR STREQUAL "aarch64")
    # GCC 12.2 for aarch64 crashes vectorising the tests' fmax() reductions over float arrays
    # (internal compiler error in vect_transform_reduction); the tests need no vectorisation.
    target_compile_options(${name} PRIVATE -fno-tree-loop-vectorize)
  endif()
  if(T_NETNS)
    add_test(NAME ${name} COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns $<TARGET_FILE:${name}>)
  else()
    add_test(NAME ${name} COMMAND ${name})
  endif()
  if(NOT T_LABELS)
    set(T_LABELS unit)
  endif()
  if(NOT T_TIMEOUT)
    set(T_TIMEOUT 300)
  endif()
  # CK_FORK=no keeps sanitizer and leak reports inside the test's own process.
  set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" TIMEOUT ${T_TIMEOUT}
                       ENVIRONMENT "CK_FORK=no")
endfunction()

dfq_add_test(test_error SOURCES test_error.c)
dfq_add_test(test_alloc SOURCES test_alloc.c)
dfq_add_test(test_rng SOURCES test_rng.c)
dfq_add_test(test_layer SOURCES test_layer.c ref_net.c)
dfq_add_test(test_autoencoder SOURCES test_autoencoder.c ref_net.c)
dfq_add_test(test_kernel SOURCES test_kernel.c)
dfq_add_test(test_encoder SOURCES test_encoder.c)
dfq_add_test(test_model SOURCES test_model.c)
dfq_add_test(test_loop SOURCES test_loop.c loop_walk.c)
dfq_add_test(test_geometry SOURCES test_geometry.c loop_walk.c)
dfq_add_test(test_trial SOURCES test_trial.c)
dfq_add_test(test_frames SOURCES test_frames.c)
# The noise-free proof of concept (paper IV-C) in one process: optimum -5.1 within 65 episodes.
if(TARGET dfq-experiment)
  add_test(NAME experiment_noise_free
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_experiment_noise_free.sh $<TARGET_FILE:dfq-experiment> 1)
  set_tests_properties(experiment_noise_free PROPERTIES LABELS integration TIMEOUT 600)
  # --accept trial briefly: trials kept and reverted, marked in curve.csv
  add_test(NAME experiment_trial
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_experiment_trial.sh $<TARGET_FILE:dfq-experiment>)
  set_tests_properties(experiment_trial PROPERTIES LABELS integration TIMEOUT 300)
  # dfq-experiment --encoders-from: a replay of a run's feature spaces is the run bit for bit
  add_test(NAME experiment_encoders
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_experiment_encoders.sh $<TARGET_FILE:dfq-experiment>)
  set_tests_properties(experiment_encoders PROPERTIES LABELS integration TIMEOUT 300)
  # --frames 2 on the slot car briefly: the autoencoder on pairs of consecutive images
  add_test(NAME experiment_slotcar_frames
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_experiment_frames.sh $<TARGET_FILE:dfq-experiment>)
  set_tests_properties(experiment_slotcar_frames PROPERTIES TIMEOUT 120)
endif()
dfq_add_test(test_world SOURCES test_world.c)
dfq_add_test(test_task SOURCES test_task.c)
dfq_add_test(test_slotcar SOURCES test_slotcar.c)
# the slot car's images tell its position through an autoencoder (a minute of training)
dfq_add_test(test_slotcar_codes SOURCES test_slotcar_codes.c LABELS unit slow TIMEOUT 900)
dfq_add_test(test_crc32 SOURCES test_crc32.c)
dfq_add_test(test_rprop SOURCES test_rprop.c)
dfq_add_test(test_train SOURCES test_train.c)
if(TARGET dfq_daemon_common)
  dfq_add_test(test_gl_render SOURCES test_gl_render.c LIBS dfq_daemon_common)
  dfq_add_test(test_obslog SOURCES test_obslog.c LIBS dfq_daemon_common)
  # bus_wait.c: the clock and the waits on the bus of every test and tool that listens to
  # the daemons (here and below); child.c: the daemons the tests start and stop.
  dfq_add_test(test_render_daemon SOURCES test_render_daemon.c bus_wait.c child.c LIBS dfq_daemon_common
               LABELS integration NETNS TIMEOUT 120)
  target_compile_definitions(test_render_daemon PRIVATE
    DFQ_RENDER_BIN="$<TARGET_FILE:dfq-render>" DFQ_DATASET_BIN="$<TARGET_FILE:dfq-dataset>")
  add_dependencies(test_render_daemon dfq-render dfq-dataset)
  dfq_add_test(test_dataset SOURCES test_dataset.c LIBS dfq_daemon_common)
  target_compile_definitions(test_dataset PRIVATE DFQ_DATASET_BIN="$<TARGET_FILE:dfq-dataset>")
  add_dependencies(test_dataset dfq-dataset)
  foreach(t test_gl_render test_render_daemon test_dataset)
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT
                 "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
  endforeach()
  dfq_add_test(test_proto SOURCES test_proto.c LIBS dfq_proto)
  dfq_add_test(test_transfer SOURCES test_transfer.c LIBS dfq_proto)
  dfq_add_test(test_proto_task SOURCES test_proto_task.c LIBS dfq_proto)
  dfq_add_test(test_eventlog SOURCES test_eventlog.c LIBS dfq_proto dfq_daemon_common)
  # Issue 6: bad input to the trainer and agent daemons (the test's side of the bus:
  # daemon_peer.c), and the experiment through the daemons.
  dfq_add_test(test_trainer_inputs SOURCES test_trainer_inputs.c daemon_peer.c bus_wait.c child.c
               LIBS dfq_proto dfq_daemon_common LABELS integration NETNS TIMEOUT 300)
  target_compile_definitions(test_trainer_inputs PRIVATE
    DFQ_TRAINER_BIN="$<TARGET_FILE:dfq-trainer>" DFQ_LOG_BIN="$<TARGET_FILE:dfq-log>")
  add_dependencies(test_trainer_inputs dfq-trainer dfq-log)
  dfq_add_test(test_agent_inputs SOURCES test_agent_inputs.c daemon_peer.c bus_wait.c child.c
               LIBS dfq_proto dfq_daemon_common LABELS integration NETNS TIMEOUT 300)
  target_compile_definitions(test_agent_inputs PRIVATE DFQ_AGENT_BIN="$<TARGET_FILE:dfq-agent>")
  add_dependencies(test_agent_inputs dfq-agent)
  # (slotcar, issue 17: DFQ on the slot car; the trainer takes, records and holds to its task;
  # eval_outcomes reads the evaluations' steps from the run's bus log)
  add_executable(eval_outcomes eval_outcomes.c)
  target_link_libraries(eval_outcomes PRIVATE dfq_proto)
  # (frames, --frames 2 through the daemons: frames_actions replays the agent's greedy
  # actions of a bus log on pairs of frames)
  add_executable(frames_actions frames_actions.c)
  target_link_libraries(frames_actions PRIVATE dfq_proto)
  foreach(m noise_free match replay kill agent_kill flood slotcar frames)
    add_test(NAME daemons_${m} COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns
             ${CMAKE_CURRENT_SOURCE_DIR}/test_daemons.sh ${m} ${CMAKE_BINARY_DIR})
    set_tests_properties(daemons_${m} PROPERTIES LABELS integration TIMEOUT 600 ENVIRONMENT
      "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
  endforeach()
  # Issue 16: run folders refused or resumed, every failure named with its file and reason,
  # -h and --help without side effects (test_errors.sh; root: mount namespaces, setpriv).
  add_test(NAME errors COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_errors.sh ${CMAKE_BINARY_DIR})
  # The tools check what they read and write before writing, keep what a user recorded and
  # name each failure's file and reason (test_tool_files.sh; fast, no network).
  add_test(NAME tool_files COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_tool_files.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(tool_files PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp") # (dfq-dataset renders)
  # tools/dfq-combine's table (losses of a good policy, after a change or inside a generation)
  add_test(NAME combine COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_combine.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(combine PROPERTIES LABELS unit TIMEOUT 60)
  set_tests_properties(errors PROPERTIES LABELS integration TIMEOUT 600 ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
  # Issue 16: the supervised launchers (test_launchers.sh): a daemon killed, a full disk, a
  # signal to the launcher, Ctrl-C, a folder holding a run, --resume. They make their namespaces.
  foreach(m daemon_kill full_disk sigterm ctrl_c refuse resume soak)
    add_test(NAME launchers_${m} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_launchers.sh ${m} ${CMAKE_BINARY_DIR})
    set_tests_properties(launchers_${m} PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT
      "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
  endforeach()
  # Issue 18: simulated hosts (tools/dfq-hosts): three hosts and a datagram across their
  # bridge, SIGKILL; dfq-run --hosts 2 identical to one host, its traffic across the bridge;
  # a daemon killed on one host ends the run (test_hosts.sh). dfq-run --robots 1 identical
  # to the plain run, --robots 2 on three hosts loses nothing, --robots 2 interrupted and
  # resumed goes on after robot 1's last evaluated episode and loses nothing. A fleet (two robots, one
  # trainer, three hosts) through a robot's link down for 30 s, a robot's host killed and
  # restarted, the trainer's host killed and restarted: transitions lost = 0 by each robot's
  # numbers and its spool's bytes, the time to resume; a trainer and a fleet agent flooded
  # on the fleet's channels count every bad message and then store a run whole (test_fleet.sh).
  foreach(t hosts:hosts hosts:two_hosts hosts:daemon_kill
            fleet:run fleet:link_down fleet:robot_host_kill fleet:trainer_host_kill fleet:resume fleet:flood)
    string(REPLACE ":" ";" t ${t})
    list(GET t 0 script)
    list(GET t 1 m)
    add_test(NAME ${script}_${m} COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns
             ${CMAKE_CURRENT_SOURCE_DIR}/test_${script}.sh ${m} ${CMAKE_BINARY_DIR})
    set_tests_properties(${script}_${m} PROPERTIES LABELS integration TIMEOUT 600 ENVIRONMENT
      "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
  endforeach()
  # bench/fleet-capacity measures a trainer that only stores (test_fleet_capacity.sh)
  add_test(NAME fleet_capacity COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_fleet_capacity.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(fleet_capacity PROPERTIES LABELS integration TIMEOUT 120)
  # Issue 21: the renderer's back ends give the same run (test_daemons.sh gl_backends), and
  # a DFQ_GL that names none of this build's is an error that says so.
  get_target_property(gl_backends dfq_daemon_common DFQ_GL_BACKENDS)
  list(JOIN gl_backends " " gl_backends_words)
  if("egl" IN_LIST gl_backends AND "osmesa" IN_LIST gl_backends)
    add_test(NAME daemons_gl_backends COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns
             ${CMAKE_CURRENT_SOURCE_DIR}/test_daemons.sh gl_backends ${CMAKE_BINARY_DIR})
    set_tests_properties(daemons_gl_backends PROPERTIES LABELS integration TIMEOUT 600 ENVIRONMENT
      "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
  endif()
  add_test(NAME render_gl_backend_unknown COMMAND sh -c
    "out=$(DFQ_GL=vulkan \"$1\" --lcm-url memq:// 2>&1); rc=$?; echo \"$out\"; [ $rc -eq 1 ] &&
     [ \"$out\" = \"dfq-render: cannot create the renderer (DFQ_GL names no back end of this build, which has: $2): invalid argument\" ]"
    sh $<TARGET_FILE:dfq-render> "${gl_backends_words}")
  set_tests_properties(render_gl_backend_unknown PROPERTIES LABELS unit TIMEOUT 30)
  # Issue 9: dfq-flood sends the bad messages of daemons_flood (test_daemons.sh flood).
  add_executable(dfq-flood dfq_flood.c bus_samples.c bus_wait.c)
  target_link_libraries(dfq-flood PRIVATE dfq_daemon_common dfq_cli)
  # Issue 16: dfq-probe sends every kind of malformed datagram to every channel (daemons_probe).
  add_executable(dfq-probe dfq_probe.c bus_samples.c bus_wait.c)
  target_link_libraries(dfq-probe PRIVATE dfq_proto dfq_cli)
  # A smoke run of the round-trip benchmark of issue 4: it must work end to end; its rate
  # (target 3000 steps/s) is reported, not asserted, since a loaded machine stalls it.
  add_test(NAME bench_render_rate
           COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns $<TARGET_FILE:dfq-bench-render>
                   --render $<TARGET_FILE:dfq-render> --steps 5000 --min-rate 0)
  set_tests_properties(bench_render_rate PROPERTIES LABELS "integration;bench" TIMEOUT 120
    ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
  # The renderer alone with each back end (images/s of each, reported, not asserted).
  add_test(NAME bench_render_images COMMAND dfq-bench-render --images 3000 --min-rate 0)
  set_tests_properties(bench_render_images PROPERTIES LABELS bench TIMEOUT 120
    ENVIRONMENT "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
endif()
dfq_add_test(test_fqi SOURCES test_fqi.c)
dfq_add_test(test_fqi_4d SOURCES test_fqi_4d.c)
if(TARGET dfq_tooling)
  dfq_add_test(test_plot SOURCES test_plot.c LIBS dfq_tooling)
  dfq_add_test(test_report SOURCES test_report.c LIBS dfq_tooling)
  add_test(NAME test_plot_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_plot_cli.sh $<TARGET_FILE:dfq-plot>)
  set_tests_properties(test_plot_cli PROPERTIES LABELS unit TIMEOUT 60)
endif()
if(TARGET dfq_cli)
  dfq_add_test(test_options SOURCES test_options.c LIBS dfq_cli)
  dfq_add_test(test_train_meter SOURCES test_train_meter.c LIBS dfq_cli)
  # the strings of a --config file outlive the parse in the programs that read them
  add_test(NAME config_strings COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_config_strings.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(config_strings PROPERTIES LABELS unit TIMEOUT 120)
endif()
dfq_add_test(test_approx SOURCES test_approx.c)
dfq_add_test(test_kdtree SOURCES test_kdtree.c)
dfq_add_test(test_kmeans SOURCES test_kmeans.c)
if(TARGET dfq-bench-fqi)
  # dfq-bench-fqi as a check: the compiled FQI and the plain per-transition loop agree (exit 1 if not).
  add_test(NAME bench_fqi COMMAND dfq-bench-fqi --repeat 1)
  set_tests_properties(bench_fqi PROPERTIES LABELS "bench" TIMEOUT 120)
  # the same in 4-D (velocity features), 12^4 cells: the two loops agree there too
  add_test(NAME bench_fqi_4d COMMAND dfq-bench-fqi --repeat 1 --dim 4 --cells 12 --transitions 10000)
  set_tests_properties(bench_fqi_4d PROPERTIES LABELS "bench" TIMEOUT 120)
endif()
# Issue 7: task nets and feature-space figures; dfq-evaluate short (default) and full (slow).
dfq_add_test(test_evaluate_tasknet SOURCES test_evaluate_tasknet.c)
dfq_add_test(test_evaluate_featspace SOURCES test_evaluate_featspace.c)
if(TARGET dfq-evaluate)
  add_test(NAME test_evaluate COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_evaluate.sh
           $<TARGET_FILE:dfq-evaluate> short)
  set_tests_properties(test_evaluate PROPERTIES LABELS unit TIMEOUT 300)
  add_test(NAME evaluate_report COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_evaluate.sh
           $<TARGET_FILE:dfq-evaluate> full ${CMAKE_BINARY_DIR}/evaluate-report)
  set_tests_properties(evaluate_report PROPERTIES LABELS slow TIMEOUT 1800)
endif()
# Issue 9: every allocation of the main library paths fails once: DFQ_ERR_NOMEM, no leak.
dfq_add_test(test_alloc_failures SOURCES test_alloc_failures.c TIMEOUT 900)
# Issue 8: the labyrinth screen's picture and the screen-filming emulation (unit tests), the
# camera daemon on a video file recorded from dfq-render, on a GStreamer test
# source and on bad sources; the screen and the camera on Xvfb (ximagesrc).
dfq_add_test(test_screen SOURCES test_screen.c)
dfq_add_test(test_optics SOURCES test_optics.c)
if(TARGET dfq_camera_parts)
  # the camera's option table: its own value forms, refusals, a config file read back
  dfq_add_test(test_camera_options SOURCES test_camera_options.c LIBS dfq_camera_parts)
endif()
if(TARGET dfq-camera)
  enable_language(CXX) # the tests link dfq_capture (OpenCV)
  dfq_add_test(test_camera_daemon SOURCES test_camera_daemon.c camera_client.c bus_wait.c child.c
               LIBS dfq_daemon_common dfq_capture LABELS integration NETNS TIMEOUT 180)
  target_compile_definitions(test_camera_daemon PRIVATE
    DFQ_CAMERA_BIN="$<TARGET_FILE:dfq-camera>" DFQ_RENDER_BIN="$<TARGET_FILE:dfq-render>")
  add_dependencies(test_camera_daemon dfq-camera dfq-render)
endif()
if(TARGET dfq-camera AND TARGET dfq-screen)
  dfq_add_test(test_screen_camera SOURCES test_screen_camera.c camera_client.c bus_wait.c child.c
               LIBS dfq_daemon_common LABELS integration NETNS TIMEOUT 180)
  target_compile_definitions(test_screen_camera PRIVATE
    DFQ_CAMERA_BIN="$<TARGET_FILE:dfq-camera>" DFQ_SCREEN_BIN="$<TARGET_FILE:dfq-screen>"
    DFQ_FLOOD_BIN="$<TARGET_FILE:dfq-flood>" DFQ_PROBE_BIN="$<TARGET_FILE:dfq-probe>")
  add_dependencies(test_screen_camera dfq-camera dfq-screen dfq-flood dfq-probe)
endif()
if(TARGET dfq-camera AND TARGET dfq-screen)
  # Issue 16: every kind of malformed datagram on every channel, all five daemons on one bus.
  add_test(NAME daemons_probe COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns
           ${CMAKE_CURRENT_SOURCE_DIR}/test_daemons.sh probe ${CMAKE_BINARY_DIR})
  set_tests_properties(daemons_probe PROPERTIES LABELS integration TIMEOUT 300 ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-camera.supp")
endif()
if(TARGET dfq-camera AND TARGET dfq-screen AND TARGET dfq-camera-report)
  # the whole experiment briefly, in process and through the daemons (tools/dfq-camera-run)
  add_test(NAME test_camera_run COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_camera_run.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(test_camera_run PROPERTIES LABELS integration TIMEOUT 600)
  add_test(NAME launchers_camera COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_launchers.sh camera ${CMAKE_BINARY_DIR})
  set_tests_properties(launchers_camera PROPERTIES LABELS integration TIMEOUT 300)
  # dfq-camera-run's refusals (a folder holding a run, a missing parent, bad options): before
  # anything starts, so no X display and no network
  add_test(NAME launchers_camera_refuse COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_launchers.sh camera_refuse
           ${CMAKE_BINARY_DIR})
  set_tests_properties(launchers_camera_refuse PROPERTIES LABELS integration TIMEOUT 120)
endif()
# Issue 21: the Python examples (LCM's Python bindings): a live run, its log, a status request.
if(TARGET dfq_lcmtypes_python AND TARGET dfq-agent)
  add_test(NAME python_examples COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns
           ${CMAKE_CURRENT_SOURCE_DIR}/test_examples.sh ${CMAKE_BINARY_DIR} ${DFQ_LCM_PYTHON_EXE})
  set_tests_properties(python_examples PROPERTIES LABELS integration TIMEOUT 120 ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
endif()
# Issue 17: the Gymnasium world (MountainCar-v0) played by a C agent through the daemons' views.
if(TARGET dfq_proto AND DFQ_LCM_PYTHON_EXE)
  add_executable(task_probe task_probe.c)
  target_link_libraries(task_probe PRIVATE dfq_proto)
  add_test(NAME gym_world COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns
           ${CMAKE_CURRENT_SOURCE_DIR}/test_gym_world.sh ${CMAKE_BINARY_DIR} ${DFQ_LCM_PYTHON_EXE})
  set_tests_properties(gym_world PROPERTIES LABELS integration TIMEOUT 120)
  # Issue 17: DFQ on MountainCar-v0 through the daemons (test_daemons.sh gym).
  if(TARGET dfq-trainer AND TARGET dfq-agent)
    add_test(NAME daemons_gym COMMAND ${PROJECT_SOURCE_DIR}/tools/dfq-netns
             ${CMAKE_CURRENT_SOURCE_DIR}/test_daemons.sh gym ${CMAKE_BINARY_DIR})
    set_tests_properties(daemons_gym PROPERTIES LABELS integration TIMEOUT 120 ENVIRONMENT
      "DFQ_PYTHON=${DFQ_LCM_PYTHON_EXE};LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
  endif()
endif()
# Issue 21: lcm-spy's type lookup with dfq_lcmtypes.jar decodes every channel of a live run.
if(TARGET dfq_lcmtypes_java AND TARGET dfq-agent)
  get_target_property(dfq_jar dfq_lcmtypes_java JAR_FILE)
  add_test(NAME lcm_spy_types COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_lcm_spy_types.sh
           ${CMAKE_BINARY_DIR} ${Java_JAVA_EXECUTABLE} ${LCM_JAR} ${dfq_jar} ${DFQ_LCM_PYTHON_EXE})
  set_tests_properties(lcm_spy_types PROPERTIES LABELS integration TIMEOUT 120 ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-osmesa.supp")
endif()
# Issue 21: a model file written on x86-64 loads and gives the same codes on every target (run
# under qemu-user by tools/cross-test); make_portable_codes wrote the x86-64 codes it compares.
dfq_add_test(test_portable SOURCES test_portable.c portable_fixture.c)
add_executable(make_portable_codes make_portable_codes.c portable_fixture.c)
target_link_libraries(make_portable_codes PRIVATE dfq)
target_include_directories(make_portable_codes PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
# Issue 9: the defects fuzzing found, one test each (their inputs are in fuzz/corpus too).
dfq_add_test(test_fuzz_regressions SOURCES test_fuzz_regressions.c)
if(TARGET dfq_proto)
  dfq_add_test(test_daemon_regressions SOURCES test_daemon_regressions.c
               LIBS dfq_world_server dfq_daemon_common dfq_proto)
endif()
# Sanitizer builds: the third-party leaks of the processes the camera tests start.
foreach(t test_camera_daemon test_screen_camera test_camera_run launchers_camera launchers_camera_refuse)
  if(TEST ${t})
    set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT
                 "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-camera.supp")
  endif()
endforeach()
# Issue 21: every program of cmake/dfq_install.cmake's registry answers --version and --help.
get_property(programs GLOBAL PROPERTY DFQ_PROGRAMS)
get_property(scripts GLOBAL PROPERTY DFQ_SCRIPTS)
set(program_files ${scripts})
foreach(p ${programs})
  list(APPEND program_files $<TARGET_FILE:${p}>)
endforeach()
if(program_files) # none with -DDFQ_BUILD_PROGRAMS=OFF
  add_test(NAME programs_version
           COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_version.sh ${PROJECT_VERSION} ${program_files})
  set_tests_properties(programs_version PROPERTIES LABELS unit TIMEOUT 120 ENVIRONMENT
    "LSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan-camera.supp") # Mesa, GLib
endif()
# Issue 21: the build installed into a prefix, and examples/consumer built against it with
# find_package(dfq) and with pkg-config; its codes must be those of the same source built here.
# Not under ASan: the installed libdfq.so carries the ASan runtime, which must load first.
if(TARGET dfq-experiment AND NOT DFQ_ASAN)
  add_executable(dfq-consumer-intree ${PROJECT_SOURCE_DIR}/examples/consumer/consumer.c)
  target_link_libraries(dfq-consumer-intree PRIVATE dfq)
  add_test(NAME install_consumer COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_install.sh ${CMAKE_COMMAND}
           ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR} ${PROJECT_VERSION} $<TARGET_FILE:dfq-consumer-intree>)
  set_tests_properties(install_consumer PROPERTIES LABELS integration TIMEOUT 300)
endif()
# Issue 21: the library alone (-DBUILD_TESTING=OFF -DDFQ_BUILD_PROGRAMS=OFF) and as a
# subproject of a parent that sets no build type (two builds of the library: about 40 s).
# Host builds only: in a cross build it would build for the host again.
if(NOT CMAKE_CROSSCOMPILING)
  add_test(NAME lib_alone COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_lib_alone.sh ${CMAKE_COMMAND}
           ${CMAKE_GENERATOR} ${PROJECT_SOURCE_DIR})
  set_tests_properties(lib_alone PROPERTIES LABELS integration TIMEOUT 300)
endif()
# Issue 21: the Debian package built (cpack -G DEB), installed with apt-get, the main job run
# from /usr/bin (20 episodes), removed. Needs root; label deb (.ci/run runs it: ctest -L deb).
if(TARGET dfq-run-report)
  add_test(NAME deb_package COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_deb.sh ${CMAKE_CPACK_COMMAND}
           ${CMAKE_BINARY_DIR} ${PROJECT_VERSION})
  set_tests_properties(deb_package PROPERTIES LABELS "deb;slow" TIMEOUT 900 SKIP_RETURN_CODE 77
                       RUN_SERIAL ON)
endif()
# Under qemu-user (cross builds: tools/cross-test, docs/embedded.md) these take over a minute of
# CPU each, so they are `slow` there: `tools/cross-test TARGET -L slow` runs them.
if(CMAKE_CROSSCOMPILING_EMULATOR)
  set_property(TEST test_kernel test_autoencoder test_loop test_geometry test_alloc_failures
               test_evaluate_tasknet APPEND PROPERTY LABELS slow)
endif()
# Issue 17: dfq-bench-truestate, FQI on the true state: usage, a short MountainCar run beats
# pushing right, the slot car's feature spaces of a perfect encoder, and (with .venv's
# Gymnasium) the C dynamics equal MountainCar-v0's.
if(TARGET dfq-bench-truestate)
  add_test(NAME bench_truestate COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_truestate.sh
           ${CMAKE_BINARY_DIR} ${DFQ_LCM_PYTHON_EXE})
  set_tests_properties(bench_truestate PROPERTIES LABELS bench TIMEOUT 60)
endif()
# dfq-bench-codes: usage, and what noise-free codes tell of the slot car's position and speed.
if(TARGET dfq-bench-codes)
  add_test(NAME bench_codes COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/test_bench_codes.sh ${CMAKE_BINARY_DIR})
  set_tests_properties(bench_codes PROPERTIES LABELS bench TIMEOUT 120)
endif()
