/* dfq_world_server.c: the world server (dfq_world_server.h): the request checks, the
 * episodes of the task, and the loop that serves them to a front end. */
#include "dfq_world_server.h"

#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_proto.h"

/* ---- the checks ---------------------------------------------------------------------- */

/* The state an episode_control_t asks to start from: (x, y) as the first two numbers. */
static void start_state_of(const dfq_episode_control_t *m, dfq_task_state *s)
{
    memset(s, 0, sizeof *s);
    s->v[0] = m->x;
    s->v[1] = m->y;
}

static int start_allowed(const dfq_task *t, const dfq_episode_control_t *m)
{
    dfq_task_state s;
    start_state_of(m, &s);
    for (int i = 0; i < t->state_dim; i++)
        if (!isfinite(s.v[i]))
            return 0;
    return t->start_allowed ? t->start_allowed(t, &s) : 1;
}

int dfq_world_server_control(dfq_daemon_counters *c, const char *daemon, const dfq_task *t,
                             const lcm_recv_buf_t *rbuf, const char *channel, int64_t current,
                             dfq_episode_control_t *m)
{
    if (!dfq_daemon_accept(c, daemon, rbuf, channel, DFQ_WORLD_SERVER_MAX_CONTROL_BYTES,
                           __dfq_episode_control_t_get_hash()))
        return 0;
    const char *why = NULL;
    if (dfq_proto_parse_control(rbuf->data, rbuf->data_size, m) != 0)
        why = "cannot decode";
    else if (m->mode != DFQ_EPISODE_CONTROL_T_START_RANDOM && m->mode != DFQ_EPISODE_CONTROL_T_START_AT)
        why = "unknown mode";
    else if (m->episode < 0)
        why = "negative episode number";
    else if (m->mode == DFQ_EPISODE_CONTROL_T_START_AT && !start_allowed(t, m))
        why = "start state not in a free cell";
    if (why) {
        dfq_daemon_drop_malformed(c, daemon, channel, why);
        return 0;
    }
    if (m->episode != 0 && m->episode <= current) {
        dfq_daemon_drop_out_of_sequence(c, daemon, channel, "episode number not above the current one");
        return 0;
    }
    return 1;
}

int dfq_world_server_action(dfq_daemon_counters *c, const char *daemon, const dfq_task *t,
                            const lcm_recv_buf_t *rbuf, const char *channel, dfq_action_t *m)
{
    if (!dfq_daemon_accept(c, daemon, rbuf, channel, DFQ_WORLD_SERVER_MAX_ACTION_BYTES, __dfq_action_t_get_hash()))
        return 0;
    if (dfq_proto_parse_action(rbuf->data, rbuf->data_size, m) != 0) {
        dfq_daemon_drop_malformed(c, daemon, channel, "cannot decode");
        return 0;
    }
    if (m->action < 0 || m->action >= t->num_actions) {
        char why[64];
        snprintf(why, sizeof why, "action outside 0..%d", t->num_actions - 1);
        dfq_daemon_drop_malformed(c, daemon, channel, why);
        return 0;
    }
    return 1;
}

int dfq_world_server_in_sequence(dfq_daemon_counters *c, const char *daemon, const char *channel,
                                 const dfq_action_t *m, int running, int64_t episode, const dfq_task_episode *ep)
{
    const char *why = NULL;
    if (!running || m->episode != episode || m->step != ep->steps)
        why = "not the current episode and step";
    else if (ep->terminal || ep->timeout)
        why = "the episode has ended";
    if (why)
        dfq_daemon_drop_out_of_sequence(c, daemon, channel, why);
    return why == NULL;
}

/* ---- the episodes ---------------------------------------------------------------------- */

/* The streams of `seed` (an episode_control_t's reseed: first_episode 0), or of a world that
 * begins at episode first_episode > 1, whose base is a stream of its own (the header). */
