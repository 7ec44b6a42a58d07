/* test_agent_inputs.c: bad input to dfq-agent, run by ctest inside a private network
 * namespace. The test plays a world and a trainer over LCM (daemon_peer.h): no trainer at
 * first, observations of the wrong size, cut, foreign or out of order, a model_t that fails
 * its checksum, a model whose chunks do not match the announced CRC, then a good model; a
 * world announcing impossible tasks, tasks of another world, a task its observations do not
 * fit and a change of task, or no task at all; a --model with another number of actions.
 * Every bad message must be counted in status_t and dropped, and the agent must keep working
 * and exit cleanly on SIGTERM (or exit 1 with a clear error). Also its bad command lines. */
#include "dfq_check.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "child.h"
#include "daemon_peer.h"
#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_crc32.h"
#include "dfq_loop.h"
#include "dfq_model.h"
#include "dfq_proto.h"
#include "dfq_task.h"
#include "dfq_world.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_task_t.h"

static void publish_obs(bus *b, int64_t episode, int32_t step, int width, int height)
{
    size_t n = (size_t)width * (size_t)height;
    uint8_t *px = calloc(n, 1);
    float ref[900];
    ck_assert_ptr_nonnull(px);
    if (n == 900) {
        dfq_world_render(b->ep.state, 30, 30, 5, ref);
        dfq_world_quantize(ref, 900, px);
    }
    dfq_observation_t o = {0, episode, step, -1, step ? -1.0 : 0.0, b->ep.terminal, b->ep.timeout, width, height,
                           (int32_t)n, px, 0.0, 5, 1, b->ep.state.x, b->ep.state.y};
    ck_assert_int_eq(dfq_observation_t_publish(b->lcm, DFQ_CHANNEL_OBSERVATION, &o), 0);
    free(px);
}

static void on_control(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bus *b = user;
    dfq_episode_control_t m;
    if (dfq_episode_control_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    b->n_controls++;
    dfq_world_episode_begin(&b->ep, m.mode == DFQ_EPISODE_CONTROL_T_START_AT ? (dfq_state){m.x, m.y}
                                                                              : (dfq_state){0.5, 5.5 - 1.0});
    b->episode++;
    publish_obs(b, b->episode, 0, 30, 30);
}

static void on_action(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bus *b = user;
    if (dfq_action_t_decode(rbuf->data, 0, (int)rbuf->data_size, &b->action) < 0)
        return;
    b->n_actions++;
    if (b->auto_serve && b->action.episode == b->episode && b->action.step == b->ep.steps) {
        double r;
        dfq_world_episode_step(&b->ep, b->action.action, &r);
        publish_obs(b, b->episode, b->ep.steps, 30, 30);
    }
}

static void on_transition(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bus *b = user;
    dfq_proto_transition t;
    if (dfq_proto_parse_transition(rbuf->data, rbuf->data_size, &t))
        return;
    b->n_transitions++;
    if (t.seq < 1 || t.seq >= (int64_t)sizeof b->seen)
        return;
    b->seen[t.seq] = 1;
    int64_t before = b->contig;
    while (b->contig + 1 < (int64_t)sizeof b->seen && b->seen[b->contig + 1])
        b->contig++;
    if (t.seq > b->max_seq)
        b->max_seq = t.seq;
    if (b->auto_ack && b->contig > before) {
        b->ack.stored_seq = b->contig;
        dfq_trainer_state_t_publish(b->lcm, DFQ_CHANNEL_TRAINER_STATE, &b->ack);
    }
}

static void on_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bus *b = user;
    if (dfq_model_request_t_decode(rbuf->data, 0, (int)rbuf->data_size, &b->request) < 0)
        return;
    b->n_requests++;
    if (!b->serve || b->request.model_id != b->serve_id)
        return;
    int64_t end = (int64_t)b->request.offset + b->request.length;
    if (end > (int64_t)b->serve_len)
        end = (int64_t)b->serve_len;
    for (int64_t o = b->request.offset; o < end; o += DFQ_MODEL_CHUNK_T_MAX_DATA) {
        int32_t n = (int32_t)(end - o < DFQ_MODEL_CHUNK_T_MAX_DATA ? end - o : DFQ_MODEL_CHUNK_T_MAX_DATA);
        dfq_model_chunk_t c = {0, b->serve_id, (int32_t)b->serve_len,
                               (int64_t)dfq_crc32(0, b->serve, b->serve_len - 4), (int32_t)o, n,
                               (uint8_t *)b->serve + o};
        dfq_model_chunk_t_publish(b->lcm, DFQ_CHANNEL_MODEL_CHUNK, &c);
    }
}

