/* test_proto.c: the agent-trainer protocol (daemons/protocol/dfq_proto): every message view
 * against lcm-gen's encoders (all fields, every truncation, forged lengths, trailing bytes,
 * another type's fingerprint) with a fleet's transitions and acknowledgements, the value
 * checks of a transition, the episode boundaries that
 * schedule the trainer's updates, and the transition log: durable appends read back in order,
 * a torn last event cut off on reopening, appends after it readable. */
#include "dfq_check.h"
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_proto.h"
#include "lcmtypes/dfq_evaluation_t.h"
#include "lcmtypes/dfq_fleet_transition_t.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_robot_ack_t.h"
#include "lcmtypes/dfq_transition_t.h"

static uint8_t px_a[900], px_b[900];

static dfq_observation_t obs(int64_t episode, int32_t step, uint8_t *px, int seed)
{
    for (int i = 0; i < 900; i++)
        px[i] = (uint8_t)(seed * 37 + i * 11);
    dfq_observation_t o = {1000 + seed, episode, step, (int8_t)(step ? 2 : -1), step ? -1.0 : 0.0, 0, 0,
                           30, 30, 900, px, 0.1, 5, 1, 0.5 + seed, 5.5 - seed};
    return o;
}

static uint8_t *encode_transition(const dfq_transition_t *t, int *size)
{
    *size = dfq_transition_t_encoded_size(t);
    uint8_t *b = malloc((size_t)*size);
    ck_assert_ptr_nonnull(b);
    ck_assert_int_eq(dfq_transition_t_encode(b, 0, *size, t), *size);
    return b;
}

static dfq_transition_t transition(int64_t seq, int64_t episode, int32_t step, int terminal, int timeout)
{
    dfq_transition_t t = {77, seq, obs(episode, step, px_a, 1), 3, -1.0, obs(episode, step + 1, px_b, 2),
                          (int8_t)terminal, (int8_t)timeout};
    t.next_observation.terminal = (int8_t)terminal;
    t.next_observation.timeout = (int8_t)timeout;
    return t;
}

START_TEST(transition_view_matches_the_generated_encoder)
{
    dfq_transition_t t = transition(12345678901LL, 7, 4, 1, 0);
    int size;
    uint8_t *b = encode_transition(&t, &size);
    ck_assert_int_eq(size, 179 + 900 + 900);
    dfq_proto_transition v;
    ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), 0);
    ck_assert_int_eq(v.utime, 77);
    ck_assert_int_eq(v.seq, 12345678901LL);
    ck_assert_int_eq(v.action, 3);
    ck_assert_double_eq(v.reward, -1.0);
    ck_assert(v.terminal && !v.timeout);
    ck_assert_int_eq(v.obs.episode, 7);
    ck_assert_int_eq(v.obs.step, 4);
    ck_assert_int_eq(v.obs.last_action, 2);
    ck_assert_int_eq(v.obs.width, 30);
    ck_assert_int_eq(v.obs.num_pixels, 900);
    ck_assert_mem_eq(v.obs.pixels, px_a, 900);
    ck_assert_mem_eq(v.next.pixels, px_b, 900);
    ck_assert_int_eq(v.next.step, 5);
    ck_assert(v.next.terminal);
    ck_assert_double_eq(v.obs.noise_sigma, 0.1);
    ck_assert_int_eq(v.obs.pixels_per_metre, 5);
    ck_assert(v.obs.has_true_state);
    ck_assert_double_eq(v.obs.true_x, 1.5);
    ck_assert_double_eq(v.next.true_y, 3.5);
    ck_assert_ptr_null(dfq_proto_transition_check(&v, 900));
    /* the agent numbers transitions in place: the field sits at the documented offset */
    for (int i = 0; i < 8; i++)
        b[DFQ_PROTO_TRANSITION_SEQ_OFFSET + i] = (uint8_t)(i == 7 ? 42 : 0);
    dfq_transition_t back;
    ck_assert_int_eq(dfq_transition_t_decode(b, 0, size, &back), size);
    ck_assert_int_eq(back.seq, 42);
    dfq_transition_t_decode_cleanup(&back);

    /* every cut, one byte too many, another fingerprint: rejected */
    for (int cut = 0; cut < size; cut++)
        ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)cut, &v), DFQ_ERR_MALFORMED);
    uint8_t *longer = malloc((size_t)size + 1);
    memcpy(longer, b, (size_t)size);
    longer[size] = 0;
    ck_assert_int_eq(dfq_proto_parse_transition(longer, (size_t)size + 1, &v), DFQ_ERR_MALFORMED);
    free(longer);
    b[0] ^= 1;
    ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), DFQ_ERR_MALFORMED);
    b[0] ^= 1;
    /* forged pixel counts of the first observation (at 8 + 8 + 8 + 39): huge, negative, a bit
     * more than there is */
    static const uint8_t forged[][4] = {{0x7f, 0xff, 0xff, 0xff}, {0xff, 0xff, 0xff, 0xf0}, {0, 0, 0x07, 0x85}};
    for (int k = 0; k < 3; k++) {
        uint8_t keep[4];
        memcpy(keep, b + 63, 4);
        memcpy(b + 63, forged[k], 4);
        ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), DFQ_ERR_MALFORMED);
        memcpy(b + 63, keep, 4);
    }
    ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), 0);
    ck_assert_int_eq(dfq_proto_parse_transition(NULL, 0, &v), DFQ_ERR_MALFORMED);
    free(b);
}
END_TEST

