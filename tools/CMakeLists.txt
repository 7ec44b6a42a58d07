# Command-line tools: experiments, data sets, training, evaluation and plots.

# Shared by the tools (and daemons that write pictures): PNG output and plotting.
pkg_check_modules(PNG REQUIRED IMPORTED_TARGET libpng)
file(GLOB DFQ_TOOLING_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/common/*.c)
add_library(dfq_tooling STATIC ${DFQ_TOOLING_SOURCES})
target_include_directories(dfq_tooling PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/common)
target_link_libraries(dfq_tooling PUBLIC dfq PkgConfig::PNG m)
