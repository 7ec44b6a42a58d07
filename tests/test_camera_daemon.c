/* test_camera_daemon.c: dfq-camera over LCM, run by ctest inside a private network namespace
 * (tools/dfq-netns): a source that cannot be opened is a clear error with exit status 1; a
 * video file recorded from dfq-render comes out frame for frame, in order, at the file's rate,
 * and plays again after its end (reported on the status channel as a stopped source); a
 * GStreamer test source comes out at its rate with the right grey, and a pipeline that ends
 * is reported and re-opened without a crash; SIGTERM ends the daemon with status 0. */
#include "dfq_check.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "camera_client.h"
#include "child.h"
#include "dfq_capture.h"
#include "dfq_channels.h"
#include "dfq_rng.h"
#include "dfq_world.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"

static char tmpdir[256];

static void make_tmpdir(void)
{
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dfq-camera-test-XXXXXX");
    ck_assert_ptr_nonnull(mkdtemp(tmpdir));
}

static void remove_tmpdir(void)
{
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    ck_assert_int_eq(system(cmd), 0);
}

/* Runs dfq-camera with `source` and expects a quick exit with `status` and `message` in stderr. */
static void expect_refusal(const char *source, int status, const char *message)
{
    char err[300], text[4096];
    snprintf(err, sizeof err, "%s/stderr", tmpdir);
    char *argv[] = {DFQ_CAMERA_BIN, "--source", (char *)source, NULL};
    char *argv_none[] = {DFQ_CAMERA_BIN, NULL};
    pid_t pid = child_spawn(DFQ_CAMERA_BIN, source ? argv : argv_none, err);
    ck_assert_int_gt(pid, 0);
    int st = child_wait_exit(pid, 20000);
    cc_read_file(err, text, sizeof text);
    ck_assert_msg(st == status, "dfq-camera --source '%s' exited with %d, not %d; stderr: %s", source ? source : "",
                  st, status, text);
    ck_assert_msg(strstr(text, message) != NULL, "stderr '%s' does not say '%s'", text, message);
}

START_TEST(a_bad_source_is_a_clear_error)
{
    make_tmpdir();
    expect_refusal("/nonexistent/dir/video.avi", 1, "cannot open the source '/nonexistent/dir/video.avi'");
    expect_refusal("nosuchgstelement ! appsink", 1, "cannot open the source 'nosuchgstelement ! appsink'");
    expect_refusal("97", 1, "cannot open the source '97'"); /* no /dev/video97 */
    expect_refusal(NULL, 2, "--source SRC is required");
    remove_tmpdir();
}
END_TEST

/* Drives dfq-render through an episode and keeps its observations: frames [n][900]. */
static int record_render(uint8_t frames[][900], int max)
{
    char *argv[] = {DFQ_RENDER_BIN, "--noise", "0.1", "--seed", "4", NULL};
    pid_t render = child_spawn(argv[0], argv, NULL);
    ck_assert_int_gt(render, 0);
    cc_client c;
    cc_connect(&c);
    ck_assert_ptr_nonnull(c.lcm);
    for (int k = 0; k < 100 && c.n_obs == 0; k++) { /* until the daemon is up */
        cc_start_at(&c, 0.5, 4.5);
        cc_wait(&c, &c.n_obs, 0, 100);
    }
    ck_assert_msg(c.n_obs > 0, "dfq-render did not answer");
    cc_drain(&c, 100); /* starts sent while it came up may have started more episodes */
    dfq_rng rng;
    dfq_rng_seed(&rng, 11);
    int n = 0;
    memcpy(frames[n++], cc_last(&c)->pixels, 900);
    while (n < max && !cc_last(&c)->terminal && !cc_last(&c)->timeout) {
        int before = c.n_obs;
        cc_act(&c, (int)dfq_rng_below(&rng, 4));
        ck_assert_int_eq(cc_wait(&c, &c.n_obs, before, 2000), 0);
        ck_assert_int_eq(cc_last(&c)->width, 30);
        memcpy(frames[n++], cc_last(&c)->pixels, 900);
    }
    cc_close(&c);
    ck_assert_int_eq(child_stop(render, 5000), 0);
    return n;
}

