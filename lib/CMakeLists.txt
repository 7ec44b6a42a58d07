# libdfq: the dependency-free numerical core (libc, libm, pthreads only).
file(GLOB DFQ_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
add_library(dfq STATIC ${DFQ_LIB_SOURCES})
target_include_directories(dfq PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(dfq PUBLIC Threads::Threads m)
set_target_properties(dfq PROPERTIES POSITION_INDEPENDENT_CODE ON)