/* The same maze as an older world announces it: a task_t (version 1, the maze's rule). */
static void publish_old_task(bus *b, const char *world, int width, int height)
{
    static dfq_proto_task_message m;
    ck_assert_int_eq(dfq_proto_task_describe(&m, dfq_task_maze(), width, height, world), 0);
    dfq_task_t v1;
    dfq_proto_task_v1(&m.msg, &v1);
    ck_assert_int_eq(dfq_task_t_publish(b->lcm, DFQ_CHANNEL_TASK, &v1), 0);
}

/* Announces the maze in 30 x 30 images until the agent starts an episode. */
static void announce_until_started(bus *b)
{
    for (int k = 0; k < 50 && b->n_controls == 0; k++) {
        publish_task(b, "fake", 30, 30, NULL);
        drain(b, 100);
    }
    ck_assert_msg(b->n_controls > 0, "the agent did not start an episode after the task");
}

/* The model file of an untrained DFQ loop (the defaults: 4 actions); dfq_free it. */
static void untrained_model(uint8_t **file, size_t *len)
{
    dfq_loop_config cfg;
    dfq_loop_config_default(&cfg);
    dfq_loop *loop = NULL;
    ck_assert_int_eq(dfq_loop_create(&loop, &cfg), 0);
    ck_assert_int_eq(dfq_loop_model(loop, file, len), 0);
    dfq_loop_destroy(loop);
}

/* Waits until the agent has asked for the next action's observation (auto_serve off). */
static void wait_action(bus *b, int before)
{
    ck_assert_msg(wait_count(b, &b->n_actions, before, 5000) == 0, "the agent did not act");
}

