/* dfq_agent_episodes.c: the agent's episodes in a world (episode_control_t, then action_t ->
 * observation_t step by step), acting on each observation (the paper's step B: the current
 * policy epsilon-greedy, through lib's dfq_policy_act_after as dfq_act_episode does in
 * process; a policy of two frames acts on the pair of the episode's previous and current
 * images, an episode's first image with itself, dfq_frames.h), the step latency, and what the agent does when the world does not answer. */
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_agent.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_frames.h"
#include "dfq_train.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_observation_t.h"

static void send_control(agent *a)
{
    agent_episode *e = &a->ep;
    dfq_episode_control_t c;
    memset(&c, 0, sizeof c);
    c.utime = dfq_daemon_utime_now();
    /* the world's next number; after a start timeout every other request names the number
     * after the last one seen (a restarted world counts from 1 again) */
    c.episode = e->start_retries % 2 == 0 ? 0 : e->w->last_episode + (e->start_retries + 1) / 2;
    if (e->eval)
        agent_task_start(e->w, a->ev.index, &c);
    else if (a->o.centre_starts)
        agent_task_start(e->w, (int)(a->train_done % e->w->task.num_eval_starts), &c);
    else
        c.mode = DFQ_EPISODE_CONTROL_T_START_RANDOM;
    e->start_after = e->w->last_episode;
    if (dfq_episode_control_t_publish(e->w->lcm, DFQ_CHANNEL_EPISODE_CONTROL, &c) == 0)
        a->ctr.published++;
    e->sent_us = dfq_daemon_monotonic_us();
}

void agent_begin_episode(agent *a, int eval)
{
    agent_episode *e = &a->ep;
    if (!eval)
        agent_install_pending(a); /* models change only between episodes and evaluations */
    e->eval = eval;
    e->w = eval ? a->eval_w : &a->train_w;
    e->episode = 0;
    e->step = 0;
    e->retries = 0;
    e->start_retries = 0;
    e->have_prev = 0;
    e->steps = 0;
    e->phase = PHASE_STARTING;
    send_control(a);
}

static void send_action(agent *a)
{
    agent_episode *e = &a->ep;
    dfq_action_t m = {dfq_daemon_utime_now(), e->episode, e->step - 1, (int8_t)e->action};
    if (dfq_action_t_publish(e->w->lcm, DFQ_CHANNEL_ACTION, &m) == 0)
        a->ctr.published++;
    e->sent_us = dfq_daemon_monotonic_us();
}

static void end_episode(agent *a, const dfq_proto_obs *o)
{
    if (a->ep.eval) {
        agent_end_evaluation_episode(a, o);
        return;
    }
    double now = dfq_train_clock();
    a->pr.t_act += now - a->pr.t_phase;
    a->train_done++;
    agent_spool_commit(a, dfq_daemon_monotonic_us(), 1); /* its transitions may go out now */
    a->ev.due = a->o.eval != EVAL_NONE &&
                (a->train_done % a->o.eval_every == 0 || (a->o.episodes > 0 && a->train_done >= a->o.episodes));
    a->wait_seq = a->tx.created; /* numbered later if the trainer was not heard yet */
    a->ep.phase = a->o.sync ? PHASE_WAIT_MODEL : PHASE_IDLE;
    a->pr.t_phase = now;
    a->wait_logged_us = dfq_daemon_monotonic_us();
    if (!a->ev.due)
        agent_report_episode(a, now);
}

size_t agent_frames(const agent *a, int64_t num_pixels)
{
    return num_pixels < 0 ? 0 : dfq_frames_per_input(a->inputs, (size_t)num_pixels);
}

/* An observation from the bus: 1 if it is well formed, of the encoder's size (one or two
 * frames), fits the
 * world's task and is the one the running episode awaits; else counted and logged as dropped, 0. */
static int screen_observation(agent *a, const agent_world *w, const char *channel, const dfq_proto_obs *o)
{
    const agent_episode *e = &a->ep;
    if (!agent_frames(a, o->num_pixels) || (int64_t)o->width * o->height != o->num_pixels) {
        a->ctr.dropped_malformed++;
        dfq_daemon_log_drop(NAME, a->ctr.dropped_malformed,
                            "dropped an observation of the wrong size (%d x %d, %d pixels; the encoder takes %zu: "
                            "one image or two)",
                            o->width, o->height, o->num_pixels, a->inputs);
        return 0;
    }
    if (!agent_task_fits(a, w, channel, o))
        return 0;
    if (!isfinite(o->reward)) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "impossible fields");
        return 0;
    }
    int expected = w == e->w && ((e->phase == PHASE_STARTING && o->step == 0 && o->episode > e->start_after) ||
                                 (e->phase == PHASE_ACTING && o->episode == e->episode && o->step == e->step));
    if (!expected) {
        a->ctr.dropped_out_of_sequence++;
        dfq_daemon_log_drop(NAME, a->ctr.dropped_out_of_sequence,
                            "dropped an observation out of sequence (episode %" PRId64 " step %d)", o->episode,
                            o->step);
        return 0;
    }
    return 1;
}

