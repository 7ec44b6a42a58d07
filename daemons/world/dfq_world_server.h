/* dfq_world_server.h: the one world server of DFQ. It holds a task (lib/dfq_task.h: the
 * paper's maze, or any other) and serves it on the bus: episode_control_t starts an episode
 * (a random start or a given state), action_t takes a step, status_request_t is answered,
 * and every new state is handed to the front end that plugs in, which shows it: dfq-render
 * observes it through a sensor (dfq_sensor: the OpenGL renderer) and publishes the
 * observation_t; dfq-screen draws it on an X display and publishes drawn_t. Every message
 * from the bus is screened and counted (dfq_daemon_accept), decoded through the views of
 * daemons/protocol and judged against the task and the current episode; every refusal is
 * counted and logged as malformed or out of sequence, and the server keeps serving.
 *
 * Random numbers: the seed (config, or an episode_control_t with reseed) seeds a dfq_rng
 * `base`; random starts draw from dfq_rng_split(&base, 1) (the task's random_start), the
 * sensor's noise from dfq_rng_split(&base, 2) (noise_rng), a task's noisy dynamics from
 * dfq_rng_split(&base, 3) (the maze draws none). A world that begins at episode N > 1 (the
 * training world of a resumed run, config first_episode) takes as its base
 * dfq_rng_split(&base, 3 + N) instead, so that it does not repeat the starts, noise and
 * dynamics the run's first world drew from the same seed; an episode_control_t with reseed
 * seeds base itself, whatever the first episode. */
#ifndef DFQ_WORLD_SERVER_H
#define DFQ_WORLD_SERVER_H

#include <stddef.h>
#include <stdint.h>

#include <lcm/lcm.h>

#include "dfq_daemon.h"
#include "dfq_task.h"
#include "dfq_world_bus.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"

/* The largest episode_control_t and action_t a world server decodes (their encoded sizes:
 * control 42 bytes, action 21). */
#define DFQ_WORLD_SERVER_MAX_CONTROL_BYTES 256
#define DFQ_WORLD_SERVER_MAX_ACTION_BYTES 256

typedef struct dfq_world_server dfq_world_server;

/* What a front end plugs into the server. */
typedef struct dfq_world_front {
    /* Shows the current state (s->ep; s->running is 0 before the first episode): after an
     * episode start, after a step, and once before serving if show_at_start. 0, or a
     * DFQ_ERR_* that stops the server. */
    int (*present)(dfq_world_server *s, void *self);
    int show_at_start;
    /* The agent asked again for the step it already got (the same episode, the previous
     * step, the same action): shows it again. NULL: such an action is out of sequence. */
    int (*repeat)(dfq_world_server *s, void *self);
    /* The front's words for the status detail, the start and the stop lines. */
    void (*describe)(const dfq_world_server *s, void *self, char *buf, size_t n);
    /* Called about every tick_us (0: the status interval) while serving; may be NULL. */
    void (*tick)(dfq_world_server *s, void *self);
    int64_t tick_us;
    void *self;
} dfq_world_front;

typedef struct dfq_world_server_config {
    const char *name;    /* in status_t and logs: "render" */
    const char *program; /* "dfq-render" */
    const char *lcm_url; /* NULL: LCM's default */
    const dfq_task *task;
    uint64_t seed;
    double status_interval; /* seconds between status heartbeats */
    /* the task2_t announced on DFQ_TASK (dfq_world_bus_announce): the world's identity (NULL:
     * name) and the size of the images the agent gets; width 0: no announcement */
    const char *world;
    int width, height;
    /* seconds: a step's observation is shown no sooner than this after the previous one (a
       real robot's actuation and camera period, so that a simulated one takes real time; the
       results do not change); 0: at once */
    double step_period;
    /* the number of the first episode the world starts without a number from the agent (0 or
       1: a new run's world; N > 1: a resumed run's, which also draws from streams of its own,
       see above) */
    int64_t first_episode;
} dfq_world_server_config;