START_TEST(agent_survives_bad_observations_models_and_no_trainer)
{
    char *argv[] = {"dfq-agent", "--mode", "async", "--episodes", "0", "--eval", "none", "--step-timeout", "3",
                    "--status-interval", "0.2", "--quiet", "--linger", "2", NULL};
    bus *b = open_bus("agent");
    lcm_subscribe(b->lcm, DFQ_CHANNEL_EPISODE_CONTROL, on_control, b);
    lcm_subscribe(b->lcm, DFQ_CHANNEL_ACTION, on_action, b);
    lcm_subscribe(b->lcm, DFQ_CHANNEL_TRANSITION, on_transition, b);
    lcm_subscribe(b->lcm, DFQ_CHANNEL_MODEL_REQUEST, on_request, b);
    b->auto_serve = 1;
    pid_t pid = spawn(DFQ_AGENT_BIN, argv);
    announce_until_started(b);

    /* no trainer: the agent acts on, keeps its transitions and publishes none yet */
    ck_assert_msg(wait_count(b, &b->n_actions, 30, 10000) == 0, "the agent does not act without a trainer");
    fresh_status(b);
    ck_assert_msg(strstr(b->detail, "trainer not heard yet"), "detail: %s", b->detail);
    ck_assert_int_eq(b->n_transitions, 0);

    /* a trainer appears with an empty log: numbering starts at 1, without gaps */
    dfq_trainer_state_t ts;
    memset(&ts, 0, sizeof ts);
    ck_assert_int_eq(dfq_trainer_state_t_publish(b->lcm, DFQ_CHANNEL_TRAINER_STATE, &ts), 0);
    drain(b, 300);
    ck_assert_int_gt(b->n_transitions, 0);
    ck_assert_int_ge(b->contig, 1);
    int64_t first_max = b->max_seq;
    ts.stored_seq = b->contig; /* acknowledged: what arrived without a gap */
    dfq_trainer_state_t_publish(b->lcm, DFQ_CHANNEL_TRAINER_STATE, &ts);

    /* bad observations for the step the agent waits for */
    b->auto_serve = 0;
    int before = b->n_actions;
    wait_action(b, before);
    drain(b, 50);
    fresh_status(b);
    dfq_status_t s0 = b->st;
    int64_t ep = b->action.episode;
    int32_t want = b->action.step + 1;
    int actions = b->n_actions;
    publish_obs(b, ep, want, 40, 40);     /* wrong size */
    publish_obs(b, ep, 0, 30, 30);        /* out of sequence (want + 5 could pass the step cap) */
    publish_obs(b, ep + 3, 0, 30, 30);    /* another episode */
    uint8_t junk[200];
    for (int i = 0; i < 200; i++)
        junk[i] = (uint8_t)(i * 13);
    lcm_publish(b->lcm, DFQ_CHANNEL_OBSERVATION, junk, 200); /* foreign fingerprint */
    {
        uint8_t px[900] = {0};
        dfq_observation_t o = {0, ep, want, 0, -1, 0, 0, 30, 30, 900, px, 0, 5, 0, 0, 0};
        int size = dfq_observation_t_encoded_size(&o);
        uint8_t *buf = malloc((size_t)size);
        dfq_observation_t_encode(buf, 0, size, &o);
        lcm_publish(b->lcm, DFQ_CHANNEL_OBSERVATION, buf, (unsigned)size - 20); /* cut */
        free(buf);
    }
    /* a model_t that fails its checksum */
    uint8_t fake[64];
    memset(fake, 7, sizeof fake);
    dfq_model_t m = {0, 50, 10, 64, fake, (int64_t)(dfq_crc32(0, fake, 64) ^ 1u)};
    dfq_model_t_publish(b->lcm, DFQ_CHANNEL_MODEL, &m);
    publish_poisoned_status_request(b);
    fresh_status(b);
    ck_assert_int_eq(b->st.dropped_malformed - s0.dropped_malformed, 4); /* size, cut, checksum, request */
    ck_assert_int_eq(b->st.dropped_out_of_sequence - s0.dropped_out_of_sequence, 2);
    ck_assert_int_eq(b->st.unknown - s0.unknown, 1);
    ck_assert_int_eq(b->n_actions, actions); /* it did not act on any of them */
    ck_assert_msg(strstr(b->detail, "model 0 "), "detail: %s", b->detail);
    /* the right observation: it acts again */
    double r;
    dfq_world_episode_step(&b->ep, b->action.action, &r);
    publish_obs(b, ep, want, 30, 30);
    wait_action(b, actions);

    /* a model announced with a CRC its chunks do not match: fetched, rejected, not installed */
    s0 = b->st;
    ts.model_id = 9;
    ts.model_size = 3000;
    ts.model_checksum = 0x1234;
    int req0 = b->n_requests;
    dfq_trainer_state_t_publish(b->lcm, DFQ_CHANNEL_TRAINER_STATE, &ts);
    ck_assert_msg(wait_count(b, &b->n_requests, req0, 3000) == 0, "no model request");
    ck_assert_int_eq(b->request.model_id, 9);
    ck_assert_int_eq(b->request.offset, 0);
    uint8_t part[3000];
    memset(part, 3, sizeof part);
    dfq_model_chunk_t c = {0, 9, 3000, 0x1234, 0, 3000, part};
    for (int k = 0; k < 2; k++) { /* it tries twice */
        dfq_model_chunk_t_publish(b->lcm, DFQ_CHANNEL_MODEL_CHUNK, &c);
        drain(b, 200);
    }
    fresh_status(b);
    ck_assert_int_ge(b->st.dropped_malformed - s0.dropped_malformed, 2);
    ck_assert_msg(strstr(b->detail, "model 0 "), "detail: %s", b->detail);

    /* a good model, fetched in chunks: installed at the next episode start */
    b->auto_serve = 1;
    uint8_t *file = NULL;
    size_t len = 0;
    untrained_model(&file, &len);
    b->serve = file;
    b->serve_len = len;
    b->serve_id = 12;
    ts.model_id = 12;
    ts.model_size = (int32_t)len;
    ts.model_checksum = dfq_crc32(0, file, len - 4);
    double act_before = b->n_actions;
    for (int k = 0; k < 50 && !strstr(b->detail, "model 12 "); k++) {
        ts.stored_seq = b->contig;
        dfq_trainer_state_t_publish(b->lcm, DFQ_CHANNEL_TRAINER_STATE, &ts);
        drain(b, 100);
        fresh_status(b);
    }
    ck_assert_msg(strstr(b->detail, "model 12 "), "detail: %s", b->detail);
    b->serve = NULL;
    dfq_free(file);
    ck_assert_int_gt(b->n_actions, act_before);

    /* the world pauses; acknowledging only what arrived without a gap, as the trainer does,
     * brings every transition: lost ones are sent again */
    b->auto_serve = 0;
    b->ack = ts;
    b->auto_ack = 1;
    for (int k = 0; k < 100 && !strstr(b->detail, " 0 unacknowledged"); k++) {
        b->ack.stored_seq = b->contig; /* also a heartbeat, as the trainer's */
        dfq_trainer_state_t_publish(b->lcm, DFQ_CHANNEL_TRAINER_STATE, &b->ack);
        drain(b, 100);
        fresh_status(b);
    }
    ck_assert_msg(strstr(b->detail, " 0 unacknowledged"), "detail: %s", b->detail);
    ck_assert_int_eq(b->contig, b->max_seq);
    ck_assert_int_gt(b->max_seq, first_max);
    stop(b, pid, "dfq-agent");
}
END_TEST

