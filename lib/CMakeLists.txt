# libdfq: the dependency-free numerical core (libc, libm, pthreads only), built once as
# position-independent objects and linked both ways: `dfq` (static; what the programs and
# tests of this tree link) and `dfq_shared` (libdfq.so). Installed and exported as dfq::dfq
# (shared) and dfq::dfq_static; the same names exist as aliases for add_subdirectory users.
file(GLOB DFQ_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.c)
# The public headers, installed into include/dfq: everything but the kernels' and the
# approximator's and the loop's internals.
file(GLOB DFQ_PUBLIC_HEADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.h)
list(REMOVE_ITEM DFQ_PUBLIC_HEADERS ${CMAKE_CURRENT_SOURCE_DIR}/dfq_kernel.h
     ${CMAKE_CURRENT_SOURCE_DIR}/dfq_pool.h ${CMAKE_CURRENT_SOURCE_DIR}/dfq_approx_internal.h
     ${CMAKE_CURRENT_SOURCE_DIR}/dfq_loop_internal.h)
set(gen_dir ${CMAKE_CURRENT_BINARY_DIR}/include)
configure_file(dfq_version.h.in ${gen_dir}/dfq_version.h @ONLY)
list(APPEND DFQ_PUBLIC_HEADERS ${gen_dir}/dfq_version.h)

add_library(dfq_objects OBJECT ${DFQ_LIB_SOURCES})
target_include_directories(dfq_objects PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                           $<BUILD_INTERFACE:${gen_dir}>)
set_target_properties(dfq_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)

foreach(kind STATIC SHARED)
  set(t dfq)
  if(kind STREQUAL SHARED)
    set(t dfq_shared)
  endif()
  add_library(${t} ${kind} $<TARGET_OBJECTS:dfq_objects>)
  target_include_directories(${t} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                             $<BUILD_INTERFACE:${gen_dir}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/dfq>)
  target_link_libraries(${t} PUBLIC Threads::Threads m)
endforeach()
# SOVERSION major.minor: before 1.0 every minor version may change the ABI.
set_target_properties(dfq_shared PROPERTIES OUTPUT_NAME dfq EXPORT_NAME dfq
                      VERSION ${PROJECT_VERSION}
                      SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})
set_target_properties(dfq PROPERTIES EXPORT_NAME dfq_static)
add_library(dfq::dfq ALIAS dfq_shared)
add_library(dfq::dfq_static ALIAS dfq)

if(DFQ_INSTALL)
  install(TARGETS dfq dfq_shared EXPORT dfqTargets
          ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
  install(FILES ${DFQ_PUBLIC_HEADERS} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/dfq)
endif()