START_TEST(a_video_file_recorded_from_the_render_daemon)
{
    enum { K = 20, UP = 8 }; /* frames; each rendered pixel becomes UP x UP video pixels */
    static uint8_t frames[K][900];
    make_tmpdir();
    int n = record_render(frames, K);
    ck_assert_int_ge(n, 10);
    /* distinct frames, so that the order can be checked */
    for (int a = 0; a < n; a++)
        for (int b = a + 1; b < n; b++)
            ck_assert(memcmp(frames[a], frames[b], 900) != 0);

    char video[300];
    snprintf(video, sizeof video, "%s/render.avi", tmpdir);
    dfq_video_writer *w = NULL;
    char err[256];
    ck_assert_msg(dfq_video_writer_open(&w, video, "FFV1", 20.0, 30 * UP, 30 * UP, err, sizeof err) == 0, "%s", err);
    static uint8_t big[30 * UP * 30 * UP];
    for (int k = 0; k < n; k++) {
        for (int r = 0; r < 30 * UP; r++)
            for (int col = 0; col < 30 * UP; col++)
                big[r * 30 * UP + col] = frames[k][(r / UP) * 30 + col / UP];
        ck_assert_int_eq(dfq_video_writer_write(w, big), 0);
    }
    dfq_video_writer_close(w);

    /* the plain resize of UP x UP blocks with 4 x 4 bilinear samples gives the frames back exactly */
    char *argv[] = {DFQ_CAMERA_BIN, "--source", video, "--mode", "stream", "--width", "30", "--height", "30",
                    "--status-interval", "0.2", NULL};
    pid_t cam = child_spawn(argv[0], argv, NULL);
    ck_assert_int_gt(cam, 0);
    cc_client c;
    cc_connect(&c);
    int want = 2 * n + 5; /* more than two passes */
    int64_t t0 = bus_wait_clock_us();
    while (c.n_obs < want && bus_wait_clock_us() - t0 < 20000000)
        cc_wait(&c, &c.n_obs, c.n_obs, 500);
    ck_assert_msg(c.n_obs >= want, "only %d observations from the video file", c.n_obs);
    int first = -1;
    for (int k = 0; k < n && first < 0; k++)
        if (!memcmp(c.obs[0].pixels, frames[k], 900))
            first = k;
    ck_assert_msg(first >= 0, "the first observation is none of the video's frames");
    int64_t gaps[CC_MAX_OBS];
    int ngaps = 0;
    for (int j = 0; j < want; j++) {
        const cc_obs *o = &c.obs[j];
        ck_assert_int_eq(o->width, 30);
        ck_assert_int_eq(o->height, 30);
        ck_assert_int_eq(o->step, 0);
        ck_assert_int_eq(o->last_action, -1);
        ck_assert(!o->has_true_state);
        ck_assert_double_eq(o->noise_sigma, 0.0);
        if (j > 0)
            ck_assert_int_eq(o->episode, c.obs[j - 1].episode + 1); /* numbered as dfq-dataset numbers images */
        int k = (first + j) % n;
        ck_assert_msg(!memcmp(o->pixels, frames[k], 900), "observation %d is not frame %d of the file", j, k);
        if (j > 0 && k != 0)
            gaps[ngaps++] = c.obs_recv_us[j] - c.obs_recv_us[j - 1];
    }
    /* at the file's 20 frames/s: the median gap is 50 ms */
    for (int a = 0; a < ngaps; a++)
        for (int b = a + 1; b < ngaps; b++)
            if (gaps[b] < gaps[a]) {
                int64_t t = gaps[a];
                gaps[a] = gaps[b];
                gaps[b] = t;
            }
    double median_ms = gaps[ngaps / 2] / 1000.0;
    printf("video file: %d frames, %d observations, median gap %.1f ms\n", n, want, median_ms);
    ck_assert_msg(median_ms > 35.0 && median_ms < 70.0, "median gap %.1f ms, not the file's 50 ms", median_ms);
    ck_assert_msg(c.n_status_lost >= 1, "the end of the file was not reported on the status channel");
    cc_drain(&c, 300);
    ck_assert_msg(strstr(c.detail, "source stopped") != NULL, "status detail '%s'", c.detail);
    cc_close(&c);
    ck_assert_int_eq(child_stop(cam, 5000), 0);
    remove_tmpdir();
}
END_TEST

START_TEST(a_gstreamer_test_source_that_ends_is_reopened)
{
    /* 45 frames at 30/s of grey 128, then the pipeline ends (EOS): reported, opened again */
    char *argv[] = {DFQ_CAMERA_BIN, "--source",
                    "videotestsrc is-live=true num-buffers=45 pattern=solid-color foreground-color=0xff808080 ! "
                    "video/x-raw,width=160,height=120,framerate=30/1",
                    "--mode", "stream", "--status-interval", "0.2", NULL};
    pid_t cam = child_spawn(argv[0], argv, NULL);
    ck_assert_int_gt(cam, 0);
    cc_client c;
    cc_connect(&c);
    int want = 110; /* more than two runs of the pipeline */
    int64_t t0 = bus_wait_clock_us();
    while (c.n_obs < want && bus_wait_clock_us() - t0 < 20000000)
        cc_wait(&c, &c.n_obs, c.n_obs, 500);
    ck_assert_msg(c.n_obs >= want, "only %d observations from videotestsrc", c.n_obs);
    int64_t gaps[CC_MAX_OBS];
    int ngaps = 0;
    for (int j = 0; j < want; j++) {
        const cc_obs *o = &c.obs[j];
        ck_assert_int_eq(o->width, 80);
        ck_assert_int_eq(o->height, 60);
        for (int i = 0; i < 80 * 60; i++)
            ck_assert_msg(abs(o->pixels[i] - 128) <= 1, "pixel %d of observation %d is %d, not 128", i, j,
                          o->pixels[i]);
        if (j > 0) {
            int64_t g = c.obs_recv_us[j] - c.obs_recv_us[j - 1];
            if (g < 150000) /* not across a re-opening */
                gaps[ngaps++] = g;
        }
    }
    for (int a = 0; a < ngaps; a++)
        for (int b = a + 1; b < ngaps; b++)
            if (gaps[b] < gaps[a]) {
                int64_t t = gaps[a];
                gaps[a] = gaps[b];
                gaps[b] = t;
            }
    double median_ms = gaps[ngaps / 2] / 1000.0;
    printf("videotestsrc: %d observations in %.2f s, median gap %.1f ms, %d lost-source statuses\n", want,
           (c.obs_recv_us[want - 1] - c.obs_recv_us[0]) / 1e6, median_ms, c.n_status_lost);
    ck_assert_msg(median_ms > 25.0 && median_ms < 45.0, "median gap %.1f ms, not 33 ms", median_ms);
    ck_assert_msg(c.n_status_lost >= 2, "the pipeline's ends were not reported (%d)", c.n_status_lost);
    cc_close(&c);
    ck_assert_int_eq(child_stop(cam, 5000), 0);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("camera_daemon");
    TCase *tc = tcase_create("camera_daemon");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, a_bad_source_is_a_clear_error);
    tcase_add_test(tc, a_video_file_recorded_from_the_render_daemon);
    tcase_add_test(tc, a_gstreamer_test_source_that_ends_is_reopened);
    suite_add_tcase(s, tc);
    return s;
}