static void no_actions(dfq_task2_t *t) { t->num_actions = 0; }

/* 1025 listed starts, one more than a task may have. */
static void too_many_starts(dfq_task2_t *t)
{
    static double xs[DFQ_TASK_T_MAX_EVAL_STARTS + 1], ys[DFQ_TASK_T_MAX_EVAL_STARTS + 1];
    for (int i = 0; i <= DFQ_TASK_T_MAX_EVAL_STARTS; i++)
        xs[i] = ys[i] = 0.5;
    t->num_eval_starts = t->num_listed = DFQ_TASK_T_MAX_EVAL_STARTS + 1;
    t->eval_x = xs;
    t->eval_y = ys;
}

static void another_step_cap(dfq_task2_t *t) { t->step_cap = 50; }
static void unknown_success_rule(dfq_task2_t *t) { t->success = 4; }
static void timeout_rule(dfq_task2_t *t) { t->success = DFQ_TASK2_T_SUCCESS_TIMEOUT; }

/* A world that announces impossible tasks (an unknown success rule among them), another
 * world's task, a task its observations do not fit (45 x 20: the encoder's 900 pixels, not
 * the images' 30 x 30; as an older world's task_t) and then a change of task (of the step
 * cap, of the success rule): each refused and counted, no episode before a possible task, no
 * action on an observation that does not fit it, the task2_t of the same maze taken as the
 * same task, and a clean exit. */
START_TEST(agent_refuses_impossible_and_changed_tasks)
{
    char *argv[] = {"dfq-agent", "--mode", "async", "--episodes", "0", "--eval", "none", "--world", "fake",
                    "--task-timeout", "60", "--step-timeout", "60", "--status-interval", "0.2", "--quiet",
                    "--linger", "0", NULL};
    bus *b = open_bus("agent");
    lcm_subscribe(b->lcm, DFQ_CHANNEL_EPISODE_CONTROL, on_control, b);
    lcm_subscribe(b->lcm, DFQ_CHANNEL_ACTION, on_action, b);
    b->auto_serve = 1;
    pid_t pid = spawn(DFQ_AGENT_BIN, argv);
    ck_assert_msg(wait_count(b, &b->n_status, 0, 5000) == 0, "no heartbeat from dfq-agent");
    fresh_status(b);
    dfq_status_t s0 = b->st;
    void (*impossible[])(dfq_task2_t *) = {no_actions, too_many_starts, unknown_success_rule};
    for (int i = 0; i < 3; i++) {
        publish_task(b, "fake", 30, 30, impossible[i]);
        fresh_status(b);
        ck_assert_int_eq(b->st.dropped_malformed - s0.dropped_malformed, i + 1);
    }
    publish_task(b, "other", 30, 30, NULL); /* not the world it waits for */
    fresh_status(b);
    ck_assert_int_eq(b->st.unknown - s0.unknown, 1);
    drain(b, 300);
    ck_assert_int_eq(b->n_controls, 0);
    ck_assert_msg(strstr(b->detail, "idle"), "detail: %s", b->detail);

    /* a possible task whose image size the observations do not have, from an older world */
    publish_old_task(b, "fake", 45, 20);
    ck_assert_msg(wait_count(b, &b->n_controls, 0, 5000) == 0, "no episode after a possible task");
    drain(b, 300);
    fresh_status(b);
    ck_assert_int_eq(b->st.dropped_malformed - s0.dropped_malformed, 4); /* the one observation */
    ck_assert_int_eq(b->n_controls, 1);
    ck_assert_int_eq(b->n_actions, 0);

    /* a change of task: refused, the first holds (its observations still do not fit) */
    fresh_status(b);
    dfq_status_t s1 = b->st;
    publish_task(b, "fake", 45, 20, another_step_cap);
    fresh_status(b);
    ck_assert_int_eq(b->st.dropped_malformed - s1.dropped_malformed, 1);
    publish_task(b, "fake", 45, 20, timeout_rule);
    fresh_status(b);
    ck_assert_int_eq(b->st.dropped_malformed - s1.dropped_malformed, 2);
    publish_task(b, "fake", 45, 20, NULL); /* the same task again (a task2_t): nothing to refuse */
    fresh_status(b);
    ck_assert_int_eq(b->st.dropped_malformed - s1.dropped_malformed, 2);
    ck_assert_int_eq(b->n_actions, 0);
    stop(b, pid, "dfq-agent");
}
END_TEST