START_TEST(transition_values_are_checked)
{
    dfq_proto_transition v;
    int size;
    const char *why;
#define CHECK_SPOILED(stmt, expect_substring)                                                      \
    do {                                                                                           \
        dfq_transition_t t = transition(5, 1, 0, 0, 0);                                            \
        stmt;                                                                                      \
        uint8_t *b = encode_transition(&t, &size);                                                 \
        ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), 0);                      \
        why = dfq_proto_transition_check(&v, 900);                                                 \
        ck_assert_msg(why && strstr(why, expect_substring), "got '%s', want '%s'", why ? why : "(accepted)", \
                      expect_substring);                                                           \
        free(b);                                                                                   \
    } while (0)
    CHECK_SPOILED(t.seq = 0, "sequence");
    CHECK_SPOILED(t.action = 16, "action");
    CHECK_SPOILED(t.action = -1, "action");
    CHECK_SPOILED(t.reward = NAN, "reward");
    CHECK_SPOILED(t.reward = INFINITY, "reward");
    CHECK_SPOILED((t.observation.num_pixels = 899, t.observation.width = 31, t.observation.height = 29), "size");
    CHECK_SPOILED((t.next_observation.width = 45, t.next_observation.height = 21), "width x height");
    CHECK_SPOILED(t.observation.terminal = 1, "already ended");
    /* a 40 x 40 image where 30 x 30 is expected */
    uint8_t big[1600];
    memset(big, 9, sizeof big);
    CHECK_SPOILED((t.next_observation.pixels = big, t.next_observation.num_pixels = 1600,
                   t.next_observation.width = 40, t.next_observation.height = 40),
                  "wrong size");
#undef CHECK_SPOILED
    /* and the same transition for a trainer of 1600-pixel images is the wrong size too */
    dfq_transition_t t = transition(5, 1, 0, 0, 0);
    uint8_t *b = encode_transition(&t, &size);
    ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), 0);
    ck_assert_ptr_null(dfq_proto_transition_check(&v, 900));
    ck_assert_ptr_nonnull(dfq_proto_transition_check(&v, 1600));
    free(b);
}
END_TEST

static uint8_t *encode_fleet(const dfq_fleet_transition_t *f, int *size)
{
    *size = dfq_fleet_transition_t_encoded_size(f);
    uint8_t *b = malloc((size_t)*size);
    ck_assert_ptr_nonnull(b);
    ck_assert_int_eq(dfq_fleet_transition_t_encode(b, 0, *size, f), *size);
    return b;
}

