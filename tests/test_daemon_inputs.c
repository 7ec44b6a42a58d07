/* test_daemon_inputs.c: bad input to dfq-trainer and dfq-agent, run by ctest inside a private
 * network namespace. The test plays the other side of each daemon over LCM: for the trainer
 * an agent (transitions: good, truncated, forged lengths, wrong image size, impossible values,
 * out of order, duplicates, foreign and oversized messages, model requests for models that do
 * not exist); for the agent a world and a trainer (no trainer at first, observations of the
 * wrong size, cut, foreign or out of order, a model_t that fails its checksum, a model whose
 * chunks do not match the announced CRC, then a good model) and a world announcing impossible
 * tasks, tasks of another world, a task its observations do not fit and a change of task, or
 * no task at all. Every bad message must be counted
 * in status_t and dropped, and the daemons must keep working and exit cleanly on SIGTERM. */
#include "dfq_check.h"
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_crc32.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_loop.h"
#include "dfq_model.h"
#include "dfq_proto.h"
#include "dfq_task.h"
#include "dfq_world.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_task2_t.h"
#include "lcmtypes/dfq_task_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_transition_t.h"

typedef struct bus {
    lcm_t *lcm;
    const char *daemon; /* whose status we follow */
    int n_status;
    dfq_status_t st;
    char detail[256];
    int64_t next_request;
    /* the trainer's acknowledgements */
    int n_states;
    dfq_trainer_state_t ts;
    /* the fake world */
    int auto_serve;
    dfq_world_episode ep;
    int64_t episode;
    int n_controls, n_actions;
    dfq_action_t action; /* the last one */
    /* what the agent publishes */
    int64_t n_transitions, max_seq, contig; /* contig: 1..contig all seen (as a trainer acknowledges) */
    uint8_t seen[1 << 16];
    int auto_ack;          /* acknowledge 1..contig as the trainer would */
    dfq_trainer_state_t ack;
    int n_requests;
    dfq_model_request_t request;
    /* a model served in chunks on request, as the trainer does */
    const uint8_t *serve;
    size_t serve_len;
    int64_t serve_id;
} bus;

static int64_t mono_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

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

static void on_state(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bus *b = user;
    if (dfq_trainer_state_t_decode(rbuf->data, 0, (int)rbuf->data_size, &b->ts) >= 0)
        b->n_states++;
}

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

static int wait_count(bus *b, const int *counter, int before, int timeout_ms)
{
    int64_t end = mono_us() + (int64_t)timeout_ms * 1000;
    while (*counter <= before) {
        int64_t left = end - mono_us();
        if (left <= 0)
            return -1;
        lcm_handle_timeout(b->lcm, (int)(left / 1000) + 1);
    }
    return 0;
}

static void drain(bus *b, int ms)
{
    int64_t end = mono_us() + (int64_t)ms * 1000;
    while (mono_us() < end)
        lcm_handle_timeout(b->lcm, 10);
}

static void fresh_status(bus *b)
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

static bus *open_bus(const char *daemon)
{
    static bus b;
    memset(&b, 0, sizeof b);
    b.daemon = daemon;
    b.lcm = lcm_create(NULL);
    ck_assert_ptr_nonnull(b.lcm);
    lcm_subscribe(b.lcm, DFQ_CHANNEL_STATUS, on_status, &b);
    return &b;
}

static pid_t running = 0; /* the daemon under test, killed by the fixture if a check fails */

static void kill_daemon(void)
{
    if (running > 0) {
        kill(running, SIGKILL);
        waitpid(running, NULL, 0);
    }
    running = 0;
}

/* A status_request_t whose string length is negative: lcm-gen's decoder would memcpy
 * (size_t)-16 bytes (found by fuzzing, issue 9). */
static void publish_poisoned_status_request(bus *b)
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

static void stop(bus *b, pid_t pid, const char *name)
{
    lcm_destroy(b->lcm);
    ck_assert_int_eq(kill(pid, SIGTERM), 0);
    int st;
    ck_assert_int_eq(waitpid(pid, &st, 0), pid);
    running = 0;
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 0, "%s did not exit cleanly (status %d)", name, st);
}

static pid_t spawn(const char *bin, char *const argv[])
{
    pid_t pid = fork();
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        execv(bin, argv);
        _exit(127);
    }
    ck_assert_int_gt(pid, 0);
    running = pid;
    return pid;
}

static uint8_t px1[900], px2[900];