static void count_latency(agent_episode *e)
{
    int64_t us = dfq_daemon_monotonic_us() - e->sent_us;
    int64_t bin = us / 100 < LAT_BINS - 1 ? us / 100 : LAT_BINS - 1;
    e->lat_bins[bin]++;
    e->lat_n++;
    e->lat_sum_us += us;
    if (us > e->lat_max_us)
        e->lat_max_us = us;
}

/* Step B on observation o, the policy's input `input` (o's image, or the pair of frames): the
 * action (epsilon-greedy in training, greedy in an evaluation; velocity features from the
 * episode's previous code) is sent to the world. */
static void act(agent *a, const dfq_proto_obs *o, const uint8_t *input)
{
    agent_episode *e = &a->ep;
    int action = 0;
    int velocity = dfq_policy_velocity(a->m.policy);
    float code[DFQ_APPROX_MAX_DIM / 2];
    const float *prev = velocity && o->step > 0 && e->have_code ? e->last_code : NULL;
    int rc = dfq_policy_act_after(a->m.policy, input, prev, 1, e->eval ? 0.0 : a->o.epsilon,
                                  e->eval ? &a->eval_rng : &a->act_rng, &action, velocity ? code : NULL, NULL);
    if (velocity && !rc) {
        memcpy(e->last_code, code, dfq_policy_code_size(a->m.policy) * sizeof *code);
        e->have_code = 1;
    }
    if (rc) {
        fprintf(stderr, PROGRAM ": acting failed: %s; stopping\n", dfq_strerror(rc));
        dfq_daemon_request_stop();
        return;
    }
    e->action = action;
    e->step = o->step + 1;
    send_action(a);
}

void agent_on_observation(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent_world *w = user;
    agent *a = w->a;
    agent_episode *e = &a->ep;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, (size_t)DFQ_OBSERVATION_T_MAX_PIXELS + 256,
                           __dfq_observation_t_get_hash()))
        return;
    dfq_proto_obs o;
    if (dfq_proto_parse_observation(rbuf->data, rbuf->data_size, &o)) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "cannot decode");
        return;
    }
    if (!screen_observation(a, w, channel, &o))
        return;
    w->last_episode = o.episode; /* only accepted ones: a stray number cannot block the next start */
    if (e->phase == PHASE_ACTING)
        count_latency(e);
    if (e->eval) /* the evaluation's return: the world's rewards (the maze: -1 a step) */
        a->ev.ret = e->phase == PHASE_STARTING ? 0.0 : a->ev.ret + o.reward;
    if (e->phase == PHASE_STARTING) {
        e->episode = o.episode;
        e->phase = PHASE_ACTING;
        if (!e->eval)
            a->pr.t_phase = dfq_train_clock();
    } else if (!e->eval && e->have_prev && agent_make_transition(a, &o)) {
        fprintf(stderr, PROGRAM ": out of memory; stopping\n");
        dfq_daemon_request_stop();
        return;
    }
    e->retries = 0;
    e->steps = o.step;
    if (o.terminal || o.timeout) {
        end_episode(a, &o);
        return;
    }
    /* two frames: the pair (the episode's previous image, o's) as dfq_act builds it */
    const size_t px = (size_t)o.num_pixels;
    if (agent_frames(a, o.num_pixels) == 2)
        dfq_frames_stack(e->have_prev ? e->prev_pixels : NULL, o.pixels, px, e->pair);
    /* remember o as the next transition's first observation */
    e->prev = o;
    memcpy(e->prev_pixels, o.pixels, px);
    e->prev.pixels = e->prev_pixels;
    e->have_prev = 1;
    act(a, &o, agent_frames(a, o.num_pixels) == 2 ? e->pair : o.pixels);
}

/* The q-quantile of the step latency in ms (the upper edge of its 0.1 ms bin). */
double agent_latency_quantile(const agent *a, double q)
{
    const agent_episode *e = &a->ep;
    int64_t want = (int64_t)ceil(q * (double)e->lat_n), seen = 0;
    for (int i = 0; i < LAT_BINS; i++)
        if ((seen += e->lat_bins[i]) >= want && want > 0)
            return i == LAT_BINS - 1 ? (double)e->lat_max_us / 1000.0 : (i + 1) * 0.1;
    return 0.0;
}

/* The world did not answer in time: ask again once, then give the episode up. */
void agent_world_timeout(agent *a)
{
    agent_episode *e = &a->ep;
    e->world_timeouts++;
    dfq_daemon_log_drop(NAME, e->world_timeouts, "no answer from the world on %s within %.1f s (is %s running?)",
                        e->w->name, a->o.step_timeout, "dfq-render");
    if (e->phase == PHASE_STARTING) {
        e->start_retries++;
        send_control(a);
        return;
    }
    if (e->retries++ == 0) {
        send_action(a);
        return;
    }
    e->abandoned++;
    fprintf(stderr, PROGRAM ": giving up episode %" PRId64 " at step %d; starting another\n", e->episode, e->step);
    agent_begin_episode(a, e->eval); /* an evaluation start is tried again from the same state */
}