static void three_actions(dfq_task2_t *t) { t->num_actions = 3; }

/* A --model that acts with 4 actions in a world whose task has 3: a clear error, exit 1. */
START_TEST(agent_refuses_a_model_with_other_actions)
{
    uint8_t *file = NULL;
    size_t len = 0;
    untrained_model(&file, &len);
    char path[64], out[96], cmd[256];
    snprintf(path, sizeof path, "/tmp/dfq_test_actions_%ld.dfq", (long)getpid());
    snprintf(out, sizeof out, "/tmp/dfq_test_actions_%ld.err", (long)getpid());
    ck_assert_int_eq(dfq_model_write_file(path, file, len), 0);
    dfq_free(file);
    char *argv[] = {"dfq-agent", "--model", path, "--world", "fake", "--episodes", "1", "--eval", "none",
                    "--quiet", "--linger", "0", NULL};
    bus *b = open_bus("agent");
    pid_t pid = child_spawn(DFQ_AGENT_BIN, argv, out); /* the agent with its stderr in `out` */
    ck_assert_int_gt(pid, 0);
    running = pid;
    int st = 0;
    pid_t done = 0;
    for (int k = 0; k < 100 && (done = waitpid(pid, &st, WNOHANG)) == 0; k++) {
        publish_task(b, "fake", 30, 30, three_actions);
        drain(b, 100);
    }
    ck_assert_msg(done == pid, "the agent did not stop");
    running = 0;
    lcm_destroy(b->lcm);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 1, "exit status %d, want 1", st);
    snprintf(cmd, sizeof cmd, "grep -q \"has 3 actions, but the policy (%s) acts with 4\" '%s'", path, out);
    ck_assert_msg(system(cmd) == 0, "no clear error in %s", out);
    unlink(path);
    unlink(out);
}
END_TEST

/* No world announces a task: the agent gives up after --task-timeout, names the world it
 * waited for and exits 1. */
START_TEST(agent_without_a_task_names_the_world)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd,
             "'%s' --world nowhere --task-timeout 0.3 --episodes 1 --eval none --quiet --linger 0 2>&1 | "
             "grep -q \"no possible task from world 'nowhere'\"",
             DFQ_AGENT_BIN);
    ck_assert_msg(system(cmd) == 0, "no message naming the world");
    snprintf(cmd, sizeof cmd, "'%s' --world nowhere --task-timeout 0.3 --episodes 1 --eval none --quiet --linger 0 "
             "> /dev/null 2>&1", DFQ_AGENT_BIN);
    int st = system(cmd);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 1, "exit status %d, want 1", st);
}
END_TEST

START_TEST(agent_command_lines)
{
    const char *bad[] = {"--epsilon 2", "--mode fast", "--frobnicate 1", "--evaluate 3 --eval none"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        check_usage_error(DFQ_AGENT_BIN, bad[i]);
    check_help_mentions(DFQ_AGENT_BIN, "--lcm-url");
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("agent_inputs");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_checked_fixture(tc, NULL, kill_daemon);
    tcase_add_test(tc, agent_survives_bad_observations_models_and_no_trainer);
    tcase_add_test(tc, agent_refuses_impossible_and_changed_tasks);
    tcase_add_test(tc, agent_without_a_task_names_the_world);
    tcase_add_test(tc, agent_refuses_a_model_with_other_actions);
    tcase_add_test(tc, agent_command_lines);
    suite_add_tcase(s, tc);
    return s;
}
