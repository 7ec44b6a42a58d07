/* frames_actions.c: for the tests, whether the agent acted on pairs of frames (--frames 2,
 * dfq_frames.h): reads an LCM log (a run's bus.lcmlog, evaluations through the training
 * world) and replays the greedy choices of the last N episodes with the policy MODEL (the one
 * that acted in them: the run's last model), each observation's input built independently
 * here as the pair (the episode's previous observation, this one; the first with itself).
 * Every action_t the agent sent in those episodes must be the policy's greedy action on that
 * pair. Also counts the actions that the pair (this observation, this one) would have given
 * differently, so a test can tell that the previous frame mattered. One line:
 *
 *   STEPS AGREE DIFFER_REPEATED
 *
 * Exit 0, 1 if the log or the model cannot be read or an observation does not fit the
 * policy, 2 on a usage error.
 *
 *   frames_actions LOG MODEL N */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_frames.h"
#include "dfq_model.h"
#include "dfq_policy.h"
#include "dfq_proto.h"
#include "dfq_rng.h"
#include "dfq_world.h"

typedef struct replay {
    dfq_policy *policy;
    dfq_rng rng; /* not drawn from: greedy */
    int64_t first_episode, last_episode, episode;
    int32_t step;
    uint8_t *previous, *pair;
    int have_previous, action_on_pair, action_repeated, pending;
    long steps, agree, differ_repeated;
    int pass; /* 0: find the last episode; 1: replay */
} replay;

static int greedy(replay *r, const uint8_t *input, int *action)
{
    return dfq_policy_act_after(r->policy, input, NULL, 1, 0.0, &r->rng, action, NULL, NULL);
}

/* An observation of an episode replayed: the policy's actions on the pair and on the image
 * repeated, awaiting the agent's action_t for it. */
static int on_observation(replay *r, const dfq_proto_obs *o)
{
    size_t px = (size_t)o->num_pixels;
    if (dfq_frames_per_input(dfq_policy_inputs(r->policy), px) != 2)
        return DFQ_ERR_SIZE;
    if (o->step == 0 || o->episode != r->episode)
        r->have_previous = 0;
    r->episode = o->episode;
    r->step = o->step;
    dfq_frames_stack(r->have_previous ? r->previous : NULL, o->pixels, px, r->pair);
    int rc = greedy(r, r->pair, &r->action_on_pair);
    dfq_frames_stack(NULL, o->pixels, px, r->pair);
    if (!rc)
        rc = greedy(r, r->pair, &r->action_repeated);
    memcpy(r->previous, o->pixels, px);
    r->have_previous = 1;
    r->pending = !o->terminal && !o->timeout;
    return rc;
}

static int on_event(void *user, const dfq_eventlog_event *ev)
{
    replay *r = user;
    if (!strcmp(ev->channel, DFQ_CHANNEL_OBSERVATION)) {
        dfq_proto_obs o;
        if (dfq_proto_parse_observation(ev->data, ev->size, &o) != 0)
            return 0;
        if (r->pass == 0) {
            r->last_episode = o.episode > r->last_episode ? o.episode : r->last_episode;
            return 0;
        }
        return o.episode >= r->first_episode ? on_observation(r, &o) : 0;
    }
    dfq_action_t a;
    if (r->pass == 0 || strcmp(ev->channel, DFQ_CHANNEL_ACTION) || dfq_proto_parse_action(ev->data, ev->size, &a) ||
        !r->pending || a.episode != r->episode || a.step != r->step)
        return 0;
    r->pending = 0; /* a repeated action_t (the world was slow) counts once */
    r->steps++;
    r->agree += a.action == r->action_on_pair;
    r->differ_repeated += r->action_repeated != r->action_on_pair;
    return 0;
}

int main(int argc, char **argv)
{
    if (argc != 4 || atoi(argv[3]) < 1) {
        fprintf(stderr, "usage: frames_actions LOG MODEL N\n");
        return 2;
    }
    replay r = {0};
    uint8_t *buf = NULL;
    size_t len = 0;
    int rc = dfq_model_read_file(argv[2], &buf, &len);
    if (!rc)
        rc = dfq_policy_from_model(&r.policy, buf, len, DFQ_WORLD_ACTIONS, 1, NULL); /* the slot car's too */
    dfq_free(buf);
    if (rc) {
        fprintf(stderr, "frames_actions: %s: %s\n", argv[2], dfq_strerror(rc));
        return 1;
    }
    size_t inputs = dfq_policy_inputs(r.policy);
    r.previous = malloc(inputs);
    r.pair = malloc(inputs);
    dfq_rng_seed(&r.rng, 1);
    rc = r.previous && r.pair ? dfq_eventlog_scan(argv[1], on_event, &r, NULL) : DFQ_ERR_NOMEM;
    r.first_episode = r.last_episode - atoi(argv[3]) + 1;
    r.pass = 1;
    if (!rc)
        rc = dfq_eventlog_scan(argv[1], on_event, &r, NULL);
    if (rc)
        fprintf(stderr, "frames_actions: %s: %s\n", argv[1], dfq_strerror(rc));
    else
        printf("%ld %ld %ld\n", r.steps, r.agree, r.differ_repeated);
    free(r.pair);
    free(r.previous);
    dfq_policy_destroy(r.policy);
    return rc ? 1 : 0;
}