/* A big-endian int64 at p. */
static int64_t be64(const uint8_t *p)
{
    uint64_t v = 0;
    for (int i = 0; i < 8; i++)
        v = (v << 8) | p[i];
    return (int64_t)v;
}

START_TEST(fleet_transition_view_matches_the_generated_encoder)
{
    dfq_fleet_transition_t f = {99, DFQ_FLEET_TRANSITION_T_VERSION, "robot-12", 4242, transition(0, 7, 4, 0, 1)};
    int size;
    uint8_t *b = encode_fleet(&f, &size);
    ck_assert_int_eq(size, 179 + 900 + 900 + 8 + 4 + 4 + 9 + 8);
    dfq_proto_transition v;
    ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), 0);
    ck_assert_str_eq(v.robot, "robot-12");
    ck_assert_int_eq(v.version, 1);
    ck_assert_int_eq(v.robot_seq, 4242);
    ck_assert_int_eq(v.seq, 0);
    ck_assert_int_eq(v.utime, 77); /* the transition's own time */
    ck_assert(v.timeout && !v.terminal);
    ck_assert_int_eq(v.action, 3);
    ck_assert_mem_eq(v.obs.pixels, px_a, 900);
    ck_assert_mem_eq(v.next.pixels, px_b, 900);
    ck_assert_ptr_null(dfq_proto_transition_check(&v, 900)); /* seq 0: as sent by a robot */
    /* the robot's and the trainer's numbers sit where the view and the agent say */
    ck_assert_uint_eq(v.robot_seq_offset, dfq_proto_fleet_robot_seq_offset("robot-12"));
    ck_assert_int_eq(be64(b + v.robot_seq_offset), 4242);
    ck_assert_int_eq(be64(b + v.seq_offset), 0);
    for (int i = 0; i < 8; i++)
        b[v.seq_offset + (size_t)i] = (uint8_t)(i == 7 ? 5 : 0);
    dfq_fleet_transition_t back;
    ck_assert_int_eq(dfq_fleet_transition_t_decode(b, 0, size, &back), size);
    ck_assert_int_eq(back.transition.seq, 5);
    ck_assert_int_eq(back.robot_seq, 4242);
    dfq_fleet_transition_t_decode_cleanup(&back);
    /* every truncation and a trailing byte are refused, and so is a transition_t's fingerprint */
    for (int n = 0; n < size; n++)
        ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)n, &v), DFQ_ERR_MALFORMED);
    uint8_t *longer = malloc((size_t)size + 1);
    ck_assert_ptr_nonnull(longer);
    memcpy(longer, b, (size_t)size);
    longer[size] = 0;
    ck_assert_int_eq(dfq_proto_parse_transition(longer, (size_t)size + 1, &v), DFQ_ERR_MALFORMED);
    free(longer);
    /* the name's length forged beyond the bytes, or its NUL replaced */
    uint8_t save = b[20];
    b[20] = 0x7f;
    ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), DFQ_ERR_MALFORMED);
    b[20] = save;
    b[24 + 8] = 'x';
    ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), DFQ_ERR_MALFORMED);
    free(b);
    /* the values: another version, a robot seq below 1, names that are no robot's */
    const char *bad_names[] = {"", "robot 1", "r\tx", "0123456789012345678901234567890123456789012345678901234567890123"};
    for (int k = -1; k < 6; k++) {
        dfq_fleet_transition_t g = f;
        if (k == -1)
            g.version = 2;
        else if (k == 0)
            g.robot_seq = 0;
        else if (k == 1)
            g.transition.seq = -1;
        else
            g.robot = (char *)bad_names[k - 2];
        b = encode_fleet(&g, &size);
        ck_assert_int_eq(dfq_proto_parse_transition(b, (size_t)size, &v), 0);
        ck_assert_ptr_nonnull(dfq_proto_transition_check(&v, 900));
        free(b);
    }
    ck_assert_ptr_null(dfq_proto_robot_name_check("robot-1"));
    ck_assert_ptr_null(dfq_proto_robot_name_check("012345678901234567890123456789012345678901234567890123456789012"));
    ck_assert_ptr_nonnull(dfq_proto_robot_name_check(NULL));
}
END_TEST

