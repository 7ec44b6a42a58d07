# dfq-screen: the labyrinth server (issue 8): the world server (daemons/world) drawing on an X
# display, drawn_t signals.
pkg_check_modules(X11 IMPORTED_TARGET x11)
if(X11_FOUND)
  add_executable(dfq-screen dfq_screen_main.c)
  target_link_libraries(dfq-screen PRIVATE dfq_world_server dfq_cli PkgConfig::X11)
  dfq_program(dfq-screen)
else()
  message(WARNING "Xlib not found (tools/install-deps installs libx11-dev): dfq-screen is not built")
endif()
