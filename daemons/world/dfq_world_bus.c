/* dfq_world_bus.c: the bus side of the world daemons (dfq_world_bus.h). */
#include "dfq_world_bus.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "dfq_channels.h"
#include "dfq_error.h"
#include "lcmtypes/dfq_drawn_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_task2_t.h"

/* The position's fields into an observation_t or a drawn_t (the same names in both). */
#define COPY_POSITION(m, p)                                \
    do {                                                   \
        (m).episode = (p)->episode;                        \
        (m).step = (p)->step;                              \
        (m).last_action = (int8_t)(p)->last_action;        \
        (m).reward = (p)->reward;                          \
        (m).terminal = (int8_t)(p)->terminal;              \
        (m).timeout = (int8_t)(p)->timeout;                \
        (m).has_true_state = (int8_t)(p)->has_true_state;  \
        (m).true_x = (p)->true_x;                          \
        (m).true_y = (p)->true_y;                          \
    } while (0)

void dfq_world_bus_on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    dfq_world_bus *b = user;
    int64_t id;
    if (dfq_daemon_status_request_for(&b->ctr, b->name, rbuf, channel, &id))
        dfq_world_bus_publish_status(b, id);
}

int dfq_world_bus_open(dfq_world_bus *b, const char *name, const char *program, const char *url,
                       double status_interval_s, dfq_world_bus_status_fn status, void *user)
{
    memset(b, 0, sizeof *b);
    b->name = name;
    b->program = program;
    b->status = status;
    b->status_user = user;
    b->status_interval_us = (int64_t)(status_interval_s * 1e6);
    dfq_daemon_counters_init(&b->ctr);
    if (dfq_daemon_install_signals() != 0) {
        fprintf(stderr, "%s: cannot install signal handlers\n", program);
        return 1;
    }
    b->lcm = lcm_create(url);
    if (!b->lcm) {
        fprintf(stderr, "%s: cannot create the LCM instance (check --lcm-url)\n", program);
        return 1;
    }
    if (dfq_world_bus_subscribe(b, DFQ_CHANNEL_STATUS_REQUEST, dfq_world_bus_on_status_request, b) != 0) {
        lcm_destroy(b->lcm);
        b->lcm = NULL;
        return 1;
    }
    return 0;
}

int dfq_world_bus_subscribe(dfq_world_bus *b, const char *channel, lcm_msg_handler_t handler, void *user)
{
    lcm_subscription_t *s =
        b->num_subs < DFQ_WORLD_BUS_MAX_SUBSCRIPTIONS ? lcm_subscribe(b->lcm, channel, handler, user) : NULL;
    if (!s) {
        fprintf(stderr, "%s: cannot subscribe to %s\n", b->program, channel);
        return -1;
    }
    lcm_subscription_set_queue_capacity(s, DFQ_DAEMON_QUEUE_CAPACITY);
    b->subs[b->num_subs++] = s;
    return 0;
}

int dfq_world_bus_announce(dfq_world_bus *b, const dfq_task *task, int width, int height, const char *world)
{
    int rc = dfq_proto_task_describe(&b->task, task, width, height, world);
    if (rc) {
        fprintf(stderr, "%s: cannot announce the %s task: %s\n", b->program, task->name, dfq_strerror(rc));
        return 1;
    }
    b->has_task = 1;
    dfq_world_bus_publish_task(b);
    return 0;
}

void dfq_world_bus_publish_task(dfq_world_bus *b)
{
    if (!b->has_task)
        return;
    b->task.msg.utime = dfq_daemon_utime_now();
    if (dfq_task2_t_publish(b->lcm, DFQ_CHANNEL_TASK, &b->task.msg) == 0)
        b->ctr.published++;
    else
        fprintf(stderr, "%s: publishing the task failed\n", b->program);
}

void dfq_world_bus_publish_status(dfq_world_bus *b, int64_t request_id)
{
    int64_t episode = 0;
    int32_t step = 0;
    b->detail[0] = 0;
    if (b->status)
        b->status(b->status_user, b->detail, sizeof b->detail, &episode, &step);
    dfq_status_t st;
    dfq_daemon_fill_status(&b->ctr, b->name, b->detail, episode, step, &st);
    st.request_id = request_id;
    if (dfq_status_t_publish(b->lcm, DFQ_CHANNEL_STATUS, &st) == 0)
        b->ctr.published++;
}

int64_t dfq_world_bus_heartbeat(dfq_world_bus *b, int due)
{
    int64_t now = dfq_daemon_monotonic_us();
    if (due || now + DFQ_WORLD_BUS_HEARTBEAT_SLACK_US >= b->next_status_us) {
        dfq_world_bus_publish_task(b);
        dfq_world_bus_publish_status(b, 0);
        b->next_status_us = now + b->status_interval_us;
    }
    return b->next_status_us - now;
}

int dfq_world_bus_publish_observation(dfq_world_bus *b, const dfq_world_position *p, int64_t utime,
                                      const uint8_t *pixels, int width, int height, double noise_sigma,
                                      int pixels_per_metre)
{
    dfq_observation_t obs;
    memset(&obs, 0, sizeof obs);
    obs.utime = utime;
    COPY_POSITION(obs, p);
    obs.width = width;
    obs.height = height;
    obs.num_pixels = width * height;
    obs.pixels = (uint8_t *)pixels;
    obs.noise_sigma = noise_sigma;
    obs.pixels_per_metre = pixels_per_metre;
    if (dfq_observation_t_publish(b->lcm, DFQ_CHANNEL_OBSERVATION, &obs) != 0) {
        fprintf(stderr, "%s: publishing an observation failed\n", b->program);
        return DFQ_ERR_LCM;
    }
    b->ctr.published++;
    return 0;
}

void dfq_world_bus_publish_drawn(dfq_world_bus *b, const dfq_world_position *p, int64_t frame, int width, int height,
                                 int pixels_per_metre)
{
    dfq_drawn_t m;
    memset(&m, 0, sizeof m);
    m.utime = dfq_daemon_utime_now();
    m.frame = frame;
    COPY_POSITION(m, p);
    m.screen_width = width;
    m.screen_height = height;
    m.pixels_per_metre = pixels_per_metre;
    if (dfq_drawn_t_publish(b->lcm, DFQ_CHANNEL_DRAWN, &m) == 0)
        b->ctr.published++;
    else
        fprintf(stderr, "%s: publishing a drawn signal failed\n", b->program);
}

void dfq_world_bus_close(dfq_world_bus *b, const char *extra)
{
    if (!b->lcm)
        return;
    for (int k = 0; k < b->num_subs; k++)
        lcm_unsubscribe(b->lcm, b->subs[k]);
    b->num_subs = 0;
    const dfq_daemon_counters *c = &b->ctr;
    fprintf(stderr,
            "%s: stopping: %" PRId64 " received, %" PRId64 " published, dropped %" PRId64 " malformed, %" PRId64
            " oversized, %" PRId64 " out of sequence, %" PRId64 " unknown%s%s\n",
            b->program, c->received, c->published, c->dropped_malformed, c->dropped_oversized,
            c->dropped_out_of_sequence, c->unknown, extra ? "; " : "", extra ? extra : "");
    lcm_destroy(b->lcm);
    b->lcm = NULL;
}
