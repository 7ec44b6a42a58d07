# Daemons: long-running LCM processes (render, camera, agent, trainer).