START_TEST(robot_ack_view_and_checks)
{
    char *names[3] = {"robot-1", "robot-2", "arm"};
    int64_t stored[3] = {10, 0, 123456789012LL}, covered[3] = {7, 0, 5};
    dfq_robot_ack_t a = {55, DFQ_ROBOT_ACK_T_VERSION, 9, 3, names, stored, covered};
    int size = dfq_robot_ack_t_encoded_size(&a);
    uint8_t *b = malloc((size_t)size + 1);
    ck_assert_ptr_nonnull(b);
    ck_assert_int_eq(dfq_robot_ack_t_encode(b, 0, size, &a), size);
    dfq_proto_robot_ack v;
    ck_assert_int_eq(dfq_proto_parse_robot_ack(b, (size_t)size, &v), 0);
    ck_assert_ptr_null(dfq_proto_robot_ack_check(&v));
    ck_assert_int_eq(v.utime, 55);
    ck_assert_int_eq(v.model_id, 9);
    ck_assert_int_eq(v.num_robots, 3);
    ck_assert_int_eq(dfq_proto_robot_ack_find(&v, "arm"), 2);
    ck_assert_int_eq(dfq_proto_robot_ack_find(&v, "robot-3"), -1);
    ck_assert_int_eq(dfq_proto_robot_ack_stored(&v, 2), 123456789012LL);
    ck_assert_int_eq(dfq_proto_robot_ack_model_seq(&v, 0), 7);
    ck_assert_int_eq(dfq_proto_robot_ack_stored(&v, -1), 0); /* not listed: none stored */
    ck_assert_int_eq(dfq_proto_robot_ack_model_seq(&v, 3), 0);
    for (int n = 0; n < size; n++)
        ck_assert_int_eq(dfq_proto_parse_robot_ack(b, (size_t)n, &v), DFQ_ERR_MALFORMED);
    b[size] = 0;
    ck_assert_int_eq(dfq_proto_parse_robot_ack(b, (size_t)size + 1, &v), DFQ_ERR_MALFORMED);
    /* more robots than an acknowledgement lists, and a negative count (forged) */
    uint8_t save[4];
    memcpy(save, b + 28, 4);
    memcpy(b + 28, "\x00\x00\x00\x41", 4);
    ck_assert_int_eq(dfq_proto_parse_robot_ack(b, (size_t)size, &v), DFQ_ERR_MALFORMED);
    memcpy(b + 28, "\xff\xff\xff\xff", 4);
    ck_assert_int_eq(dfq_proto_parse_robot_ack(b, (size_t)size, &v), DFQ_ERR_MALFORMED);
    memcpy(b + 28, save, 4);
    ck_assert_int_eq(dfq_proto_parse_robot_ack(b, (size_t)size, &v), 0);
    free(b);
    /* the values: a name twice, model_seq above stored_seq, a negative count, another version */
    for (int k = 0; k < 5; k++) {
        char *n2[3] = {"robot-1", k == 0 ? "robot-1" : "robot-2", k == 4 ? "a b" : "arm"};
        int64_t s2[3] = {10, k == 2 ? -1 : 0, 5}, c2[3] = {k == 1 ? 11 : 7, 0, 5};
        dfq_robot_ack_t g = {1, k == 3 ? 2 : DFQ_ROBOT_ACK_T_VERSION, 1, 3, n2, s2, c2};
        size = dfq_robot_ack_t_encoded_size(&g);
        b = malloc((size_t)size);
        ck_assert_ptr_nonnull(b);
        ck_assert_int_eq(dfq_robot_ack_t_encode(b, 0, size, &g), size);
        ck_assert_int_eq(dfq_proto_parse_robot_ack(b, (size_t)size, &v), 0);
        ck_assert_ptr_nonnull(dfq_proto_robot_ack_check(&v));
        free(b);
    }
}
END_TEST

