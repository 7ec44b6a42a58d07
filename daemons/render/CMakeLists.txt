# dfq-render: the world server (daemons/world) with the OpenGL renderer (OSMesa or EGL) as its sensor.
add_executable(dfq-render dfq_render.c)
target_link_libraries(dfq-render PRIVATE dfq_world_server dfq_cli)
dfq_program(dfq-render)
