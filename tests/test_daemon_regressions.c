/* test_daemon_regressions.c: the defects the fuzzers and the hostile-input probe (dfq-probe)
 * found in daemons/common and daemons/protocol (docs/reliability.md), each as the property
 * that failed:
 * - a status_request_t whose string length is negative made the generated decoder memcpy
 *   (size_t)-16 bytes: one 40-byte datagram was a segfault of every daemon; lengths beyond
 *   the bytes, zero, or a string without its NUL are refused too. dfq-screen and dfq-camera
 *   still used the generated decoder (the probe killed both with one 34-byte datagram on
 *   DFQ_STATUS_REQUEST); now every daemon answers through dfq_daemon_status_request_for;
 * - dfq-camera decoded every status_t on DFQ_STATUS with the generated decoder, unscreened
 *   and uncounted: the same negative string length killed it; now dfq_proto_parse_status;
 * - the generated decoders of the fixed-size types accept trailing bytes and any byte as a
 *   boolean; the views refuse leftovers;
 * - an observation_t with no pixels made the generated decoder pass NULL to memcpy
 *   (undefined behaviour).
 * The defects of the transition log's recovery are test_eventlog's. */
#include "dfq_check.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_daemon.h"
#include "dfq_error.h"
#include "dfq_obslog.h"
#include "dfq_proto.h"
#include "dfq_world_server.h"

static int encode_request(const char *daemon, int64_t id, uint8_t *buf, int cap)
{
    dfq_status_request_t m = {123456789, (char *)daemon, id};
    int n = dfq_status_request_t_encode(buf, 0, cap, &m);
    ck_assert_int_eq(n, dfq_status_request_t_encoded_size(&m));
    return n;
}

static void put_be32(uint8_t *p, int32_t v)
{
    uint32_t u = (uint32_t)v;
    p[0] = (uint8_t)(u >> 24);
    p[1] = (uint8_t)(u >> 16);
    p[2] = (uint8_t)(u >> 8);
    p[3] = (uint8_t)u;
}

START_TEST(status_request_round_trip)
{
    uint8_t buf[256];
    const char *names[3] = {"render", "", "a-daemon-name-of-some-length"};
    for (int k = 0; k < 3; k++) {
        int n = encode_request(names[k], 40 + k, buf, sizeof buf);
        ck_assert_int_eq(n, 28 + (int)strlen(names[k]) + 1); /* the layout the view checks */
        dfq_proto_status_request m;
        ck_assert_int_eq(dfq_proto_parse_status_request(buf, (size_t)n, &m), 0);
        ck_assert_str_eq(m.daemon, names[k]);
        ck_assert_ptr_eq(m.daemon, (const char *)buf + 20); /* in place */
        ck_assert_int_eq(m.request_id, 40 + k);
        ck_assert_int_eq(m.utime, 123456789);
        /* trailing bytes: malformed (no encoder writes them) */
        ck_assert_int_eq(dfq_proto_parse_status_request(buf, (size_t)n + 5, &m), DFQ_ERR_MALFORMED);
        ck_assert_ptr_null(m.daemon);
    }
}
END_TEST

START_TEST(status_request_forged_lengths)
{
    uint8_t buf[256];
    int n = encode_request("render", 7, buf, sizeof buf); /* string length field = 7 */
    dfq_proto_status_request m;
    for (int cut = 0; cut < n; cut++) {
        ck_assert_int_eq(dfq_proto_parse_status_request(buf, (size_t)cut, &m), DFQ_ERR_MALFORMED);
        ck_assert_ptr_null(m.daemon);
    }
    static const int32_t forged[] = {-16, -1, 0, INT32_MIN, INT32_MAX, 8, 1000};
    for (size_t k = 0; k < sizeof forged / sizeof forged[0]; k++) {
        uint8_t copy[256];
        memcpy(copy, buf, (size_t)n);
        put_be32(copy + 16, forged[k]);
        ck_assert_int_eq(dfq_proto_parse_status_request(copy, (size_t)n, &m), DFQ_ERR_MALFORMED);
        ck_assert_ptr_null(m.daemon);
    }
    /* the NUL replaced: the string would run into request_id */
    uint8_t copy[256];
    memcpy(copy, buf, (size_t)n);
    copy[20 + 6] = 'X';
    ck_assert_int_eq(dfq_proto_parse_status_request(copy, (size_t)n, &m), DFQ_ERR_MALFORMED);
    /* a shorter length with a NUL where it ends, and the bytes moved up: a valid, shorter name */
    memcpy(copy, buf, (size_t)n);
    put_be32(copy + 16, 4);
    memcpy(copy + 20, "ren", 4);
    memcpy(copy + 24, buf + 27, 8);
    ck_assert_int_eq(dfq_proto_parse_status_request(copy, (size_t)n - 3, &m), 0);
    ck_assert_str_eq(m.daemon, "ren");
    ck_assert_int_eq(m.request_id, 7);
    /* another type's fingerprint */
    memcpy(copy, buf, (size_t)n);
    copy[0] ^= 1;
    ck_assert_int_eq(dfq_proto_parse_status_request(copy, (size_t)n, &m), DFQ_ERR_MALFORMED);
}
END_TEST

