# Command-line tools: experiments, data sets, training, evaluation and plots.

# Shared by the tools and daemons, each its own library so that a program links only what it
# uses: dfq_cli (strict number parsing, --version, and run folders and output checks over
# libdfq; the daemons link only this), dfq_png
# (raw grey and RGB images through libpng: data sets, reconstructions, the camera's snapshot)
# and dfq_tooling (the figures, drawn with cairo, and the run reports built on them).
add_library(dfq_cli STATIC common/dfq_cli.c common/dfq_rundir.c common/dfq_options.c
            common/dfq_loop_options.c common/dfq_autoencoder_options.c common/dfq_replay.c
            common/dfq_train_meter.c)
target_include_directories(dfq_cli PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(dfq_cli PUBLIC dfq m) # dfq: dfq_version.h
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
add_library(dfq_png STATIC common/dfq_png.c)
target_include_directories(dfq_png PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(dfq_png PUBLIC PkgConfig::PNG)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo cairo-svg)
add_library(dfq_tooling STATIC common/dfq_plot.c common/dfq_plot_lines.c common/dfq_plot_scatter.c
            common/dfq_plot_maps.c common/dfq_report.c common/dfq_report_states.c common/dfq_camsim.c
            common/dfq_camsim_options.c)
target_include_directories(dfq_tooling PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(dfq_tooling PUBLIC dfq dfq_cli PkgConfig::CAIRO m)

# The launcher scripts, installed beside the programs; tools/dfq-layout.sh tells them where the
# programs are, in a build tree or installed (docs/install.md).
dfq_script(dfq-run dfq-combine dfq-netns dfq-hosts dfq-soak dfq-camera-run)
dfq_script(train-autoencoder dfq-spy-screenshot NOINSTALL) # source tree only (build/, runs/, docs/)

# dfq-dataset: perfect sampling of noisy observations into an LCM log (issue 4).
if(TARGET dfq_daemon_common)
  add_executable(dfq-dataset dfq_dataset.c)
  target_link_libraries(dfq-dataset PRIVATE dfq_daemon_common dfq_cli dfq_png)
  dfq_program(dfq-dataset)
  # dfq-train-ae: trains an autoencoder on the observations of an LCM log (issue 2).
  add_executable(dfq-train-ae dfq_train_ae.c)
  target_link_libraries(dfq-train-ae PRIVATE dfq_daemon_common dfq_cli dfq_png)
  dfq_program(dfq-train-ae)
endif()

# dfq-experiment: the DFQ grid-world experiment in one process (issues 5, 6), with the
# reference renderer's images or the camera experiment's (issue 8: --sensor camera, the
# labyrinth screen's picture through the screen-filming emulation, lib/dfq_screen, lib/dfq_optics).
add_executable(dfq-experiment dfq_experiment.c)
target_link_libraries(dfq-experiment PRIVATE dfq_tooling)
dfq_program(dfq-experiment)

# dfq-plot: learning curves, line plots, scatter plots, heat maps and image grids (PNG + SVG).
add_executable(dfq-plot dfq_plot_main.c)
target_link_libraries(dfq-plot PRIVATE dfq_tooling)
dfq_program(dfq-plot)

# dfq-run-report: the pictures and summary of a run folder of the daemons (issue 6).
if(TARGET dfq_proto)
  add_executable(dfq-run-report dfq_run_report.c)
  target_link_libraries(dfq-run-report PRIVATE dfq_proto dfq_tooling)
  dfq_program(dfq-run-report)
endif()

# dfq-evaluate: the paper's section V as one report (issue 7). Its PCA goes through OpenCV's
# cv::PCA, the project's only C++ (dfq_evaluate_pca.cpp); without OpenCV it is not built.
find_package(OpenCV QUIET COMPONENTS core)
if(OpenCV_FOUND)
  enable_language(CXX)
  dfq_opencv_library(dfq_evaluate_pca dfq_evaluate_pca.cpp)
  add_executable(dfq-evaluate dfq_evaluate.c dfq_evaluate_options.c dfq_evaluate_data.c
    dfq_evaluate_ae.c dfq_evaluate_tasks.c dfq_evaluate_criteria.c dfq_evaluate_figures.c
    dfq_evaluate_report.c)
  target_link_libraries(dfq-evaluate PRIVATE dfq_tooling dfq_evaluate_pca)
  set_target_properties(dfq-evaluate PROPERTIES LINKER_LANGUAGE CXX)
  dfq_program(dfq-evaluate)
else()
  message(WARNING "OpenCV not found (tools/install-deps installs it): dfq-evaluate is not built")
endif()

if(TARGET dfq_daemon_common)
  # dfq-camera-report: pictures and summary of a camera run through the daemons (issue 8).
  add_executable(dfq-camera-report dfq_camera_report.c)
  target_link_libraries(dfq-camera-report PRIVATE dfq_daemon_common dfq_tooling)
  dfq_program(dfq-camera-report)
endif()
if(TARGET dfq_capture)
  # dfq-video: observations of an LCM log as a video file, through OpenCV (issue 8).
  enable_language(CXX) # it links dfq_capture
  add_executable(dfq-video dfq_video.c)
  target_link_libraries(dfq-video PRIVATE dfq_daemon_common dfq_cli dfq_capture)
  set_target_properties(dfq-video PROPERTIES LINKER_LANGUAGE CXX)
  dfq_program(dfq-video)
endif()

# The programs the launchers (tools/dfq-run, dfq-soak) start that are not built here, as found
# now: the lcm-logger of the LCM the daemons link (its prefix first), not whichever is first on
# PATH at run time (a Python wrapper of that name does not stop on SIGINT).
if(DFQ_BUILD_SYSTEM)
  find_program(DFQ_LCM_LOGGER lcm-logger HINTS ${LCM_PREFIX}/bin NO_DEFAULT_PATH)
  find_program(DFQ_LCM_LOGGER lcm-logger)
  if(NOT DFQ_LCM_LOGGER)
    message(WARNING "lcm-logger not found (tools/install-deps installs it): tools/dfq-run cannot record the bus")
    set(DFQ_LCM_LOGGER "")
  endif()
  file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/dfq-programs.sh CONTENT
       "# Written by CMake (tools/CMakeLists.txt): programs of the launchers, as configured.\nlcm_logger='${DFQ_LCM_LOGGER}'\n")
endif()
