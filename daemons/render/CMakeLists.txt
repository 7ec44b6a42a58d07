# dfq-render: the render daemon (the simulated world, rendered off-screen, OSMesa or EGL).
add_executable(dfq-render dfq_render.c)
target_link_libraries(dfq-render PRIVATE dfq_world_server dfq_cli)
dfq_program(dfq-render)
