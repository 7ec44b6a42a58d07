/* dfq_world_bus.h: the bus side of every daemon that serves the world to the agent
 * (dfq-render, dfq-screen, dfq-camera), written once: the LCM instance and its
 * subscriptions (queue capacity DFQ_DAEMON_QUEUE_CAPACITY; every handler screens and counts
 * through dfq_daemon_accept and decodes through the views of daemons/protocol), the status
 * heartbeat and the answer to status requests, the publication of observation_t and drawn_t
 * from one description of the world's position, the announcement of the task served
 * (task2_t on DFQ_TASK: once when announced and with every heartbeat), and the line every one
 * of them prints when it stops. The world itself (episodes, requests) is dfq_world_server.h. */
#ifndef DFQ_WORLD_BUS_H
#define DFQ_WORLD_BUS_H

#include <stddef.h>
#include <stdint.h>

#include <lcm/lcm.h>

#include "dfq_daemon.h"
#include "dfq_proto.h"
#include "dfq_task.h"

#define DFQ_WORLD_BUS_MAX_SUBSCRIPTIONS 8

/* Where the world is: what observation_t and drawn_t say besides their image or frame. */
typedef struct dfq_world_position {
    int64_t episode;
    int32_t step;
    int last_action; /* -1 at an episode start */
    double reward;   /* of the step that led here */
    int terminal, timeout;
    int has_true_state;
    double true_x, true_y;
} dfq_world_position;

/* The status of a daemon: its detail text (at most n bytes with the NUL) and its position
 * (episode, step) for status_t. */
typedef void (*dfq_world_bus_status_fn)(void *user, char *detail, size_t n, int64_t *episode, int32_t *step);

typedef struct dfq_world_bus {
    const char *name;    /* the daemon's name in status_t and logs: "render" */
    const char *program; /* its program: "dfq-render" */
    lcm_t *lcm;
    dfq_daemon_counters ctr;
    int64_t status_interval_us, next_status_us;
    dfq_world_bus_status_fn status;
    void *status_user;
    lcm_subscription_t *subs[DFQ_WORLD_BUS_MAX_SUBSCRIPTIONS];
    int num_subs;
    char detail[512];
    int has_task; /* dfq_world_bus_announce succeeded: task goes out with every heartbeat */
    dfq_proto_task_message task;
} dfq_world_bus;

/* Creates the LCM instance (url NULL: LCM's default), installs the signal handlers, starts
 * the counters and subscribes DFQ_STATUS_REQUEST, answered with status(). Returns 0, or 1
 * with a message "PROGRAM: ..." on stderr (and nothing left to close). */
int dfq_world_bus_open(dfq_world_bus *b, const char *name, const char *program, const char *url,
                       double status_interval_s, dfq_world_bus_status_fn status, void *user);
/* The handler of DFQ_STATUS_REQUEST (user: the bus): answers a request for this daemon. */
void dfq_world_bus_on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
/* Subscribes handler to channel with the daemons' queue capacity. 0, or -1 with a message. */
int dfq_world_bus_subscribe(dfq_world_bus *b, const char *channel, lcm_msg_handler_t handler, void *user);

/* Announces `task` seen in width x height images, served by world `world` (which must live
 * as long as the bus): builds its task2_t (dfq_proto_task_describe), publishes it now and
 * with every heartbeat after. 0, or 1 with a message (a task the message cannot carry). */
int dfq_world_bus_announce(dfq_world_bus *b, const dfq_task *task, int width, int height, const char *world);
/* Publishes the task2_t announced (nothing before dfq_world_bus_announce) and counts it. */
void dfq_world_bus_publish_task(dfq_world_bus *b);

/* Publishes a status_t (request_id 0: a heartbeat) and counts it. */
void dfq_world_bus_publish_status(dfq_world_bus *b, int64_t request_id);
/* The heartbeat: publishes the task announced and the status if `due` or its interval has passed since the last
 * one (less DFQ_WORLD_BUS_HEARTBEAT_SLACK_US, so that a loop woken once per interval does
 * not miss every second one by a few microseconds); returns the microseconds until the
 * next is due. */
#define DFQ_WORLD_BUS_HEARTBEAT_SLACK_US 5000
int64_t dfq_world_bus_heartbeat(dfq_world_bus *b, int due);

/* Publishes an observation_t of p with pixels [height][width] formed at utime (epoch
 * microseconds) with noise_sigma, at pixels_per_metre (0: not known). Counts it; a failure
 * is logged. Returns 0 or DFQ_ERR_LCM. */
int dfq_world_bus_publish_observation(dfq_world_bus *b, const dfq_world_position *p, int64_t utime,
                                      const uint8_t *pixels, int width, int height, double noise_sigma,
                                      int pixels_per_metre);
/* Publishes the drawn_t of p: drawing `frame`, a width x height picture at pixels_per_metre,
 * on screen now. Counts it; a failure is logged. */
void dfq_world_bus_publish_drawn(dfq_world_bus *b, const dfq_world_position *p, int64_t frame, int width, int height,
                                 int pixels_per_metre);

/* Unsubscribes, prints "PROGRAM: stopping: ... received, ... published, dropped ..." with
 * `extra` (may be NULL) appended, destroys the LCM instance. */
void dfq_world_bus_close(dfq_world_bus *b, const char *extra);

#endif
