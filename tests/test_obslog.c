/* test_obslog.c: LCM logs of observations (daemons/common/dfq_obslog): a written log reads
 * back exactly; undecodable events, inconsistent sizes and other image sizes are skipped
 * and counted; other channels are ignored; missing and empty files are errors. */
#include "dfq_check.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_obslog.h"

static char path[64];

static void setup(void)
{
    snprintf(path, sizeof path, "/tmp/dfq_test_obslog_%ld.lcmlog", (long)getpid());
}

static void teardown(void)
{
    unlink(path);
}

static dfq_observation_t make_obs(int i, int w, int h, uint8_t *px)
{
    for (int k = 0; k < w * h; k++)
        px[k] = (uint8_t)(i * 31 + k * 7);
    dfq_observation_t m;
    memset(&m, 0, sizeof m);
    m.utime = 1000 + i;
    m.episode = i + 1;
    m.width = w;
    m.height = h;
    m.num_pixels = w * h;
    m.pixels = px;
    m.has_true_state = i % 5 != 4;
    m.true_x = 0.1 * i;
    m.true_y = 6.0 - 0.1 * i;
    return m;
}

START_TEST(round_trip_with_bad_events)
{
    dfq_obslog_writer *w;
    ck_assert_int_eq(dfq_obslog_writer_open(path, &w), 0);
    uint8_t px[900], other[16];
    int written = 0;
    for (int i = 0; i < 20; i++) {
        dfq_observation_t m = make_obs(i, 30, 30, px);
        ck_assert_int_eq(dfq_obslog_writer_write(w, NULL, &m), 0);
        written++;
        if (i == 3) { /* garbage on the observation channel */
            const char junk[] = "not an observation";
            ck_assert_int_eq(dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_OBSERVATION, 5, junk, sizeof junk), 0);
        }
        if (i == 7) { /* a truncated observation */
            dfq_observation_t t = make_obs(99, 30, 30, px);
            int size = dfq_observation_t_encoded_size(&t);
            uint8_t *buf = malloc((size_t)size);
            ck_assert_int_eq(dfq_observation_t_encode(buf, 0, size, &t), size);
            ck_assert_int_eq(dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_OBSERVATION, 6, buf, size / 2), 0);
            free(buf);
        }
        if (i == 9) { /* another image size: skipped */
            dfq_observation_t t = make_obs(98, 4, 4, other);
            ck_assert_int_eq(dfq_obslog_writer_write(w, NULL, &t), 0);
        }
        if (i == 11) { /* num_pixels inconsistent with width * height */
            dfq_observation_t t = make_obs(97, 30, 30, px);
            t.width = 29;
            ck_assert_int_eq(dfq_obslog_writer_write(w, NULL, &t), 0);
        }
        if (i == 13) { /* another channel: ignored, not counted */
            dfq_observation_t t = make_obs(96, 30, 30, px);
            ck_assert_int_eq(dfq_obslog_writer_write(w, "OTHER", &t), 0);
        }
    }
    ck_assert_int_eq(dfq_obslog_writer_close(w), 0);

    dfq_obslog log;
    ck_assert_int_eq(dfq_obslog_read(path, NULL, &log), 0);
    ck_assert_uint_eq(log.count, (size_t)written);
    ck_assert_uint_eq(log.malformed, 4);
    ck_assert_int_eq(log.width, 30);
    ck_assert_int_eq(log.height, 30);
    for (int i = 0; i < written; i++) {
        dfq_observation_t m = make_obs(i, 30, 30, px);
        ck_assert_mem_eq(log.pixels + (size_t)i * 900, px, 900);
        if (m.has_true_state) {
            ck_assert_double_eq(log.states[2 * i], m.true_x);
            ck_assert_double_eq(log.states[2 * i + 1], m.true_y);
        } else {
            ck_assert(isnan(log.states[2 * i]) && isnan(log.states[2 * i + 1]));
        }
    }
    dfq_obslog_free(&log);
    ck_assert_ptr_null(log.pixels);
    dfq_obslog_free(NULL);

    /* the other channel on its own */
    ck_assert_int_eq(dfq_obslog_read(path, "OTHER", &log), 0);
    ck_assert_uint_eq(log.count, 1);
    ck_assert_uint_eq(log.malformed, 0);
    dfq_obslog_free(&log);
    ck_assert_int_eq(dfq_obslog_read(path, "NOTHING_HERE", &log), DFQ_ERR_EMPTY);
    dfq_obslog_free(&log);
}
END_TEST