static uint8_t *transition_bytes(int64_t seq, int *size, int action, double reward, int side)
{
    static uint8_t big1[1600], big2[1600];
    int n = side * side;
    dfq_observation_t o1 = {0, 1, (int32_t)seq - 1, -1, 0, 0, 0, side, side, n, side == 30 ? px1 : big1, 0, 5, 0, 0, 0};
    dfq_observation_t o2 = {0, 1, (int32_t)seq, 0, -1, 0, 0, side, side, n, side == 30 ? px2 : big2, 0, 5, 0, 0, 0};
    for (int i = 0; i < 900; i++) {
        px1[i] = (uint8_t)(seq + i);
        px2[i] = (uint8_t)(seq * 3 + i);
    }
    dfq_transition_t t = {0, seq, o1, (int8_t)action, reward, o2, 0, 0};
    *size = dfq_transition_t_encoded_size(&t);
    uint8_t *buf = malloc((size_t)*size);
    ck_assert_ptr_nonnull(buf);
    ck_assert_int_eq(dfq_transition_t_encode(buf, 0, *size, &t), *size);
    return buf;
}

static void send_transition(bus *b, int64_t seq)
{
    int size;
    uint8_t *buf = transition_bytes(seq, &size, 1, -1.0, 30);
    ck_assert_int_eq(lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, buf, (unsigned)size), 0);
    free(buf);
}

static void wait_stored(bus *b, int64_t seq)
{
    for (int k = 0; k < 200 && !(b->n_states && b->ts.stored_seq >= seq); k++)
        wait_count(b, &b->n_states, b->n_states, 100);
    ck_assert_int_eq(b->ts.stored_seq, seq);
}

typedef struct seqs {
    int64_t seq[16];
    int n;
} seqs;

static int collect_seqs(void *user, const dfq_eventlog_event *ev)
{
    seqs *s = user;
    dfq_proto_transition t;
    if (!strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) && !dfq_proto_parse_transition(ev->data, ev->size, &t) &&
        s->n < 16)
        s->seq[s->n++] = t.seq;
    return 0;
}

static void publish_task(bus *b, const char *world, int width, int height, void (*forge)(dfq_task2_t *));

/* dfq-trainer on the run folder dir (no autoencoder training), once it acknowledges, told the
 * maze's task (it stores no transition before its task). */
static bus *start_trainer(char *dir, pid_t *pid)
{
    char *argv[] = {"dfq-trainer", "--run", dir, "--first-training", "100000", "--status-interval", "0.2",
                    "--state-interval", "0.1", "--quiet", NULL};
    *pid = spawn(DFQ_TRAINER_BIN, argv);
    bus *b = open_bus("trainer");
    lcm_subscribe(b->lcm, DFQ_CHANNEL_TRAINER_STATE, on_state, b);
    ck_assert_msg(wait_count(b, &b->n_states, 0, 5000) == 0, "dfq-trainer did not come up");
    publish_task(b, "test", DFQ_WORLD_IMAGE_SIDE, DFQ_WORLD_IMAGE_SIDE, NULL);
    return b;
}

