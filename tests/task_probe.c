/* task_probe.c: a C agent for a world written in another language (the Gymnasium bridge):
 * it waits for the world's task2_t and reads it through the daemons' view and check
 * (dfq_proto_parse_task, dfq_proto_task_check), starts one episode the way an evaluation
 * does (START_RANDOM, re-seeded with the task's eval_seed + START), plays the actions
 * 0, 1, ..., num_actions - 1 in turn and reads every observation through
 * dfq_proto_parse_observation and dfq_proto_task_fits. Prints the task (with its version and
 * success rule), then one line per observation (step, last action, reward, terminal,
 * timeout, the true state with 17 digits, the pixels' sum) for the test to compare with
 * Gymnasium's own run. Exit 0, 1 on a refused or missing message.
 *
 *   task_probe URL START STEPS */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/select.h>
#include <time.h>

#include <lcm/lcm.h>

#include "dfq_channels.h"
#include "dfq_proto.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"

typedef struct probe {
    int have_task, have_obs, refused;
    uint8_t task_bytes[65536];
    dfq_proto_task task;
    dfq_proto_obs obs;
    uint8_t obs_bytes[1 << 22];
} probe;

static void on_task(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    probe *p = user;
    if (p->have_task || rbuf->data_size > sizeof p->task_bytes)
        return;
    memcpy(p->task_bytes, rbuf->data, rbuf->data_size);
    const char *why = "malformed";
    if (dfq_proto_parse_task(p->task_bytes, rbuf->data_size, &p->task) ||
        (why = dfq_proto_task_check(&p->task))) {
        fprintf(stderr, "task_probe: task refused: %s\n", why);
        p->refused = 1;
        return;
    }
    p->have_task = 1;
}

static void on_observation(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    probe *p = user;
    if (!p->have_task || rbuf->data_size > sizeof p->obs_bytes)
        return;
    memcpy(p->obs_bytes, rbuf->data, rbuf->data_size);
    const char *why = "malformed";
    if (dfq_proto_parse_observation(p->obs_bytes, rbuf->data_size, &p->obs) ||
        (why = dfq_proto_task_fits(&p->task, &p->obs))) {
        fprintf(stderr, "task_probe: observation refused: %s\n", why);
        p->refused = 1;
        return;
    }
    p->have_obs = 1;
}

/* Handles messages until *flag is set or 10 s pass: 0 or -1. */
static int wait_for(lcm_t *lcm, probe *p, const int *flag)
{
    time_t end = time(NULL) + 10;
    while (!*flag && !p->refused && time(NULL) < end) {
        int fd = lcm_get_fileno(lcm);
        fd_set set;
        FD_ZERO(&set);
        FD_SET(fd, &set);
        struct timeval tv = {0, 100000};
        if (select(fd + 1, &set, NULL, NULL, &tv) > 0)
            lcm_handle(lcm);
    }
    return *flag && !p->refused ? 0 : -1;
}

static void print_obs(const dfq_proto_obs *o)
{
    long sum = 0;
    for (int32_t i = 0; i < o->num_pixels; i++)
        sum += o->pixels[i];
    printf("obs %d %d %.17g %d %d %.17g %.17g %ld\n", o->step, o->last_action, o->reward, o->terminal,
           o->timeout, o->true_x, o->true_y, sum);
}

int main(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: task_probe URL START STEPS\n");
        return 2;
    }
    int start = atoi(argv[2]), steps = atoi(argv[3]);
    static probe p;
    lcm_t *lcm = lcm_create(argv[1]);
    if (!lcm)
        return 1;
    lcm_subscribe(lcm, DFQ_CHANNEL_TASK, on_task, &p);
    lcm_subscribe(lcm, DFQ_CHANNEL_OBSERVATION, on_observation, &p);
    if (wait_for(lcm, &p, &p.have_task)) {
        fprintf(stderr, "task_probe: no task announced\n");
        return 1;
    }
    const dfq_proto_task *t = &p.task;
    char success[64];
    dfq_proto_task_success_text(t, success, sizeof success);
    printf("task %s world %s actions %d %dx%d cap %d eval %d mode %d seed %lld version %d success %s\n", t->name,
           t->world, t->num_actions, t->width, t->height, t->step_cap, t->num_eval_starts, t->eval_mode,
           (long long)t->eval_seed, t->version, success);
    dfq_episode_control_t c = {.episode = 1, .mode = DFQ_EPISODE_CONTROL_T_START_RANDOM, .reseed = 1,
                               .seed = t->eval_seed + start};
    if (dfq_episode_control_t_publish(lcm, DFQ_CHANNEL_EPISODE_CONTROL, &c) || wait_for(lcm, &p, &p.have_obs))
        return fprintf(stderr, "task_probe: no first observation\n"), 1;
    print_obs(&p.obs);
    for (int s = 0; s < steps && !p.obs.terminal && !p.obs.timeout; s++) {
        dfq_action_t a = {0, p.obs.episode, p.obs.step, (int8_t)(s % t->num_actions)};
        p.have_obs = 0;
        if (dfq_action_t_publish(lcm, DFQ_CHANNEL_ACTION, &a) || wait_for(lcm, &p, &p.have_obs))
            return fprintf(stderr, "task_probe: no observation after step %d\n", s), 1;
        print_obs(&p.obs);
    }
    lcm_destroy(lcm);
    return 0;
}