/* One datagram through the status-request handler every daemon shares. */
static int ask(dfq_daemon_counters *c, const char *daemon, const uint8_t *data, size_t n, int64_t *id)
{
    lcm_recv_buf_t rbuf;
    memset(&rbuf, 0, sizeof rbuf);
    rbuf.data = (void *)data;
    rbuf.data_size = (uint32_t)n;
    return dfq_daemon_status_request_for(c, daemon, &rbuf, "DFQ_STATUS_REQUEST", id);
}

/* The datagram that killed dfq-screen and dfq-camera (exit 139, tests/test_daemons.sh probe):
 * a status request for "probe" (34 bytes) with its string length field set to -16. */
START_TEST(status_request_that_killed_screen_and_camera)
{
    uint8_t buf[256];
    int n = encode_request("probe", 99, buf, sizeof buf);
    ck_assert_int_eq(n, 34);
    dfq_daemon_counters c;
    dfq_daemon_counters_init(&c);
    int64_t id = -1;
    ck_assert_int_eq(ask(&c, "screen", buf, (size_t)n, &id), 0); /* names another daemon */
    ck_assert_int_eq(id, 99);
    put_be32(buf + 16, -16);
    ck_assert_int_eq(ask(&c, "screen", buf, (size_t)n, &id), 0);
    ck_assert_int_eq(id, 0);
    ck_assert_int_eq(c.received, 2);
    ck_assert_int_eq(c.dropped_malformed, 1);
    /* the other refusals of the shared path, one counter each */
    ck_assert_int_eq(ask(&c, "screen", buf, 5, &id), 0); /* no whole fingerprint */
    ck_assert_int_eq(c.unknown, 1);
    static uint8_t big[DFQ_DAEMON_MAX_STATUS_REQUEST_BYTES + 1];
    memcpy(big, buf, 8);
    ck_assert_int_eq(ask(&c, "screen", big, sizeof big, &id), 0);
    ck_assert_int_eq(c.dropped_oversized, 1);
    /* a request naming the daemon, or none, is answered */
    n = encode_request("screen", 5, buf, sizeof buf);
    ck_assert_int_eq(ask(&c, "screen", buf, (size_t)n, &id), 1);
    ck_assert_int_eq(id, 5);
    n = encode_request("", 6, buf, sizeof buf);
    ck_assert_int_eq(ask(&c, "camera", buf, (size_t)n, &id), 1);
    ck_assert_int_eq(id, 6);
    ck_assert_int_eq(c.received, 6);
    ck_assert_int_eq(c.dropped_malformed + c.unknown + c.dropped_oversized, 3);
}
END_TEST

/* The status_t that killed dfq-camera on DFQ_STATUS: the daemon name's length field -16. */
START_TEST(status_that_killed_the_camera)
{
    dfq_status_t st;
    memset(&st, 0, sizeof st);
    st.daemon = "trainer";
    st.detail = "stored 5, training, 0 duplicates";
    st.request_id = 3;
    st.received = 11;
    st.unknown = 4;
    uint8_t buf[256];
    int n = dfq_status_t_encode(buf, 0, sizeof buf, &st);
    ck_assert_int_eq(n, dfq_status_t_encoded_size(&st));
    dfq_proto_status v;
    ck_assert_int_eq(dfq_proto_parse_status(buf, (size_t)n, &v), 0);
    ck_assert_str_eq(v.daemon, "trainer");
    ck_assert_str_eq(v.detail, "stored 5, training, 0 duplicates");
    ck_assert_int_eq(v.request_id, 3);
    ck_assert_int_eq(v.received, 11);
    ck_assert_int_eq(v.unknown, 4);
    static const int32_t forged[] = {-16, -1, 0, INT32_MIN, INT32_MAX, 1000};
    const size_t detail_len_at = (size_t)n - 4 - strlen(st.detail) - 1;
    for (size_t k = 0; k < sizeof forged / sizeof forged[0]; k++)
        for (int f = 0; f < 2; f++) {
            uint8_t copy[256];
            memcpy(copy, buf, (size_t)n);
            put_be32(copy + (f ? detail_len_at : 16), forged[k]);
            ck_assert_int_eq(dfq_proto_parse_status(copy, (size_t)n, &v), DFQ_ERR_MALFORMED);
            ck_assert_ptr_null(v.daemon);
            ck_assert_ptr_null(v.detail);
        }
    for (int cut = 0; cut < n; cut++)
        ck_assert_int_eq(dfq_proto_parse_status(buf, (size_t)cut, &v), DFQ_ERR_MALFORMED);
    buf[n - 1] = 'X'; /* the detail without its NUL */
    ck_assert_int_eq(dfq_proto_parse_status(buf, (size_t)n, &v), DFQ_ERR_MALFORMED);
}
END_TEST