START_TEST(trainer_drops_and_counts_bad_transitions)
{
    char dir[64], log[128];
    snprintf(dir, sizeof dir, "/tmp/dfq_test_inputs_%ld", (long)getpid());
    pid_t pid;
    bus *b = start_trainer(dir, &pid);
    ck_assert_int_eq(b->ts.stored_seq, 0);
    send_transition(b, 1);
    wait_stored(b, 1);
    fresh_status(b);
    dfq_status_t s0 = b->st;

    int size;
    uint8_t *good = transition_bytes(2, &size, 1, -1.0, 30);
    /* malformed: cut short; a forged pixel count; 20 x 20 images; action 7; NaN reward */
    lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, good, (unsigned)size - 100);
    uint8_t keep = good[63];
    good[63] = 0x7f;
    lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, good, (unsigned)size);
    good[63] = keep;
    int n;
    uint8_t *bad = transition_bytes(2, &n, 1, -1.0, 20);
    lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, bad, (unsigned)n);
    free(bad);
    /* oversized: 40 x 40 images make a transition larger than any of 30 x 30 images */
    bad = transition_bytes(2, &n, 1, -1.0, 40);
    lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, bad, (unsigned)n);
    free(bad);
    bad = transition_bytes(2, &n, 7, -1.0, 30);
    lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, bad, (unsigned)n);
    free(bad);
    bad = transition_bytes(2, &n, 1, NAN, 30);
    lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, bad, (unsigned)n);
    free(bad);
    /* unknown: another type on the channel; oversized */
    dfq_action_t act = {0, 1, 0, 2};
    dfq_action_t_publish(b->lcm, DFQ_CHANNEL_TRANSITION, &act);
    uint8_t *huge = calloc(1, 20000);
    memcpy(huge, good, 8);
    lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, huge, 20000);
    free(huge);
    /* out of sequence: seq 5 before 2; and a request for a model that does not exist */
    send_transition(b, 5);
    dfq_model_request_t req = {0, 3, 0, 1000};
    dfq_model_request_t_publish(b->lcm, DFQ_CHANNEL_MODEL_REQUEST, &req);
    /* malformed request: negative offset */
    dfq_model_request_t neg = {0, 0, -5, 1000};
    dfq_model_request_t_publish(b->lcm, DFQ_CHANNEL_MODEL_REQUEST, &neg);
    /* a duplicate (a re-send): acknowledged again, not an error */
    send_transition(b, 1);
    publish_poisoned_status_request(b);
    fresh_status(b);
    ck_assert_int_eq(b->st.dropped_malformed - s0.dropped_malformed, 7);
    ck_assert_int_eq(b->st.unknown - s0.unknown, 1);
    ck_assert_int_eq(b->st.dropped_oversized - s0.dropped_oversized, 2);
    ck_assert_int_eq(b->st.dropped_out_of_sequence - s0.dropped_out_of_sequence, 2);
    ck_assert_msg(strstr(b->detail, "1 duplicates"), "detail: %s", b->detail);
    /* the gap (5 arrived while 2 was expected: 2..4 lost or late) is reported on DFQ_STATUS */
    ck_assert_msg(strstr(b->detail, "1 gaps (last: 5 while 2 expected)"), "detail: %s", b->detail);
    ck_assert_int_eq(b->ts.stored_seq, 1);

    /* still working: 2 and 3 are stored */
    lcm_publish(b->lcm, DFQ_CHANNEL_TRANSITION, good, (unsigned)size);
    free(good);
    send_transition(b, 3);
    wait_stored(b, 3);
    stop(b, pid, "dfq-trainer");

    /* the log holds 1, 2, 3 exactly once */
    snprintf(log, sizeof log, "%s/transitions.lcmlog", dir);
    seqs s = {{0}, 0};
    ck_assert_int_eq(dfq_eventlog_scan(log, collect_seqs, &s, NULL), 0);
    ck_assert_int_eq(s.n, 3);
    for (int i = 0; i < 3; i++)
        ck_assert_int_eq(s.seq[i], i + 1);
    char cmd[256];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

/* A fleet's robots (fleet_transition_t, robot_ack_t): the last acknowledgement's bytes. */
static uint8_t ack_raw[8192];
static size_t ack_size;
static int n_acks;

static void on_robot_ack(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    if (rbuf->data_size <= sizeof ack_raw) {
        memcpy(ack_raw, rbuf->data, rbuf->data_size);
        ack_size = rbuf->data_size;
        n_acks++;
    }
}

/* Robot robot's stored count in the last robot_ack_t: -1 if not listed, -2 if none yet. */
static int64_t acked(const char *robot)
{
    dfq_proto_robot_ack a;
    if (!ack_size || dfq_proto_parse_robot_ack(ack_raw, ack_size, &a) || dfq_proto_robot_ack_check(&a))
        return -2;
    int32_t i = dfq_proto_robot_ack_find(&a, robot);
    return i < 0 ? -1 : dfq_proto_robot_ack_stored(&a, i);
}

static void wait_acked(bus *b, const char *robot, int64_t n)
{
    for (int k = 0; k < 100 && acked(robot) != n; k++)
        wait_count(b, &n_acks, n_acks, 100);
    ck_assert_int_eq(acked(robot), n);
}

/* Robot robot's transition q (of version version) on DFQ_FLEET_TRANSITION. */
static void send_fleet(bus *b, const char *robot, int64_t q, int32_t version)
{
    dfq_observation_t o1 = {0, 1, (int32_t)q - 1, -1, 0, 0, 0, 30, 30, 900, px1, 0, 5, 0, 0, 0};
    dfq_observation_t o2 = {0, 1, (int32_t)q, 0, -1, 0, 0, 30, 30, 900, px2, 0, 5, 0, 0, 0};
    dfq_fleet_transition_t f = {0, version, (char *)robot, q, {0, 0, o1, 1, -1.0, o2, 0, 0}};
    ck_assert_int_eq(dfq_fleet_transition_t_publish(b->lcm, DFQ_CHANNEL_FLEET_TRANSITION, &f), 0);
}

/* Two robots' transitions interleaved: each robot's stored contiguous and acknowledged on its
 * own (a robot's gap, duplicate, bad name or version counted), the log rebuilt per robot by a
 * restarted trainer. */
