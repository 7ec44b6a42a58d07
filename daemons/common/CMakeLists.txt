# dfq_daemon_common: code shared by the daemons and the LCM tools: the off-screen renderer
# (dfq_gl_render, back ends OSMesa and EGL), the daemon helpers (signals, loop, screening and
# counters -> status_t) and LCM logs of observations. The world server is daemons/world.
#
# DFQ_GL_BACKEND chooses the renderer's back ends (docs/render.md): `auto` builds each one
# whose library is found (OSMesa then stays the run-time default; none found is an error),
# `osmesa` or `egl` builds that one only, `both` requires both. Among those built, the
# environment variable DFQ_GL=osmesa|egl chooses at run time.
set(DFQ_GL_BACKEND auto CACHE STRING "Renderer back ends: auto, osmesa, egl or both")
set_property(CACHE DFQ_GL_BACKEND PROPERTY STRINGS auto osmesa egl both)
if(NOT DFQ_GL_BACKEND MATCHES "^(auto|osmesa|egl|both)$")
  message(FATAL_ERROR "DFQ_GL_BACKEND must be auto, osmesa, egl or both, not '${DFQ_GL_BACKEND}'")
endif()
set(gl_sources dfq_gl_render.c)
set(gl_libs "")
set(gl_defs "")
set(gl_built "")
set(req REQUIRED)
if(DFQ_GL_BACKEND STREQUAL "auto")
  set(req "")
endif()
# One pkg-config module per back end, of its own name; the EGL back end needs libEGL only
# (the GL functions are loaded with eglGetProcAddress, dfq_gl_backend.h).
foreach(be osmesa egl)
  if(DFQ_GL_BACKEND MATCHES "^(auto|both|${be})$")
    string(TOUPPER ${be} BE)
    pkg_check_modules(GL_${BE} ${req} IMPORTED_TARGET GLOBAL ${be})
    if(GL_${BE}_FOUND)
      list(APPEND gl_sources dfq_gl_${be}.c)
      list(APPEND gl_libs PkgConfig::GL_${BE})
      list(APPEND gl_defs DFQ_GL_HAVE_${BE})
      list(APPEND gl_built ${be})
    endif()
  endif()
endforeach()
if(NOT gl_built)
  message(FATAL_ERROR "DFQ_GL_BACKEND=auto: neither OSMesa nor EGL found (tools/install-deps)")
endif()
message(STATUS "Renderer back ends: ${gl_built}")
add_library(dfq_daemon_common STATIC dfq_daemon.c dfq_obslog.c ${gl_sources})
target_include_directories(dfq_daemon_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(dfq_daemon_common PRIVATE ${gl_defs})
# the back ends built, for the tests that compare them (tests/CMakeLists.txt)
set_property(TARGET dfq_daemon_common PROPERTY DFQ_GL_BACKENDS "${gl_built}")
target_link_libraries(dfq_daemon_common PUBLIC dfq dfq_lcmtypes dfq_proto PkgConfig::LCM ${gl_libs}
                      Threads::Threads m)
