# Daemons: long-running LCM processes (render, camera, agent, trainer).
add_subdirectory(common)
add_subdirectory(render)