START_TEST(trainer_keeps_each_robot_contiguous)
{
    char dir[64], cmd[512];
    snprintf(dir, sizeof dir, "/tmp/dfq_test_fleet_%ld", (long)getpid());
    pid_t pid;
    bus *b = start_trainer(dir, &pid);
    lcm_subscribe(b->lcm, DFQ_CHANNEL_ROBOT_ACK, on_robot_ack, NULL);
    send_fleet(b, "robot-a", 1, 1);
    send_fleet(b, "robot-b", 1, 1);
    send_fleet(b, "robot-a", 2, 1);
    wait_acked(b, "robot-a", 2);
    ck_assert_int_eq(acked("robot-b"), 1);
    ck_assert_int_eq(acked("robot-c"), -1);
    fresh_status(b);
    dfq_status_t s0 = b->st;
    send_fleet(b, "robot-a", 4, 1); /* robot-a's 3 is missing: dropped, sent again later */
    send_fleet(b, "robot-b", 1, 1); /* a re-send */
    send_fleet(b, "robot c", 2, 1); /* no robot's name */
    send_fleet(b, "robot-b", 2, 2); /* a version the trainer does not know */
    int size;
    uint8_t *plain = transition_bytes(1, &size, 1, -1.0, 30); /* another type on the channel */
    lcm_publish(b->lcm, DFQ_CHANNEL_FLEET_TRANSITION, plain, (unsigned)size);
    free(plain);
    fresh_status(b);
    ck_assert_int_eq(b->st.dropped_out_of_sequence - s0.dropped_out_of_sequence, 1);
    ck_assert_int_eq(b->st.dropped_malformed - s0.dropped_malformed, 2);
    ck_assert_int_eq(b->st.unknown - s0.unknown, 1);
    ck_assert_msg(strstr(b->detail, "1 duplicates"), "detail: %s", b->detail);
    send_fleet(b, "robot-a", 3, 1);
    send_fleet(b, "robot-a", 4, 1);
    wait_acked(b, "robot-a", 4);
    ck_assert_int_eq(acked("robot-b"), 1);
    ck_assert_int_eq(b->ts.stored_seq, 5); /* the trainer's own order: all robots' */
    stop(b, pid, "dfq-trainer");
    ack_size = 0;
    b = start_trainer(dir, &pid); /* the log gives every robot its numbers back */
    lcm_subscribe(b->lcm, DFQ_CHANNEL_ROBOT_ACK, on_robot_ack, NULL);
    wait_acked(b, "robot-a", 4);
    ck_assert_int_eq(acked("robot-b"), 1);
    send_fleet(b, "robot-b", 2, 1);
    wait_acked(b, "robot-b", 2);
    stop(b, pid, "dfq-trainer");
    snprintf(cmd, sizeof cmd, "'%s' check '%s/transitions.lcmlog' | grep -q 'robot robot-a: contiguous 1..4, highest 4'",
             DFQ_LOG_BIN, dir);
    ck_assert_msg(system(cmd) == 0, "dfq-log check: robot-a is not 1..4");
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

/* A trainer resumed from a log that lacks transition 3 (as after a recovery quarantined it)
 * stores a copy of 3 that arrives later (the gap is filled, in the log once), and takes a
 * second copy for a duplicate; new transitions go on after the highest. */
START_TEST(trainer_fills_a_gap_of_its_log)
{
    char dir[64], log[128], cmd[512];
    snprintf(dir, sizeof dir, "/tmp/dfq_test_gap_%ld", (long)getpid());
    snprintf(log, sizeof log, "%s/transitions.lcmlog", dir);
    ck_assert_int_eq(mkdir(dir, 0755), 0);
    dfq_eventlog *w = NULL;
    ck_assert_int_eq(dfq_eventlog_open(log, &w, NULL, NULL, 0), 0);
    for (int64_t q = 1; q <= 5; q++) {
        int size;
        uint8_t *buf = transition_bytes(q, &size, 1, -1.0, 30);
        if (q != 3)
            ck_assert_int_eq(dfq_eventlog_append(w, DFQ_CHANNEL_TRANSITION, q, buf, (size_t)size), 0);
        free(buf);
    }
    ck_assert_int_eq(dfq_eventlog_close(w), 0);
    pid_t pid;
    bus *b = start_trainer(dir, &pid);
    ck_assert_int_eq(b->ts.stored_seq, 5);
    fresh_status(b);
    ck_assert_msg(strstr(b->detail, "1 missing, 0 filled"), "detail: %s", b->detail);
    send_transition(b, 3);
    fresh_status(b);
    ck_assert_msg(strstr(b->detail, "0 duplicates") && strstr(b->detail, "0 missing, 1 filled"), "detail: %s",
                  b->detail);
    send_transition(b, 3);
    send_transition(b, 6);
    wait_stored(b, 6);
    fresh_status(b);
    ck_assert_msg(strstr(b->detail, "1 duplicates") && strstr(b->detail, "0 missing, 1 filled"), "detail: %s",
                  b->detail);
    stop(b, pid, "dfq-trainer");

    /* every transition once: 1, 2, 4, 5 as they were, then 3 and 6 */
    seqs s = {{0}, 0};
    ck_assert_int_eq(dfq_eventlog_scan(log, collect_seqs, &s, NULL), 0);
    ck_assert_int_eq(s.n, 6);
    const int64_t want[] = {1, 2, 4, 5, 3, 6};
    for (int i = 0; i < 6; i++)
        ck_assert_int_eq(s.seq[i], want[i]);
    snprintf(cmd, sizeof cmd, "'%s' check '%s' > /dev/null 2>&1", DFQ_LOG_BIN, log);
    ck_assert_msg(system(cmd) == 0, "dfq-log check: the log is not clean");
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

/* The fake world's task: the maze in width x height images from world `world`, changed by
 * `forge` (may be NULL) before it is published. */
static void publish_task(bus *b, const char *world, int width, int height, void (*forge)(dfq_task2_t *))
{
    static dfq_proto_task_message m;
    ck_assert_int_eq(dfq_proto_task_describe(&m, dfq_task_maze(), width, height, world), 0);
    if (forge)
        forge(&m.msg);
    ck_assert_int_eq(dfq_task2_t_publish(b->lcm, DFQ_CHANNEL_TASK, &m.msg), 0);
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
    pid_t pid = fork();
    if (pid == 0) { /* the agent with its stderr in `out` */
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (!freopen(out, "w", stderr))
            _exit(126);
        execv(DFQ_AGENT_BIN, argv);
        _exit(127);
    }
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

START_TEST(command_lines)
{
    char cmd[512];
    const char *bad[][2] = {{DFQ_TRAINER_BIN, "--grid 0 --run /tmp"},
                            {DFQ_TRAINER_BIN, "--updates sometimes --run /tmp"},
                            {DFQ_TRAINER_BIN, "--seed"},
                            {DFQ_TRAINER_BIN, "--replay x.lcmlog --run /tmp"},
                            {DFQ_LOG_BIN, ""},
                            {DFQ_LOG_BIN, "frobnicate x.lcmlog"},
                            {DFQ_LOG_BIN, "check"},
                            {DFQ_LOG_BIN, "replay x.lcmlog"},
                            {DFQ_LOG_BIN, "check x.lcmlog --run /tmp"},
                            {DFQ_LOG_BIN, "replay x.lcmlog --run /tmp --updates sometimes"},
                            {DFQ_LOG_BIN, "check-models /tmp --allow-gaps"},
                            {DFQ_TRAINER_BIN, ""},
                            {DFQ_AGENT_BIN, "--epsilon 2"},
                            {DFQ_AGENT_BIN, "--mode fast"},
                            {DFQ_AGENT_BIN, "--frobnicate 1"},
                            {DFQ_AGENT_BIN, "--evaluate 3 --eval none"}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        snprintf(cmd, sizeof cmd, "'%s' %s > /dev/null 2>&1", bad[i][0], bad[i][1]);
        int st = system(cmd);
        ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 2, "'%s' exited %d, want 2", cmd, st);
    }
    snprintf(cmd, sizeof cmd, "'%s' --help | grep -q -- --lcm-url", DFQ_TRAINER_BIN);
    ck_assert_int_eq(system(cmd), 0);
    snprintf(cmd, sizeof cmd, "'%s' --help | grep -q -- --lcm-url", DFQ_AGENT_BIN);
    ck_assert_int_eq(system(cmd), 0);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("daemon_inputs");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_checked_fixture(tc, NULL, kill_daemon);
    tcase_add_test(tc, trainer_drops_and_counts_bad_transitions);
    tcase_add_test(tc, trainer_keeps_each_robot_contiguous);
    tcase_add_test(tc, trainer_fills_a_gap_of_its_log);
    tcase_add_test(tc, agent_survives_bad_observations_models_and_no_trainer);
    tcase_add_test(tc, agent_refuses_impossible_and_changed_tasks);
    tcase_add_test(tc, agent_without_a_task_names_the_world);
    tcase_add_test(tc, agent_refuses_a_model_with_other_actions);
    tcase_add_test(tc, command_lines);
    suite_add_tcase(s, tc);
    return s;
}