START_TEST(model_chunk_and_evaluation_views)
{
    uint8_t data[100];
    for (int i = 0; i < 100; i++)
        data[i] = (uint8_t)(200 - i);
    dfq_model_t m = {5, 17, 1234, 100, data, 0xdeadbeefLL};
    int size = dfq_model_t_encoded_size(&m);
    uint8_t *b = malloc((size_t)size);
    ck_assert_int_eq(dfq_model_t_encode(b, 0, size, &m), size);
    dfq_proto_model pm;
    ck_assert_int_eq(dfq_proto_parse_model(b, (size_t)size, &pm), 0);
    ck_assert_int_eq(pm.generation, 17);
    ck_assert_int_eq(pm.num_observations, 1234);
    ck_assert_int_eq(pm.size, 100);
    ck_assert_mem_eq(pm.data, data, 100);
    ck_assert_int_eq(pm.checksum, 0xdeadbeefLL);
    for (int cut = 0; cut < size; cut++)
        ck_assert_int_eq(dfq_proto_parse_model(b, (size_t)cut, &pm), DFQ_ERR_MALFORMED);
    b[35] = 101; /* size field (offset 32) claims one byte more */
    ck_assert_int_eq(dfq_proto_parse_model(b, (size_t)size, &pm), DFQ_ERR_MALFORMED);
    b[32] = 0x7f; /* far beyond MAX_SIZE */
    ck_assert_int_eq(dfq_proto_parse_model(b, (size_t)size, &pm), DFQ_ERR_MALFORMED);
    free(b);

    dfq_model_chunk_t c = {9, 3, 250, 0x12345678LL, 200, 50, data};
    size = dfq_model_chunk_t_encoded_size(&c);
    b = malloc((size_t)size);
    ck_assert_int_eq(dfq_model_chunk_t_encode(b, 0, size, &c), size);
    dfq_proto_chunk pc;
    ck_assert_int_eq(dfq_proto_parse_chunk(b, (size_t)size, &pc), 0);
    ck_assert_int_eq(pc.model_id, 3);
    ck_assert_int_eq(pc.model_size, 250);
    ck_assert_int_eq(pc.model_checksum, 0x12345678LL);
    ck_assert_int_eq(pc.offset, 200);
    ck_assert_int_eq(pc.size, 50);
    ck_assert_mem_eq(pc.data, data, 50);
    for (int cut = 0; cut < size; cut++)
        ck_assert_int_eq(dfq_proto_parse_chunk(b, (size_t)cut, &pc), DFQ_ERR_MALFORMED);
    free(b);
    /* a chunk that would stick out of its model, an empty one, model id 0 */
    dfq_model_chunk_t bad[3] = {{9, 3, 240, 0, 200, 50, data}, {9, 3, 250, 0, 200, 0, data}, {9, 0, 250, 0, 200, 50, data}};
    for (int k = 0; k < 3; k++) {
        size = dfq_model_chunk_t_encoded_size(&bad[k]);
        b = malloc((size_t)size);
        ck_assert_int_eq(dfq_model_chunk_t_encode(b, 0, size, &bad[k]), size);
        ck_assert_int_eq(dfq_proto_parse_chunk(b, (size_t)size, &pc), DFQ_ERR_MALFORMED);
        free(b);
    }

    int32_t steps[30];
    for (int i = 0; i < 30; i++)
        steps[i] = i % 21;
    dfq_evaluation_t e = {1, 12, -5.6, 29, 20, 30, steps, 13, 4, 999, 888, 55};
    size = dfq_evaluation_t_encoded_size(&e);
    b = malloc((size_t)size);
    ck_assert_int_eq(dfq_evaluation_t_encode(b, 0, size, &e), size);
    dfq_proto_evaluation pe;
    ck_assert_int_eq(dfq_proto_parse_evaluation(b, (size_t)size, &pe), 0);
    ck_assert_int_eq(pe.episode, 12);
    ck_assert_double_eq(pe.mean_reward, -5.6);
    ck_assert_int_eq(pe.successes, 29);
    ck_assert_int_eq(pe.num_starts, 30);
    for (int i = 0; i < 30; i++)
        ck_assert_int_eq(dfq_proto_evaluation_steps(&pe, i), i % 21);
    ck_assert_int_eq(pe.model_id, 13);
    ck_assert_int_eq(pe.generation, 4);
    ck_assert_int_eq(pe.num_transitions, 888);
    ck_assert_int_eq(pe.fqi_iterations, 55);
    for (int cut = 0; cut < size; cut++)
        ck_assert_int_eq(dfq_proto_parse_evaluation(b, (size_t)cut, &pe), DFQ_ERR_MALFORMED);
    b[40] = 0x40; /* num_starts (offset 40) huge */
    ck_assert_int_eq(dfq_proto_parse_evaluation(b, (size_t)size, &pe), DFQ_ERR_MALFORMED);
    /* one type's bytes are not another's */
    ck_assert_int_eq(dfq_proto_parse_model(b, (size_t)size, &pm), DFQ_ERR_MALFORMED);
    ck_assert_int_eq(dfq_proto_parse_chunk(b, (size_t)size, &pc), DFQ_ERR_MALFORMED);
    free(b);
}
END_TEST

