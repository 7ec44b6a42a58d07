/* test_camera_options.c: dfq-camera's option table (daemons/camera/dfq_camera_options.c):
 * the defaults, every value form of its own parsers (size, fourcc, crop, rate, the optics'
 * effects with "default"), the refusals, and a config file written from the parsed options
 * and read back into the same options. */
#include "dfq_check.h"
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_camera_options.h"

static int parse(dfq_camera_options *o, int argc, const char **argv)
{
    dfq_opts opts;
    int rc = dfq_camera_options_parse(argc, (char **)argv, o, &opts);
    dfq_opts_free(&opts);
    return rc;
}

START_TEST(defaults)
{
    dfq_camera_options o;
    const char *argv[] = {"dfq-camera", "--source", "run.avi"};
    ck_assert_int_eq(parse(&o, 3, argv), -1);
    ck_assert_str_eq(o.source, "run.avi");
    ck_assert(o.width == 80 && o.height == 60 && o.mode == DFQ_CAMERA_SCREEN && !o.emulate);
    ck_assert(o.samples == -1 && o.rate == -1 && o.settle_ms == 1.0 && o.stall_s == 5.0 && o.seed == 1);
    ck_assert(isnan(o.barrel) && isnan(o.vignetting) && isnan(o.gradient) && isnan(o.angle) && isnan(o.noise));
    ck_assert(o.crop.w == 0 && o.req.width == 0 && o.req.fourcc[0] == 0 && o.backend == DFQ_CAPTURE_AUTO);
}
END_TEST

START_TEST(values)
{
    dfq_camera_options o;
    const char *argv[] = {"dfq-camera", "--source=0", "--crop", "10,20,300,200", "--request-size", "640x480",
                          "--request-fourcc", "MJPG", "--backend", "v4l2", "--mode", "stream", "--rate", "12.5",
                          "--emulate", "--barrel", "0.25", "--samples", "3", "--angle", "-45", "--noise", "0"};
    ck_assert_int_eq(parse(&o, 23, argv), -1);
    ck_assert(o.crop.x == 10 && o.crop.y == 20 && o.crop.w == 300 && o.crop.h == 200);
    ck_assert(o.req.width == 640 && o.req.height == 480);
    ck_assert_str_eq(o.req.fourcc, "MJPG");
    ck_assert(o.backend == DFQ_CAPTURE_V4L2 && o.mode == DFQ_CAMERA_STREAM && o.rate == 12.5 && o.emulate);
    ck_assert(o.barrel == 0.25 && o.samples == 3 && o.angle == -45 && o.noise == 0 && isnan(o.gradient));
}
END_TEST

START_TEST(refusals)
{
    static const char *bad[][2] = {{"--crop", "1,2,3"},        {"--crop", "1,2,0,4"},    {"--crop", "1,2,3,4,5"},
                                   {"--request-size", "640"},  {"--request-fourcc", "MJ"}, {"--barrel", "1.5"},
                                   {"--angle", "400"},         {"--samples", "0"},       {"--rate", "-1"},
                                   {"--backend", "dshow"},     {"--mode", "both"},       {"--noise", "nan"}};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        dfq_camera_options o;
        const char *argv[] = {"dfq-camera", "--source", "0", bad[k][0], bad[k][1]};
        ck_assert_msg(parse(&o, 5, argv) == 2, "%s %s accepted", bad[k][0], bad[k][1]);
    }
    dfq_camera_options o;
    const char *none[] = {"dfq-camera", "--emulate"};
    ck_assert_int_eq(parse(&o, 2, none), 2); /* --source is required */
}
END_TEST

/* The options written as a config file and read back give the same options, "default",
 * "none", "all" and "file" included. */
START_TEST(config_round_trip)
{
    dfq_camera_options a, b;
    const char *argv[] = {"dfq-camera", "--source", "x.avi", "--crop", "1,2,3,4", "--vignetting", "0.125",
                          "--request-fps", "29.97", "--timing", "t.csv"};
    dfq_opts opts;
    ck_assert_int_eq(dfq_camera_options_parse(11, (char **)argv, &a, &opts), -1);
    char path[] = "/tmp/test_camera_options_XXXXXX";
    int fd = mkstemp(path);
    ck_assert_int_ge(fd, 0);
    FILE *f = fdopen(fd, "w");
    ck_assert_int_eq(dfq_opts_write_config(&opts, f), 0);
    fclose(f);
    const char *again[] = {"dfq-camera", "--config", path};
    dfq_opts opts2;
    ck_assert_int_eq(dfq_camera_options_parse(3, (char **)again, &b, &opts2), -1);
    unlink(path);
    ck_assert_str_eq(b.source, "x.avi");
    ck_assert_str_eq(b.timing, "t.csv");
    ck_assert(b.crop.x == 1 && b.crop.y == 2 && b.crop.w == 3 && b.crop.h == 4);
    ck_assert(b.vignetting == 0.125 && b.req.fps == 29.97 && isnan(b.barrel) && b.samples == -1 && b.rate == -1);
    ck_assert(b.req.width == 0 && b.req.fourcc[0] == 0 && !b.stats && b.width == 80);
    dfq_opts_free(&opts2);
    dfq_opts_free(&opts);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("camera_options");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, defaults);
    tcase_add_test(tc, values);
    tcase_add_test(tc, refusals);
    tcase_add_test(tc, config_round_trip);
    suite_add_tcase(s, tc);
    return s;
}
