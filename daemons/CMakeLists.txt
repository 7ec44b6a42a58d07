# Daemons: long-running LCM processes (the world server's front ends render and screen,
# camera, agent, trainer; the Gymnasium world).
add_subdirectory(common)
add_subdirectory(world)
add_subdirectory(render)
add_subdirectory(screen)
add_subdirectory(camera)
add_subdirectory(protocol)
add_subdirectory(agent)
add_subdirectory(trainer)
add_subdirectory(gym)