/* Transition seq from step `step` of episode `episode`. */
static dfq_proto_transition view(int64_t seq, int64_t episode, int32_t step, int64_t next_episode, int terminal,
                                 int timeout)
{
    dfq_proto_transition v;
    memset(&v, 0, sizeof v);
    v.seq = seq;
    v.obs.episode = episode;
    v.obs.step = step;
    v.next.step = step + 1;
    v.next.episode = next_episode;
    v.terminal = terminal;
    v.timeout = timeout;
    return v;
}

/* Feeds transition (seq, episode, step, next_episode, terminal, timeout) to b: whether it
 * ends an episode and whether it closes the previous one are `ends` and `closes`. */
static void expect_feed(dfq_proto_bounds *b, int64_t seq, int64_t episode, int32_t step, int64_t next_episode,
                        int terminal, int timeout, int ends, int closes)
{
    dfq_proto_transition v = view(seq, episode, step, next_episode, terminal, timeout);
    int closed = -1;
    ck_assert_int_eq(dfq_proto_bounds_feed(b, &v, &closed), ends);
    ck_assert_msg(closed == closes, "transition %lld: closes_previous %d, want %d", (long long)seq, closed, closes);
    ck_assert_int_eq(b->last_seq, seq);
}

START_TEST(episode_boundaries)
{
    dfq_proto_bounds b;
    dfq_proto_bounds_init(&b);
    /* episode 1: three steps into the goal */
    expect_feed(&b, 1, 1, 0, 1, 0, 0, 0, 0);
    expect_feed(&b, 2, 1, 1, 1, 0, 0, 0, 0);
    expect_feed(&b, 3, 1, 2, 1, 1, 0, 1, 0);
    /* episode 2 (numbers may jump: the world also ran evaluation episodes) ends in a timeout;
     * its first transition closes nothing, the previous one had ended already */
    expect_feed(&b, 4, 9, 0, 9, 0, 0, 0, 0);
    expect_feed(&b, 5, 9, 1, 9, 0, 1, 1, 0);
    /* episode 3 abandoned after two steps; episode 4's first transition closes it */
    expect_feed(&b, 6, 12, 0, 12, 0, 0, 0, 0);
    expect_feed(&b, 7, 12, 1, 12, 0, 0, 0, 0);
    expect_feed(&b, 8, 13, 0, 13, 0, 0, 0, 1);
    /* episode 4 abandoned after its first step too, and a restarted world (a resumed run's)
     * numbers its first episode 13 again: a step 0 after an open episode closes it as well */
    expect_feed(&b, 9, 13, 0, 13, 0, 0, 0, 1);
    expect_feed(&b, 10, 13, 1, 13, 0, 0, 0, 0);
}
END_TEST