START_TEST(missing_and_empty_files)
{
    dfq_obslog log;
    ck_assert_int_eq(dfq_obslog_read("/nonexistent/dir/x.lcmlog", NULL, &log), DFQ_ERR_IO);
    ck_assert_uint_eq(log.count, 0);
    dfq_obslog_free(&log);
    FILE *f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    fclose(f);
    ck_assert_int_eq(dfq_obslog_read(path, NULL, &log), DFQ_ERR_EMPTY);
    dfq_obslog_free(&log);
    /* a file that is not an LCM log at all */
    f = fopen(path, "wb");
    fputs("hello, this is not a log\n", f);
    fclose(f);
    ck_assert_int_eq(dfq_obslog_read(path, NULL, &log), DFQ_ERR_NOT_A_LOG);
    ck_assert_uint_eq(log.damaged_regions, 1);
    ck_assert_uint_eq(log.damaged_bytes, 25);
    dfq_obslog_free(&log);
    dfq_obslog_writer *w = (dfq_obslog_writer *)&w;
    ck_assert_int_eq(dfq_obslog_writer_open("/nonexistent/dir/x.lcmlog", &w), DFQ_ERR_IO);
    ck_assert_ptr_null(w);
    ck_assert_int_eq(dfq_obslog_writer_close(NULL), 0);
}
END_TEST

START_TEST(many_observations_grow)
{
    dfq_obslog_writer *w;
    ck_assert_int_eq(dfq_obslog_writer_open(path, &w), 0);
    uint8_t px[36];
    for (int i = 0; i < 1000; i++) {
        dfq_observation_t m = make_obs(i, 6, 6, px);
        ck_assert_int_eq(dfq_obslog_writer_write(w, NULL, &m), 0);
    }
    ck_assert_int_eq(dfq_obslog_writer_close(w), 0);
    dfq_obslog log;
    ck_assert_int_eq(dfq_obslog_read(path, NULL, &log), 0);
    ck_assert_uint_eq(log.count, 1000);
    make_obs(999, 6, 6, px);
    ck_assert_mem_eq(log.pixels + 999 * 36, px, 36);
    dfq_obslog_free(&log);
}
END_TEST

START_TEST(safe_decode_checks_the_pixel_count)
{
    uint8_t px[900];
    dfq_observation_t m = make_obs(1, 30, 30, px);
    m.num_pixels = 0x01020304; /* a recognisable value: find it at the documented offset */
    m.pixels = calloc(1, (size_t)m.num_pixels);
    ck_assert_ptr_nonnull(m.pixels);
    int size = dfq_observation_t_encoded_size(&m);
    uint8_t *buf = malloc((size_t)size);
    ck_assert_int_eq(dfq_observation_t_encode(buf, 0, size, &m), size);
    ck_assert(buf[47] == 1 && buf[48] == 2 && buf[49] == 3 && buf[50] == 4);
    free(m.pixels);
    free(buf);

    m = make_obs(2, 30, 30, px);
    size = dfq_observation_t_encoded_size(&m);
    buf = malloc((size_t)size);
    ck_assert_int_eq(dfq_observation_t_encode(buf, 0, size, &m), size);
    dfq_observation_t out;
    ck_assert_int_eq(dfq_obslog_decode(buf, (size_t)size, &out), 0);
    ck_assert_int_eq(out.num_pixels, 900);
    ck_assert_mem_eq(out.pixels, px, 900);
    ck_assert_double_eq(out.true_y, m.true_y);
    dfq_observation_t_decode_cleanup(&out);
    /* cut anywhere: malformed, nothing allocated (LeakSanitizer would see it) */
    for (int cut = 0; cut < size; cut += 7) {
        ck_assert_int_eq(dfq_obslog_decode(buf, (size_t)cut, &out), DFQ_ERR_MALFORMED);
        ck_assert_ptr_null(out.pixels);
    }
    /* forged pixel counts: huge, negative, more than the bytes at hand */
    static const uint8_t forged[][4] = {{0x7f, 0xff, 0xff, 0xff}, {0xff, 0xff, 0xff, 0xf0}, {0, 0, 0x10, 0}};
    for (int k = 0; k < 3; k++) {
        memcpy(buf + 47, forged[k], 4);
        ck_assert_int_eq(dfq_obslog_decode(buf, (size_t)size, &out), DFQ_ERR_MALFORMED);
    }
    free(buf);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("obslog");
    TCase *tc = tcase_create("core");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_add_test(tc, round_trip_with_bad_events);
    tcase_add_test(tc, missing_and_empty_files);
    tcase_add_test(tc, many_observations_grow);
    tcase_add_test(tc, safe_decode_checks_the_pixel_count);
    suite_add_tcase(s, tc);
    return s;
}