/* The fixed-size views: lcm-gen's bytes back to the same fields; a cut, a trailing byte or
 * another fingerprint is malformed. */
START_TEST(fixed_size_views)
{
    uint8_t buf[256];
    dfq_action_t a = {12, 7, 3, 2}, a2;
    int n = dfq_action_t_encode(buf, 0, sizeof buf, &a);
    ck_assert_int_eq(dfq_proto_parse_action(buf, (size_t)n, &a2), 0);
    ck_assert(a2.utime == 12 && a2.episode == 7 && a2.step == 3 && a2.action == 2);
    ck_assert_int_eq(dfq_proto_parse_action(buf, (size_t)n + 1, &a2), DFQ_ERR_MALFORMED);
    ck_assert_int_eq(dfq_proto_parse_action(buf, (size_t)n - 1, &a2), DFQ_ERR_MALFORMED);
    dfq_episode_control_t c = {1, 9, DFQ_EPISODE_CONTROL_T_START_AT, 1.5, 0.5, 1, 77}, c2;
    n = dfq_episode_control_t_encode(buf, 0, sizeof buf, &c);
    ck_assert_int_eq(dfq_proto_parse_control(buf, (size_t)n, &c2), 0);
    ck_assert(c2.episode == 9 && c2.mode == 1 && c2.x == 1.5 && c2.y == 0.5 && c2.reseed == 1 && c2.seed == 77);
    ck_assert_int_eq(dfq_proto_parse_action(buf, (size_t)n, &a2), DFQ_ERR_MALFORMED); /* another type */
    dfq_drawn_t d = {1, 4, 9, 3, 2, -1.0, 1, 0, 320, 240, 40, 1, 4.5, 5.5}, d2;
    n = dfq_drawn_t_encode(buf, 0, sizeof buf, &d);
    ck_assert_int_eq(dfq_proto_parse_drawn(buf, (size_t)n, &d2), 0);
    ck_assert(d2.frame == 4 && d2.step == 3 && d2.last_action == 2 && d2.reward == -1.0 && d2.terminal == 1 &&
              d2.pixels_per_metre == 40 && d2.true_x == 4.5 && d2.true_y == 5.5);
    dfq_trainer_state_t t, t2;
    memset(&t, 0, sizeof t);
    t.stored_seq = 41;
    t.model_id = 3;
    t.pending_seq = 44;
    t.training = 1;
    n = dfq_trainer_state_t_encode(buf, 0, sizeof buf, &t);
    ck_assert_int_eq(dfq_proto_parse_trainer_state(buf, (size_t)n, &t2), 0);
    ck_assert(t2.stored_seq == 41 && t2.model_id == 3 && t2.pending_seq == 44 && t2.training == 1);
    dfq_model_request_t r = {1, 3, 32768, 65536}, r2;
    n = dfq_model_request_t_encode(buf, 0, sizeof buf, &r);
    ck_assert_int_eq(dfq_proto_parse_model_request(buf, (size_t)n, &r2), 0);
    ck_assert(r2.model_id == 3 && r2.offset == 32768 && r2.length == 65536);
    dfq_update_t u, u2;
    memset(&u, 0, sizeof u);
    u.update = 2;
    u.seq = 80;
    u.kept_previous = 1;
    u.reconstruction_error = 0.25;
    n = dfq_update_t_encode(buf, 0, sizeof buf, &u);
    ck_assert_int_eq(dfq_proto_parse_update(buf, (size_t)n, &u2), 0);
    ck_assert(u2.update == 2 && u2.seq == 80 && u2.kept_previous == 1 && u2.reconstruction_error == 0.25);
}
END_TEST

/* The world server's request checks (dfq-render, dfq-screen), with the maze as the task. */
static int world_msg(dfq_daemon_counters *c, int control, const void *msg, int64_t current, dfq_episode_control_t *m,
                     dfq_action_t *a)
{
    uint8_t buf[256];
    int n = control ? dfq_episode_control_t_encode(buf, 0, sizeof buf, msg) : dfq_action_t_encode(buf, 0, sizeof buf, msg);
    ck_assert_int_gt(n, 0);
    lcm_recv_buf_t rbuf;
    memset(&rbuf, 0, sizeof rbuf);
    rbuf.data = buf;
    rbuf.data_size = (uint32_t)n;
    return control ? dfq_world_server_control(c, "screen", dfq_task_maze(), &rbuf, "DFQ_EPISODE_CONTROL", current, m)
                   : dfq_world_server_action(c, "screen", dfq_task_maze(), &rbuf, "DFQ_ACTION", a);
}