static char log_path[64];

static void log_setup(void)
{
    snprintf(log_path, sizeof log_path, "/tmp/dfq_test_proto_%ld.lcmlog", (long)getpid());
    unlink(log_path);
}

static void log_teardown(void)
{
    unlink(log_path);
}

typedef struct seen {
    int n;
    int64_t ts[64];
    char channel[64][32];
    size_t size[64];
    uint8_t first[64];
} seen;

static int collect(void *user, const dfq_eventlog_event *ev)
{
    seen *s = user;
    if (s->n < 64) {
        s->ts[s->n] = ev->timestamp;
        snprintf(s->channel[s->n], sizeof s->channel[0], "%s", ev->channel);
        s->size[s->n] = ev->size;
        s->first[s->n] = ev->size ? ev->data[0] : 0;
    }
    s->n++;
    return 0;
}

static int stop_at_three(void *user, const dfq_eventlog_event *ev)
{
    collect(user, ev);
    return ((seen *)user)->n == 3 ? 7 : 0;
}

/* An event header is 4 + 8 + 8 + 4 + 4 bytes, then channel and data; its seal one more
 * header, "DFQ_LOG_SEAL" and 16 bytes. */
#define SEAL_BYTES (28 + 12 + 16)

START_TEST(log_appends_reads_and_recovers_a_torn_end)
{
    dfq_eventlog *log;
    dfq_eventlog_report r;
    ck_assert_int_eq(dfq_eventlog_open(log_path, &log, &r, NULL, 0), 0);
    ck_assert_int_eq(r.damaged, 0);
    uint8_t data[300];
    for (int i = 0; i < 5; i++) {
        memset(data, 10 + i, sizeof data);
        ck_assert_int_eq(dfq_eventlog_append(log, i == 2 ? "DFQ_UPDATE" : "DFQ_TRANSITION", 100 + i, data,
                                             (size_t)(100 + i)), 0);
    }
    ck_assert_int_eq(dfq_eventlog_sync(log), 0);
    /* durable before close: a reader sees all five now, each confirmed by its seal */
    seen s;
    memset(&s, 0, sizeof s);
    ck_assert_int_eq(dfq_eventlog_scan(log_path, collect, &s, &r), 0);
    ck_assert_int_eq(s.n, 5);
    ck_assert_int_eq(r.events, 5);
    ck_assert_int_eq(r.sealed, 5);
    ck_assert_int_eq(r.damaged, 0);
    ck_assert_int_eq(dfq_eventlog_close(log), 0);
    for (int i = 0; i < 5; i++) {
        ck_assert_int_eq(s.ts[i], 100 + i);
        ck_assert_str_eq(s.channel[i], i == 2 ? "DFQ_UPDATE" : "DFQ_TRANSITION");
        ck_assert_int_eq(s.size[i], 100 + i);
        ck_assert_int_eq(s.first[i], 10 + i);
    }
    long expect = 0;
    for (int i = 0; i < 5; i++)
        expect += 28 + (i == 2 ? 10 : 14) + 100 + i + SEAL_BYTES;
    ck_assert_int_eq(r.good_end, expect);
    ck_assert_int_eq(r.size, expect);
    ck_assert_int_eq(r.next_number, 10); /* five events and five seals, numbered 0..9 */
    /* the callback's non-zero return ends the scan and is returned */
    memset(&s, 0, sizeof s);
    ck_assert_int_eq(dfq_eventlog_scan(log_path, stop_at_three, &s, NULL), 7);
    ck_assert_int_eq(s.n, 3);

    /* a crash in the middle of a sixth event: its first 60 bytes are on disk */
    ck_assert_int_eq(dfq_eventlog_open(log_path, &log, &r, NULL, 0), 0);
    memset(data, 99, sizeof data);
    ck_assert_int_eq(dfq_eventlog_append(log, "DFQ_TRANSITION", 200, data, 250), 0);
    ck_assert_int_eq(dfq_eventlog_close(log), 0);
    ck_assert_int_eq(truncate(log_path, expect + 60), 0);
    memset(&s, 0, sizeof s);
    ck_assert_int_eq(dfq_eventlog_scan(log_path, collect, &s, &r), 0);
    ck_assert_int_eq(s.n, 5);
    ck_assert_int_eq(r.good_end, expect);
    ck_assert_int_eq(r.torn_bytes, 60);
    ck_assert_int_eq(r.damaged, 1);
    ck_assert(r.region[0].torn);
    /* reopening quarantines and cuts the torn bytes; what is appended next reads back after
     * the five */
    char q[4200];
    ck_assert_int_eq(dfq_eventlog_open(log_path, &log, &r, q, sizeof q), 0);
    ck_assert_int_eq(r.torn_bytes, 60);
    ck_assert_ptr_nonnull(strstr(q, ".damaged-1"));
    struct stat st;
    ck_assert_int_eq(stat(q, &st), 0);
    ck_assert_int_eq(st.st_size, 60);
    memset(data, 55, sizeof data);
    ck_assert_int_eq(dfq_eventlog_append(log, "DFQ_TRANSITION", 300, data, 7), 0);
    ck_assert_int_eq(dfq_eventlog_close(log), 0);
    memset(&s, 0, sizeof s);
    ck_assert_int_eq(dfq_eventlog_scan(log_path, collect, &s, &r), 0);
    ck_assert_int_eq(s.n, 6);
    ck_assert_int_eq(s.ts[5], 300);
    ck_assert_int_eq(s.size[5], 7);
    ck_assert_int_eq(s.first[5], 55);
    ck_assert_int_eq(r.good_end, expect + 28 + 14 + 7 + SEAL_BYTES);
    ck_assert_int_eq(r.sealed, 6);
    char qi[4300];
    snprintf(qi, sizeof qi, "%s.txt", q);
    unlink(q);
    unlink(qi);

    errno = 0;
    ck_assert_int_eq(dfq_eventlog_scan("/nonexistent/dir/log", collect, &s, NULL), DFQ_ERR_IO);
    ck_assert_int_eq(errno, ENOENT);
    ck_assert_int_eq(dfq_eventlog_open("/nonexistent/dir/log", &log, NULL, NULL, 0), DFQ_ERR_IO);
    ck_assert_ptr_null(log);
    ck_assert_int_eq(dfq_eventlog_close(NULL), 0);
    ck_assert_int_eq(dfq_eventlog_append(NULL, "A", 0, data, 1), DFQ_ERR_INVALID);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("proto");
    TCase *tc = tcase_create("views");
    tcase_add_test(tc, transition_view_matches_the_generated_encoder);
    tcase_add_test(tc, transition_values_are_checked);
    tcase_add_test(tc, fleet_transition_view_matches_the_generated_encoder);
    tcase_add_test(tc, robot_ack_view_and_checks);
    tcase_add_test(tc, model_chunk_and_evaluation_views);
    tcase_add_test(tc, episode_boundaries);
    suite_add_tcase(s, tc);
    TCase *tl = tcase_create("log");
    tcase_add_checked_fixture(tl, log_setup, log_teardown);
    tcase_add_test(tl, log_appends_reads_and_recovers_a_torn_end);
    suite_add_tcase(s, tl);
    return s;
}
