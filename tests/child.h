/* child.h: the processes the daemon tests start (the camera tests, daemon_peer.c,
 * test_render_daemon.c, test_agent_inputs.c): started so that they die with the test, waited
 * for with a deadline, stopped with SIGTERM. */
#ifndef CHILD_H
#define CHILD_H

#include <sys/types.h>

/* fork + execvp(path, argv) (a path without a slash is looked up on PATH); the child gets
 * SIGTERM when the test dies, and its stderr goes to err_path (created or truncated) if not
 * NULL (exit status 126 if it cannot be opened, 127 if path cannot be run). The child's pid,
 * or -1 if fork failed. */
pid_t child_spawn(const char *path, char *const argv[], const char *err_path);
/* Waits for the child to exit by itself: its exit status (128 + the signal if one ended it),
 * or -1 after timeout_ms (then it is killed with SIGKILL and reaped). */
int child_wait_exit(pid_t pid, int timeout_ms);
/* SIGTERM, then child_wait_exit. */
int child_stop(pid_t pid, int timeout_ms);

#endif