START_TEST(world_server_checks)
{
    dfq_daemon_counters c;
    dfq_daemon_counters_init(&c);
    dfq_episode_control_t m;
    dfq_action_t a;
    dfq_episode_control_t ok = {1, 0, DFQ_EPISODE_CONTROL_T_START_AT, 0.5, 0.5, 0, 0};
    ck_assert_int_eq(world_msg(&c, 1, &ok, 4, &m, &a), 1);
    dfq_episode_control_t wall = ok, mode = ok, negative = ok, stale = ok, nan = ok;
    wall.x = 2.5, wall.y = 1.5; /* a wall cell (test_world) */
    mode.mode = 2;
    negative.episode = -3;
    stale.episode = 4;
    nan.x = NAN;
    ck_assert_int_eq(world_msg(&c, 1, &wall, 4, &m, &a), 0);
    ck_assert_int_eq(world_msg(&c, 1, &mode, 4, &m, &a), 0);
    ck_assert_int_eq(world_msg(&c, 1, &negative, 4, &m, &a), 0);
    ck_assert_int_eq(world_msg(&c, 1, &nan, 4, &m, &a), 0);
    ck_assert_int_eq(c.dropped_malformed, 4);
    ck_assert_int_eq(world_msg(&c, 1, &stale, 4, &m, &a), 0);
    ck_assert_int_eq(c.dropped_out_of_sequence, 1);
    dfq_action_t good = {1, 5, 0, 2}, bad = {1, 5, 0, 4};
    ck_assert_int_eq(world_msg(&c, 0, &good, 0, &m, &a), 1);
    ck_assert_int_eq(world_msg(&c, 0, &bad, 0, &m, &a), 0);
    ck_assert_int_eq(c.dropped_malformed, 5);
    dfq_task_episode ep;
    dfq_task_episode_begin(&ep, &(dfq_task_state){{0.5, 0.5}});
    ck_assert_int_eq(dfq_world_server_in_sequence(&c, "screen", "DFQ_ACTION", &good, 1, 5, &ep), 1);
    ck_assert_int_eq(dfq_world_server_in_sequence(&c, "screen", "DFQ_ACTION", &good, 1, 6, &ep), 0);
    ck_assert_int_eq(dfq_world_server_in_sequence(&c, "screen", "DFQ_ACTION", &good, 0, 5, &ep), 0);
    ep.timeout = 1;
    ck_assert_int_eq(dfq_world_server_in_sequence(&c, "screen", "DFQ_ACTION", &good, 1, 5, &ep), 0);
    ck_assert_int_eq(c.dropped_out_of_sequence, 4);
    ck_assert_int_eq(c.received, 8);
}
END_TEST

START_TEST(observation_without_pixels)
{
    dfq_observation_t m;
    memset(&m, 0, sizeof m);
    uint8_t none = 0;
    m.width = 1;
    m.height = 1;
    m.num_pixels = 0;
    m.pixels = &none; /* the generated encoder would memcpy from NULL too */
    int size = dfq_observation_t_encoded_size(&m);
    uint8_t *buf = malloc((size_t)size);
    ck_assert_int_eq(dfq_observation_t_encode(buf, 0, size, &m), size);
    dfq_observation_t out;
    ck_assert_int_eq(dfq_obslog_decode(buf, (size_t)size, &out), DFQ_ERR_MALFORMED);
    ck_assert_ptr_null(out.pixels);
    free(buf);
    uint8_t px = 200;
    m.num_pixels = 1;
    m.pixels = &px;
    size = dfq_observation_t_encoded_size(&m);
    buf = malloc((size_t)size);
    ck_assert_int_eq(dfq_observation_t_encode(buf, 0, size, &m), size);
    ck_assert_int_eq(dfq_obslog_decode(buf, (size_t)size, &out), 0);
    ck_assert_int_eq(out.pixels[0], 200);
    dfq_observation_t_decode_cleanup(&out);
    free(buf);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("daemon_regressions");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, status_request_round_trip);
    tcase_add_test(tc, status_request_forged_lengths);
    tcase_add_test(tc, status_request_that_killed_screen_and_camera);
    tcase_add_test(tc, status_that_killed_the_camera);
    tcase_add_test(tc, fixed_size_views);
    tcase_add_test(tc, world_server_checks);
    tcase_add_test(tc, observation_without_pixels);
    suite_add_tcase(s, tc);
    return s;
}