static void seed_streams(dfq_world_server *s, uint64_t seed, int64_t first_episode)
{
    dfq_rng base;
    dfq_rng_seed(&base, seed);
    if (first_episode > 1)
        base = dfq_rng_split(&base, 3 + (uint64_t)first_episode);
    s->start_rng = dfq_rng_split(&base, 1);
    s->noise_rng = dfq_rng_split(&base, 2);
    s->dynamics_rng = dfq_rng_split(&base, 3);
}

void dfq_world_server_position(const dfq_world_server *s, dfq_world_position *p)
{
    memset(p, 0, sizeof *p);
    p->episode = s->episode;
    p->step = s->ep.steps;
    p->last_action = s->last_action;
    p->reward = s->last_reward;
    p->terminal = s->ep.terminal;
    p->timeout = s->ep.timeout;
    p->has_true_state = 1;
    p->true_x = s->ep.state.v[0];
    p->true_y = s->task->state_dim > 1 ? s->ep.state.v[1] : 0.0;
}

int dfq_world_server_publish_observed(dfq_world_server *s, const dfq_sensor *sn, uint8_t *pixels,
                                      int pixels_per_metre)
{
    int rc = sn->observe(sn, &s->ep.state, &s->noise_rng, pixels);
    if (rc)
        return rc;
    return dfq_world_server_publish_again(s, sn, pixels, pixels_per_metre);
}

int dfq_world_server_publish_again(dfq_world_server *s, const dfq_sensor *sn, const uint8_t *pixels,
                                   int pixels_per_metre)
{
    dfq_world_position p;
    dfq_world_server_position(s, &p);
    dfq_world_bus_publish_observation(&s->bus, &p, dfq_daemon_utime_now(), pixels, sn->width, sn->height, sn->sigma,
                                      pixels_per_metre);
    return 0;
}

/* Hands the new state to the front end; its failure stops the server. */
static void show_state(dfq_world_server *s)
{
    s->shown_us = dfq_daemon_monotonic_us();
    int rc = s->front.present(s, s->front.self);
    if (rc) {
        fprintf(stderr, "%s: showing the world failed (%s); stopping\n", s->bus.program, dfq_strerror(rc));
        dfq_daemon_request_stop();
    }
}

void dfq_world_server_on_control(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    dfq_world_server *s = user;
    dfq_episode_control_t m;
    if (!dfq_world_server_control(&s->bus.ctr, s->bus.name, s->task, rbuf, channel, s->episode, &m))
        return;
    if (m.reseed)
        seed_streams(s, (uint64_t)m.seed, 0);
    dfq_task_state start;
    if (m.mode == DFQ_EPISODE_CONTROL_T_START_RANDOM)
        s->task->random_start(s->task, &s->start_rng, &start);
    else
        start_state_of(&m, &start);
    s->episode = m.episode ? m.episode : s->episode + 1;
    s->running = 1;
    s->last_action = -1;
    s->last_reward = 0.0;
    dfq_task_episode_begin(&s->ep, &start);
    show_state(s);
}

/* An action asking again for the step the agent already got. */
static int is_repeat(const dfq_world_server *s, const dfq_action_t *m)
{
    return s->running && m->episode == s->episode && s->ep.steps > 0 && m->step == s->ep.steps - 1 &&
           m->action == s->last_action;
}

void dfq_world_server_on_action(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    dfq_world_server *s = user;
    dfq_action_t m;
    if (!dfq_world_server_action(&s->bus.ctr, s->bus.name, s->task, rbuf, channel, &m))
        return;
    if (s->front.repeat && is_repeat(s, &m)) {
        int rc = s->front.repeat(s, s->front.self);
        if (rc) {
            fprintf(stderr, "%s: showing the world again failed (%s); stopping\n", s->bus.program, dfq_strerror(rc));
            dfq_daemon_request_stop();
        }
        return;
    }
    if (!dfq_world_server_in_sequence(&s->bus.ctr, s->bus.name, channel, &m, s->running, s->episode, &s->ep))
        return;
    dfq_daemon_sleep_us(s->shown_us + s->step_period_us - dfq_daemon_monotonic_us());
    double reward = 0.0;
    dfq_task_episode_step(s->task, &s->ep, m.action, &s->dynamics_rng, &reward);
    s->last_action = m.action;
    s->last_reward = reward;
    show_state(s);
}

