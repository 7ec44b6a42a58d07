/* child.c: the daemon tests' child processes (child.h). */
#include "child.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "bus_wait.h"

pid_t child_spawn(const char *path, char *const argv[], const char *err_path)
{
    pid_t pid = fork();
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGTERM); /* never outlive a failed test */
        if (err_path) {
            int fd = open(err_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
            if (fd < 0 || dup2(fd, 2) < 0)
                _exit(126);
            close(fd);
        }
        execvp(path, argv); /* a path without a slash: found on PATH */
        _exit(127);
    }
    return pid;
}

int child_wait_exit(pid_t pid, int timeout_ms)
{
    int64_t end = bus_wait_clock_us() + (int64_t)timeout_ms * 1000;
    int st;
    while (bus_wait_clock_us() < end) {
        pid_t r = waitpid(pid, &st, WNOHANG);
        if (r == pid)
            return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + (WIFSIGNALED(st) ? WTERMSIG(st) : 0);
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
    }
    kill(pid, SIGKILL);
    waitpid(pid, &st, 0);
    return -1;
}

int child_stop(pid_t pid, int timeout_ms)
{
    kill(pid, SIGTERM);
    return child_wait_exit(pid, timeout_ms);
}
