/* dfq_agent_task.c: the task the agent serves, taken from the bus: each world's task2_t (or
 * an older world's task_t) on DFQ_TASK is screened, decoded through the view
 * (dfq_proto_parse_task) and judged (dfq_proto_task_check); the first possible one of a world
 * holds for the run (a change is refused and counted), every observation must fit it
 * (dfq_proto_task_fits), and the number of actions, the evaluation starts, the optimal
 * returns and the success rule come from it. Episodes
 * in a world wait for its task; a world silent for --task-timeout seconds is an error. A
 * robot whose trainer is on another bus passes its training world's task on to it. */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_agent.h"
#include "dfq_channels.h"
#include "dfq_error.h"

static void refuse(agent *a, const char *channel, const char *world, const char *why)
{
    char text[256];
    snprintf(text, sizeof text, "refused the task of world '%s': %s", world, why);
    dfq_daemon_drop_malformed(&a->ctr, NAME, channel, text);
}

/* The policy must act with the task's actions: the random policy is made anew with them,
 * a --model with other actions is refused (an error that stops the agent). */
static void adopt_actions(agent *a, const agent_world *w)
{
    size_t want = (size_t)w->task.num_actions, have = dfq_policy_actions(a->m.policy);
    a->num_actions = want;
    if (want == have)
        return;
    if (!a->o.model && !dfq_policy_qfunction(a->m.policy) && agent_random_policy(a) == 0)
        return;
    fprintf(stderr,
            PROGRAM ": the task '%s' of world '%s' has %zu actions, but the policy (%s) acts with %zu; "
                    "stopping\n",
            w->task.name, w->task.world, want, a->o.model ? a->o.model : "the random policy", have);
    a->task_failed = 1;
    dfq_daemon_request_stop();
}

/* Keeps the first possible task of world w (a copy of its bytes, decoded again). */
static void keep(agent *a, agent_world *w, const lcm_recv_buf_t *rbuf)
{
    w->task_raw = malloc(rbuf->data_size);
    if (!w->task_raw || dfq_proto_parse_task(memcpy(w->task_raw, rbuf->data, rbuf->data_size), rbuf->data_size,
                                             &w->task) != 0) {
        fprintf(stderr, PROGRAM ": out of memory; stopping\n");
        dfq_daemon_request_stop();
        return;
    }
    w->has_task = 1;
    const dfq_proto_task *t = &w->task;
    char success[64];
    dfq_proto_task_success_text(t, success, sizeof success);
    fprintf(stderr,
            PROGRAM ": %s: the task '%s' of world '%s': %d actions, %d x %d images, step cap %d, %d evaluation "
                    "starts (%s)%s, success: %s\n",
            w->name, t->name, t->world, t->num_actions, t->width, t->height, t->step_cap, t->num_eval_starts,
            t->eval_mode == DFQ_TASK_T_EVAL_AT_STATES ? "listed" : "seeded", t->num_optimal ? ", optimum known" : "",
            success);
    if (w == &a->train_w || (w == a->eval_w && a->o.evaluations))
        adopt_actions(a, w);
}

/* A robot of a fleet whose trainer is on another bus (--trainer-lcm-url) passes its training
 * world's task on, as the world announced it: the trainer learns the task from its robots.
 * Only the task the agent holds, at the world's own announcement rate. */
static void relay(agent *a, agent_world *w, const lcm_recv_buf_t *rbuf)
{
    if (w != &a->train_w || a->trainer_w == w)
        return;
    if (lcm_publish(a->trainer_w->lcm, DFQ_CHANNEL_TASK, rbuf->data, rbuf->data_size) == 0)
        a->ctr.published++;
}

void agent_on_task(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent_world *w = user;
    agent *a = w->a;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, DFQ_PROTO_TASK_MAX_BYTES,
                           dfq_proto_task_hash(rbuf->data, rbuf->data_size)))
        return;
    dfq_proto_task t;
    if (dfq_proto_parse_task(rbuf->data, rbuf->data_size, &t) != 0) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "cannot decode");
        return;
    }
    if (a->o.world && strcmp(t.world, a->o.world) != 0) {
        a->ctr.unknown++;
        dfq_daemon_log_drop(NAME, a->ctr.unknown, "ignored the task of world '%s' (waiting for '%s')", t.world,
                            a->o.world);
        return;
    }
    const char *why = dfq_proto_task_check(&t); /* first: an impossible task says why, held task or not */
    if (why) {
        refuse(a, channel, t.world, why);
        return;
    }
    if (w->has_task) {
        if (!dfq_proto_task_same(&w->task, &t)) {
            w->task_changes++;
            refuse(a, channel, t.world, "the task changed during the run (the first one holds)");
        } else {
            relay(a, w, rbuf);
        }
        return;
    }
    keep(a, w, rbuf);
    if (w->has_task)
        relay(a, w, rbuf);
}

int agent_task_ready(agent *a, const agent_world *w, int64_t now)
{
    if (w->has_task)
        return 1;
    if (now - a->task_wait_since_us > (int64_t)(a->o.task_timeout * 1e6)) {
        fprintf(stderr, PROGRAM ": no possible task from world '%s' on %s within %.1f s (is it running and "
                        "announcing on DFQ_TASK?); stopping\n",
                a->o.world ? a->o.world : "any", w->name, a->o.task_timeout);
        a->task_failed = 1;
        dfq_daemon_request_stop();
    }
    return 0;
}

int agent_task_fits(agent *a, const agent_world *w, const char *channel, const dfq_proto_obs *o)
{
    if (!w->has_task) { /* no episode of the agent's can have begun there */
        dfq_daemon_drop_out_of_sequence(&a->ctr, NAME, channel, "an observation before the world's task");
        return 0;
    }
    const char *why = dfq_proto_task_fits(&w->task, o);
    if (why) {
        char text[160];
        snprintf(text, sizeof text, "an observation that does not fit the task: %s", why);
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, text);
    }
    return why == NULL;
}

void agent_task_start(const agent_world *w, int i, dfq_episode_control_t *c)
{
    const dfq_proto_task *t = &w->task;
    if (t->eval_mode == DFQ_TASK_T_EVAL_SEEDED) {
        c->mode = DFQ_EPISODE_CONTROL_T_START_RANDOM;
        c->reseed = 1;
        c->seed = t->eval_seed + i; /* no overflow: dfq_proto_task_check bounds eval_seed */
        return;
    }
    c->mode = DFQ_EPISODE_CONTROL_T_START_AT;
    c->x = dfq_proto_task_eval_x(t, i);
    c->y = dfq_proto_task_eval_y(t, i);
}

static double optimal_return(const dfq_task *t, int i)
{
    return dfq_proto_task_optimal(t->self, i);
}

const dfq_task *agent_task_scoring(agent *a, const agent_world *w)
{
    const dfq_proto_task *t = &w->task;
    a->scoring = (dfq_task){.name = t->name, .num_actions = t->num_actions, .step_cap = t->step_cap,
                            .num_eval_starts = t->num_eval_starts,
                            .optimal_return = t->num_optimal ? optimal_return : NULL, .self = t};
    return &a->scoring;
}

void agent_task_free(agent *a)
{
    agent_world *ws[2] = {&a->train_w, &a->eval_w_own};
    for (int i = 0; i < 2; i++) {
        free(ws[i]->task_raw);
        ws[i]->task_raw = NULL;
        ws[i]->has_task = 0;
    }
}