struct dfq_world_server {
    dfq_world_bus bus;
    const dfq_task *task;
    dfq_world_front front;
    dfq_rng start_rng, noise_rng, dynamics_rng;
    dfq_task_episode ep;
    int64_t episode; /* the current episode's number, 0 before the first */
    int running;     /* an episode has been started */
    int last_action; /* -1 at an episode start */
    double last_reward;
    int64_t step_period_us; /* the config's step_period */
    int64_t shown_us;       /* monotonic time the current state was shown */
};

/* Serves cfg's task with front until SIGINT/SIGTERM or a front end's error: opens the
 * server, prints "PROGRAM: serving ...", handles messages, closes it. Returns 0, or 1 after
 * a message (the bus could not be opened, LCM failed, the front end failed). */
int dfq_world_server_run(const dfq_world_server_config *cfg, const dfq_world_front *front);

/* The parts of run (also for the fuzz target): open initialises s (seed, no episode), opens
 * the bus, announces the task (cfg->width > 0), shows the start (show_at_start) and subscribes DFQ_EPISODE_CONTROL and
 * DFQ_ACTION to the two handlers; 0, or 1 with a message (nothing left open). close prints
 * the stop line and closes the bus. reset goes back to before the first episode with the
 * streams of `seed` and `first_episode` (0 or 1: a new world's; counters keep running). */
int dfq_world_server_open(dfq_world_server *s, const dfq_world_server_config *cfg, const dfq_world_front *front);
void dfq_world_server_close(dfq_world_server *s);
void dfq_world_server_reset(dfq_world_server *s, uint64_t seed, int64_t first_episode);
/* The subscription handlers (user: the dfq_world_server). */
void dfq_world_server_on_control(const lcm_recv_buf_t *rbuf, const char *channel, void *user);
void dfq_world_server_on_action(const lcm_recv_buf_t *rbuf, const char *channel, void *user);

/* Where the server's world is (for observation_t and drawn_t). */
void dfq_world_server_position(const dfq_world_server *s, dfq_world_position *p);

/* The front end of a sensor: observes the current state through sn (noise from
 * s->noise_rng) into pixels [sn->height][sn->width] and publishes it as the observation_t
 * of the current position at pixels_per_metre. 0 or the sensor's DFQ_ERR_*. */
int dfq_world_server_publish_observed(dfq_world_server *s, const dfq_sensor *sn, uint8_t *pixels,
                                      int pixels_per_metre);
/* The same observation again (a front's repeat): pixels as the last
 * dfq_world_server_publish_observed left them, no noise drawn, so a run in which an agent
 * had to ask again for a lost observation sees what it would have seen. 0. */
int dfq_world_server_publish_again(dfq_world_server *s, const dfq_sensor *sn, const uint8_t *pixels,
                                   int pixels_per_metre);

/* The request checks (also for tests). 1 (and *m) if rbuf is an episode start the server at
 * episode `current` may begin: a known mode, an episode number of 0 (the next) or above
 * `current`, for START_AT a finite state the task allows as a start. 0 if it was dropped
 * (and counted). */
int dfq_world_server_control(dfq_daemon_counters *c, const char *daemon, const dfq_task *t,
                             const lcm_recv_buf_t *rbuf, const char *channel, int64_t current,
                             dfq_episode_control_t *m);
/* 1 (and *m) if rbuf is an action_t with one of the task's actions; 0 if it was dropped. */
int dfq_world_server_action(dfq_daemon_counters *c, const char *daemon, const dfq_task *t,
                            const lcm_recv_buf_t *rbuf, const char *channel, dfq_action_t *m);
/* 1 if action m answers the current step of the running episode ep (number `episode`) and
 * the episode has not ended; else 0, counted and logged as out of sequence. */
int dfq_world_server_in_sequence(dfq_daemon_counters *c, const char *daemon, const char *channel,
                                 const dfq_action_t *m, int running, int64_t episode, const dfq_task_episode *ep);

#endif
