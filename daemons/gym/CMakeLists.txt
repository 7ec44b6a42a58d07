# dfq-gym-world: the Gymnasium world (Python, LCM's Python bindings); installed beside the
# other programs, its version read from share/dfq/version (cmake/dfq_package.cmake).
if(DFQ_INSTALL)
  install(PROGRAMS dfq_gym_world.py DESTINATION ${CMAKE_INSTALL_BINDIR} RENAME dfq-gym-world)
endif()
