# Command-line tools: experiments, data sets, training, evaluation and plots.

# Shared by the tools (and daemons that write pictures): PNG output and plotting.
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
file(GLOB DFQ_TOOLING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.c)
add_library(dfq_tooling STATIC ${DFQ_TOOLING_SOURCES})
target_include_directories(dfq_tooling PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(dfq_tooling PUBLIC dfq PkgConfig::PNG m)

# dfq-dataset: perfect sampling of noisy observations into an LCM log (issue 4).
if(TARGET dfq_daemon_common)
  add_executable(dfq-dataset dfq_dataset.c)
  target_link_libraries(dfq-dataset PRIVATE dfq_daemon_common dfq_tooling)
  # dfq-train-ae: trains an autoencoder on the observations of an LCM log (issue 2).
  add_executable(dfq-train-ae dfq_train_ae.c)
  target_link_libraries(dfq-train-ae PRIVATE dfq_daemon_common dfq_tooling)
endif()

# dfq-experiment: the DFQ grid-world experiment in one process (issues 5, 6).
add_executable(dfq-experiment dfq_experiment.c)
target_link_libraries(dfq-experiment PRIVATE dfq_tooling)

# dfq-plot: learning curves, line plots, scatter plots, heat maps and image grids as PNG.
add_executable(dfq-plot dfq_plot_main.c)
target_link_libraries(dfq-plot PRIVATE dfq_tooling)