/* ---- serving ------------------------------------------------------------------------- */

static void status_of(void *user, char *detail, size_t n, int64_t *episode, int32_t *step)
{
    const dfq_world_server *s = user;
    size_t len = 0;
    if (s->front.describe) {
        s->front.describe(s, s->front.self, detail, n);
        len = strlen(detail);
    }
    if (!s->running && len < n)
        snprintf(detail + len, n - len, ", no episode yet");
    *episode = s->episode;
    *step = s->running ? s->ep.steps : 0;
}

static int tick(void *user)
{
    dfq_world_server *s = user;
    if (s->front.tick)
        s->front.tick(s, s->front.self);
    dfq_world_bus_heartbeat(&s->bus, 0);
    return 0;
}

void dfq_world_server_reset(dfq_world_server *s, uint64_t seed, int64_t first_episode)
{
    seed_streams(s, seed, first_episode);
    memset(&s->ep, 0, sizeof s->ep);
    s->episode = first_episode > 1 ? first_episode - 1 : 0;
    s->running = 0;
    s->last_action = -1;
    s->last_reward = 0.0;
}

int dfq_world_server_open(dfq_world_server *s, const dfq_world_server_config *cfg, const dfq_world_front *front)
{
    memset(s, 0, sizeof *s);
    s->task = cfg->task;
    s->front = *front;
    s->step_period_us = (int64_t)(cfg->step_period * 1e6);
    dfq_world_server_reset(s, cfg->seed, cfg->first_episode);
    if (dfq_world_bus_open(&s->bus, cfg->name, cfg->program, cfg->lcm_url, cfg->status_interval, status_of, s))
        return 1;
    if (cfg->width > 0 &&
        dfq_world_bus_announce(&s->bus, cfg->task, cfg->width, cfg->height, cfg->world ? cfg->world : cfg->name)) {
        dfq_world_server_close(s);
        return 1;
    }
    int rc = front->show_at_start ? front->present(s, front->self) : 0;
    if (rc)
        fprintf(stderr, "%s: showing the world failed: %s\n", cfg->program, dfq_strerror(rc));
    else if (dfq_world_bus_subscribe(&s->bus, DFQ_CHANNEL_EPISODE_CONTROL, dfq_world_server_on_control, s) ||
             dfq_world_bus_subscribe(&s->bus, DFQ_CHANNEL_ACTION, dfq_world_server_on_action, s))
        rc = DFQ_ERR_LCM;
    if (rc) {
        dfq_world_server_close(s);
        return 1;
    }
    return 0;
}

void dfq_world_server_close(dfq_world_server *s)
{
    char extra[256] = "";
    if (s->front.describe)
        s->front.describe(s, s->front.self, extra, sizeof extra);
    dfq_world_bus_close(&s->bus, extra);
}

int dfq_world_server_run(const dfq_world_server_config *cfg, const dfq_world_front *front)
{
    dfq_world_server s;
    if (dfq_world_server_open(&s, cfg, front))
        return 1;
    char what[256] = "";
    if (front->describe)
        front->describe(&s, front->self, what, sizeof what);
    char resumed[96] = "";
    if (cfg->first_episode > 1)
        snprintf(resumed, sizeof resumed, ", episodes from %" PRId64 " (streams of their own)", cfg->first_episode);
    fprintf(stderr, "%s: serving the %s world, seed %" PRIu64 "%s: %s\n", cfg->program, cfg->task->name, cfg->seed,
            resumed, what);
    int64_t tick_us = front->tick_us > 0 ? front->tick_us : s.bus.status_interval_us;
    int rc = dfq_daemon_run(s.bus.lcm, tick_us, tick, &s);
    if (rc)
        fprintf(stderr, "%s: %s\n", cfg->program, dfq_strerror(rc));
    dfq_world_server_close(&s);
    return rc ? 1 : 0;
}
