/* test_daemon_regressions.c: the defects the fuzzers found in daemons/common and
 * daemons/protocol (docs/reliability.md), each as the property that failed:
 * - a status_request_t whose string length is negative made the generated decoder memcpy
 *   (size_t)-16 bytes: one 40-byte datagram was a segfault of every daemon; lengths beyond
 *   the bytes, zero, or a string without its NUL are refused too;
 * - an observation_t with no pixels made the generated decoder pass NULL to memcpy
 *   (undefined behaviour).
 * The defects of the transition log's recovery are test_eventlog's. */
#include "dfq_check.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_daemon.h"
#include "dfq_error.h"
#include "dfq_obslog.h"
#include "dfq_proto.h"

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
        ck_assert_int_eq(n, 28 + (int)strlen(names[k]) + 1); /* the layout the decoder checks */
        dfq_status_request_t m;
        ck_assert_int_eq(dfq_daemon_decode_status_request(buf, (size_t)n, &m), 0);
        ck_assert_str_eq(m.daemon, names[k]);
        ck_assert_int_eq(m.request_id, 40 + k);
        ck_assert_int_eq(m.utime, 123456789);
        dfq_status_request_t_decode_cleanup(&m);
        /* trailing bytes are ignored, as by the generated decoder */
        ck_assert_int_eq(dfq_daemon_decode_status_request(buf, (size_t)n + 5, &m), 0);
        dfq_status_request_t_decode_cleanup(&m);
    }
}
END_TEST

START_TEST(status_request_forged_lengths)
{
    uint8_t buf[256];
    int n = encode_request("render", 7, buf, sizeof buf); /* string length field = 7 */
    dfq_status_request_t m;
    /* every cut is malformed and leaves nothing (LeakSanitizer checks) */
    for (int cut = 0; cut < n; cut++) {
        ck_assert_int_eq(dfq_daemon_decode_status_request(buf, (size_t)cut, &m), DFQ_ERR_MALFORMED);
        ck_assert_ptr_null(m.daemon);
    }
    static const int32_t forged[] = {-16, -1, 0, INT32_MIN, INT32_MAX, 8, 1000};
    for (size_t k = 0; k < sizeof forged / sizeof forged[0]; k++) {
        uint8_t copy[256];
        memcpy(copy, buf, (size_t)n);
        put_be32(copy + 16, forged[k]);
        ck_assert_int_eq(dfq_daemon_decode_status_request(copy, (size_t)n, &m), DFQ_ERR_MALFORMED);
        ck_assert_ptr_null(m.daemon);
    }
    /* the NUL replaced: the string would run into request_id */
    uint8_t copy[256];
    memcpy(copy, buf, (size_t)n);
    copy[20 + 6] = 'X';
    ck_assert_int_eq(dfq_daemon_decode_status_request(copy, (size_t)n, &m), DFQ_ERR_MALFORMED);
    /* a shorter length with a NUL where it ends is a valid, shorter name */
    memcpy(copy, buf, (size_t)n);
    put_be32(copy + 16, 4);
    copy[20 + 3] = 0;
    ck_assert_int_eq(dfq_daemon_decode_status_request(copy, (size_t)n, &m), 0);
    ck_assert_str_eq(m.daemon, "ren");
    dfq_status_request_t_decode_cleanup(&m);
    /* another type's fingerprint */
    memcpy(copy, buf, (size_t)n);
    copy[0] ^= 1;
    ck_assert_int_eq(dfq_daemon_decode_status_request(copy, (size_t)n, &m), DFQ_ERR_MALFORMED);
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
    tcase_add_test(tc, observation_without_pixels);
    suite_add_tcase(s, tc);
    return s;
}
