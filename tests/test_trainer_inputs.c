/* test_trainer_inputs.c: bad input to dfq-trainer, run by ctest inside a private network
 * namespace. The test plays an agent and a fleet's robots over LCM (daemon_peer.h):
 * transitions good, truncated, with forged lengths, the wrong image size, impossible values,
 * out of order, duplicated, foreign and oversized; model requests for models that do not
 * exist; robots' transitions interleaved, with gaps, re-sends, bad names and versions; a
 * resumed log with a gap that a late copy fills. Every bad message must be counted in
 * status_t and dropped, the trainer must keep working, its log hold every transition once,
 * and it must exit cleanly on SIGTERM. Also the trainer's and dfq-log's bad command lines. */
#include "dfq_check.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "daemon_peer.h"
#include "dfq_channels.h"
#include "dfq_eventlog.h"
#include "dfq_proto.h"
#include "dfq_world.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_transition_t.h"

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

static void on_state(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    bus *b = user;
    if (dfq_trainer_state_t_decode(rbuf->data, 0, (int)rbuf->data_size, &b->ts) >= 0)
        b->n_states++;
}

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

START_TEST(trainer_and_log_command_lines)
{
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
                            {DFQ_TRAINER_BIN, ""}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        check_usage_error(bad[i][0], bad[i][1]);
    check_help_mentions(DFQ_TRAINER_BIN, "--lcm-url");
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("trainer_inputs");
    TCase *tc = tcase_create("core");
    tcase_set_timeout(tc, 120);
    tcase_add_checked_fixture(tc, NULL, kill_daemon);
    tcase_add_test(tc, trainer_drops_and_counts_bad_transitions);
    tcase_add_test(tc, trainer_keeps_each_robot_contiguous);
    tcase_add_test(tc, trainer_fills_a_gap_of_its_log);
    tcase_add_test(tc, trainer_and_log_command_lines);
    suite_add_tcase(s, tc);
    return s;
}
