/* daemon_peer.c: the test's side of the bus to a daemon under test (daemon_peer.h). */
#include "daemon_peer.h"

#include <check.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "bus_wait.h"
#include "child.h"
#include "dfq_channels.h"
#include "dfq_proto.h"
#include "dfq_task.h"
#include "lcmtypes/dfq_status_request_t.h"

static void on_status(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bus *b = user;
    dfq_status_t m;
    if (dfq_status_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    if (m.daemon && b->daemon && strcmp(m.daemon, b->daemon) == 0) {
        b->st = m;
        snprintf(b->detail, sizeof b->detail, "%s", m.detail ? m.detail : "");
        b->st.daemon = NULL;
        b->st.detail = NULL;
        b->n_status++;
    }
    dfq_status_t_decode_cleanup(&m);
}

int wait_count(bus *b, const int *counter, int before, int timeout_ms)
{
    return bus_wait_count(b->lcm, counter, before, timeout_ms);
}

void drain(bus *b, int ms)
{
    bus_wait_drain(b->lcm, ms);
}

void fresh_status(bus *b)
{
    int64_t id = ++b->next_request;
    dfq_status_request_t q = {0, (char *)b->daemon, id};
    ck_assert_int_eq(dfq_status_request_t_publish(b->lcm, DFQ_CHANNEL_STATUS_REQUEST, &q), 0);
    for (int k = 0; k < 200; k++) {
        int before = b->n_status;
        ck_assert_msg(wait_count(b, &b->n_status, before, 3000) == 0, "no status from dfq-%s", b->daemon);
        if (b->st.request_id == id)
            return;
    }
    ck_abort_msg("no answer to status request %lld", (long long)id);
}

bus *open_bus(const char *daemon)
{
    static bus b;
    memset(&b, 0, sizeof b);
    b.daemon = daemon;
    b.lcm = lcm_create(NULL);
    ck_assert_ptr_nonnull(b.lcm);
    lcm_subscribe(b.lcm, DFQ_CHANNEL_STATUS, on_status, &b);
    return &b;
}

pid_t running = 0;

void kill_daemon(void)
{
    if (running > 0) {
        kill(running, SIGKILL);
        waitpid(running, NULL, 0);
    }
    running = 0;
}

/* A status_request_t whose string length is negative: lcm-gen's decoder would memcpy
 * (size_t)-16 bytes (found by fuzzing, issue 9). */
void publish_poisoned_status_request(bus *b)
{
    uint8_t buf[40];
    memset(buf, 'x', sizeof buf);
    int64_t hash = __dfq_status_request_t_get_hash();
    for (int i = 0; i < 8; i++)
        buf[i] = (uint8_t)((uint64_t)hash >> (56 - 8 * i));
    memset(buf + 8, 0, 8);                      /* utime */
    buf[16] = buf[17] = buf[18] = 0xff, buf[19] = 0xf0; /* string length -16 */
    ck_assert_int_eq(lcm_publish(b->lcm, DFQ_CHANNEL_STATUS_REQUEST, buf, sizeof buf), 0);
}

void stop(bus *b, pid_t pid, const char *name)
{
    lcm_destroy(b->lcm);
    ck_assert_int_eq(kill(pid, SIGTERM), 0);
    int st;
    ck_assert_int_eq(waitpid(pid, &st, 0), pid);
    running = 0;
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 0, "%s did not exit cleanly (status %d)", name, st);
}

pid_t spawn(const char *bin, char *const argv[])
{
    pid_t pid = child_spawn(bin, argv, NULL);
    ck_assert_int_gt(pid, 0);
    running = pid;
    return pid;
}

void publish_task(bus *b, const char *world, int width, int height, void (*forge)(dfq_task2_t *))
{
    static dfq_proto_task_message m;
    ck_assert_int_eq(dfq_proto_task_describe(&m, dfq_task_maze(), width, height, world), 0);
    if (forge)
        forge(&m.msg);
    ck_assert_int_eq(dfq_task2_t_publish(b->lcm, DFQ_CHANNEL_TASK, &m.msg), 0);
}

void check_usage_error(const char *bin, const char *args)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "'%s' %s > /dev/null 2>&1", bin, args);
    int st = system(cmd);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 2, "'%s' exited %d, want 2", cmd, st);
}

void check_help_mentions(const char *bin, const char *word)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "'%s' --help | grep -q -- '%s'", bin, word);
    ck_assert_int_eq(system(cmd), 0);
}
