# dfq_install.cmake: one registry of the project's programs. Every program and launcher script
# is declared once here, and from that list it is installed (unless NOINSTALL) and checked by
# the test programs_version (--version and --help of every one, tests/test_version.sh).
#
#   dfq_program(TARGET [NOINSTALL])    a C program built by this project
#   dfq_script(FILE... [NOINSTALL])    scripts of tools/, installed into bin/ (unless NOINSTALL)
set_property(GLOBAL PROPERTY DFQ_PROGRAMS "")
set_property(GLOBAL PROPERTY DFQ_SCRIPTS "")

function(dfq_program target)
  cmake_parse_arguments(P "NOINSTALL" "" "" ${ARGN})
  set_property(GLOBAL APPEND PROPERTY DFQ_PROGRAMS ${target})
  if(DFQ_INSTALL AND NOT P_NOINSTALL)
    install(TARGETS ${target} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
  endif()
endfunction()

function(dfq_script)
  cmake_parse_arguments(P "NOINSTALL" "" "" ${ARGN})
  foreach(f ${P_UNPARSED_ARGUMENTS})
    set_property(GLOBAL APPEND PROPERTY DFQ_SCRIPTS ${CMAKE_CURRENT_SOURCE_DIR}/${f})
    if(DFQ_INSTALL AND NOT P_NOINSTALL)
      install(PROGRAMS ${f} DESTINATION ${CMAKE_INSTALL_BINDIR})
    endif()
  endforeach()
endfunction()
