/* test_screen_camera.c: the labyrinth on a screen, filmed: Xvfb, dfq-screen drawing on it,
 * dfq-camera capturing it through GStreamer's ximagesrc (a real screen capture, through
 * OpenCV), and this test playing the agent, all inside a private network namespace. Every
 * observation must carry the state the screen drew and show exactly that state: the
 * lib/dfq_screen picture through lib/dfq_optics (the plain resize, or the emulation with the
 * camera's noise stream), so no frame is paired with a signal it does not show. A repeated
 * action is answered again; the loop runs at 15 images/s or more; both daemons exit 0. */
#include "dfq_check.h"

#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "camera_client.h"
#include "dfq_optics.h"
#include "dfq_rng.h"
#include "dfq_screen.h"
#include "dfq_world.h"

static char tmpdir[256];

/* Starts Xvfb on a free display; returns its pid and the display number in *display. */
static pid_t start_xvfb(int *display)
{
    int fds[2];
    ck_assert_int_eq(pipe(fds), 0);
    pid_t pid = fork();
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        close(fds[0]);
        dup2(fds[1], 3);
        execlp("Xvfb", "Xvfb", "-displayfd", "3", "-screen", "0", "640x480x24", "-nolisten", "tcp", "-noreset",
               (char *)NULL);
        _exit(127);
    }
    close(fds[1]);
    char buf[32] = {0};
    size_t n = 0;
    while (n < sizeof buf - 1) {
        ssize_t r = read(fds[0], buf + n, sizeof buf - 1 - n);
        if (r <= 0)
            break;
        n += (size_t)r;
        if (strchr(buf, '\n'))
            break;
    }
    close(fds[0]);
    ck_assert_msg(n > 0, "Xvfb did not start (is the xvfb package installed? tools/install-deps)");
    *display = atoi(buf);
    return pid;
}

typedef struct rig {
    pid_t xvfb, screen, camera;
    int display;
    char pipeline[512], stats[300], timing[300];
    cc_client c;
} rig;

static void start_camera(rig *r, int emulate)
{
    char *plain[] = {DFQ_CAMERA_BIN, "--source", r->pipeline, "--stats", r->stats, "--timing", r->timing,
                     "--status-interval", "0.5", NULL};
    char *emu[] = {DFQ_CAMERA_BIN, "--source", r->pipeline, "--emulate", "--seed", "5", "--status-interval", "0.5", NULL};
    r->camera = cc_spawn(emulate ? emu : plain, NULL);
    ck_assert_int_gt(r->camera, 0);
}

static void start_rig(rig *r)
{
    memset(r, 0, sizeof *r);
    snprintf(tmpdir, sizeof tmpdir, "/tmp/dfq-screen-test-XXXXXX");
    ck_assert_ptr_nonnull(mkdtemp(tmpdir));
    snprintf(r->stats, sizeof r->stats, "%s/camera-stats.txt", tmpdir);
    snprintf(r->timing, sizeof r->timing, "%s/camera-timing.csv", tmpdir);
    r->xvfb = start_xvfb(&r->display);
    char disp[32];
    snprintf(disp, sizeof disp, ":%d", r->display);
    char *screen[] = {DFQ_SCREEN_BIN, "--display", disp, "--seed", "3", NULL};
    r->screen = cc_spawn(screen, NULL);
    ck_assert_int_gt(r->screen, 0);
    snprintf(r->pipeline, sizeof r->pipeline,
             "ximagesrc display-name=:%d use-damage=0 startx=0 starty=0 endx=319 endy=239 ! "
             "video/x-raw,framerate=60/1",
             r->display);
    cc_connect(&r->c);
    ck_assert_ptr_nonnull(r->c.lcm);
}

static void stop_rig(rig *r)
{
    cc_close(&r->c);
    if (r->camera)
        ck_assert_int_eq(cc_stop(r->camera, 5000), 0);
    ck_assert_int_eq(cc_stop(r->screen, 5000), 0);
    cc_stop(r->xvfb, 5000);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    ck_assert_int_eq(system(cmd), 0);
}

/* Starts episodes until one is answered (the daemons may still be coming up), then one more
 * whose first observation is returned. */
static const cc_obs *first_episode(rig *r, double x, double y)
{
    for (int k = 0; k < 200 && r->c.n_obs == 0; k++) {
        cc_start_at(&r->c, x, y);
        cc_wait(&r->c, &r->c.n_obs, 0, 100);
    }
    ck_assert_msg(r->c.n_obs > 0, "no observation from dfq-screen + dfq-camera on display :%d", r->display);
    cc_drain(&r->c, 300);
    int before = r->c.n_obs;
    cc_start_at(&r->c, x, y);
    ck_assert_int_eq(cc_wait(&r->c, &r->c.n_obs, before, 3000), 0);
    return cc_last(&r->c);
}

/* The picture the observation must show: the screen's picture of s through the optics. */
static void expected(dfq_state s, const dfq_optics *optics, dfq_rng *rng, uint8_t *want)
{
    dfq_screen_layout l;
    ck_assert_int_eq(dfq_screen_layout_default(&l, 320, 240), 0);
    static uint8_t picture[320 * 240];
    ck_assert_int_eq(dfq_screen_render(&l, &s, picture), 0);
    ck_assert_int_eq(dfq_optics_apply(optics, picture, 320, rng, want), 0);
}

static void check_obs(const cc_obs *o, int64_t episode, int step, dfq_state s, const dfq_optics *optics, dfq_rng *rng)
{
    ck_assert_int_eq(o->episode, episode);
    ck_assert_int_eq(o->step, step);
    ck_assert(o->has_true_state);
    ck_assert_double_eq(o->true_x, s.x);
    ck_assert_double_eq(o->true_y, s.y);
    ck_assert_int_eq(o->width, 80);
    ck_assert_int_eq(o->height, 60);
    uint8_t want[80 * 60];
    expected(s, optics, rng, want);
    int bad = 0;
    for (int i = 0; i < 80 * 60; i++)
        bad += o->pixels[i] != want[i];
    ck_assert_msg(bad == 0, "episode %lld step %d at (%.2f, %.2f): %d of 4800 pixels differ from the drawn state",
                  (long long)episode, step, s.x, s.y, bad);
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

START_TEST(the_camera_sees_what_the_screen_drew)
{
    rig r;
    start_rig(&r);
    start_camera(&r, 0);
    dfq_optics_config cfg;
    dfq_optics_config_plain(&cfg, 320, 240, 80, 60);
    dfq_optics *optics = NULL;
    ck_assert_int_eq(dfq_optics_create(&optics, &cfg), 0);

    /* 3 episodes: into the goal, along walls, the 20-step timeout */
    const struct {
        double x, y;
        const char *moves; /* N S E W */
    } episodes[3] = {{1.5, 0.5, "ENNNEESSSE"}, {0.5, 4.5, "NNWSSSSSEENEESSSE"}, {5.5, 5.5, "NNEENWSWSWSWSWNNNNNN"}};
    int64_t cycles[128];
    int ncycles = 0;
    for (int e = 0; e < 3; e++) {
        dfq_state s = {episodes[e].x, episodes[e].y};
        const cc_obs *o = e == 0 ? first_episode(&r, s.x, s.y) : NULL;
        if (!o) {
            int before = r.c.n_obs;
            cc_start_at(&r.c, s.x, s.y);
            ck_assert_int_eq(cc_wait(&r.c, &r.c.n_obs, before, 3000), 0);
            o = cc_last(&r.c);
        }
        int64_t episode = o->episode;
        check_obs(o, episode, 0, s, optics, NULL);
        dfq_world_episode ep;
        dfq_world_episode_begin(&ep, s);
        for (const char *m = episodes[e].moves; *m && !ep.terminal && !ep.timeout; m++) {
            int a = *m == 'N' ? DFQ_ACTION_NORTH : *m == 'S' ? DFQ_ACTION_SOUTH : *m == 'E' ? DFQ_ACTION_EAST : DFQ_ACTION_WEST;
            double reward;
            ck_assert_int_eq(dfq_world_episode_step(&ep, a, &reward), 0);
            int before = r.c.n_obs;
            int64_t sent = cc_mono_us();
            cc_act(&r.c, a);
            ck_assert_msg(cc_wait(&r.c, &r.c.n_obs, before, 3000) == 0, "no observation for step %d", ep.steps);
            if (ncycles < 128)
                cycles[ncycles++] = r.c.obs_recv_us[r.c.n_obs - 1] - sent;
            o = cc_last(&r.c);
            check_obs(o, episode, ep.steps, ep.state, optics, NULL);
            ck_assert_int_eq(o->last_action, a);
            ck_assert_double_eq(o->reward, reward);
            ck_assert_int_eq(o->terminal, ep.terminal);
            ck_assert_int_eq(o->timeout, ep.timeout);
        }
        ck_assert(ep.terminal || ep.timeout);
        ck_assert_int_eq(e == 2, ep.timeout);
    }
    /* a repeated action (the agent asks again for the step it got): the screen says again that
     * the state is on screen, the camera answers again with the same episode and step */
    const cc_obs *last = cc_last(&r.c);
    cc_obs again_of = *last;
    int before = r.c.n_obs;
    cc_act_for(&r.c, again_of.episode, again_of.step - 1, again_of.last_action);
    ck_assert_msg(cc_wait(&r.c, &r.c.n_obs, before, 3000) == 0, "a repeated action was not answered");
    check_obs(cc_last(&r.c), again_of.episode, again_of.step, (dfq_state){again_of.true_x, again_of.true_y}, optics,
              NULL);
    qsort(cycles, (size_t)ncycles, sizeof cycles[0], cmp_i64);
    double med = cycles[(ncycles - 1) / 2] / 1000.0, p99 = cycles[ncycles - 1] / 1000.0;
    printf("screen + camera: %d steps, action -> observation median %.1f ms, max %.1f ms (%.1f images/s)\n", ncycles,
           med, p99, 1000.0 / med);
    ck_assert_msg(med < 1000.0 / 15.0, "median action -> observation %.1f ms: below 15 images/s", med);
    dfq_optics_destroy(optics);
    optics = NULL;
    ck_assert_int_eq(cc_stop(r.camera, 5000), 0);
    r.camera = 0;
    char text[4096];
    cc_read_file(r.stats, text, sizeof text);
    printf("%s", text);
    ck_assert_msg(strstr(text, "frame-to-action (capture -> action published), all: n ") != NULL, "stats: %s", text);

    /* the emulation: the camera's images are the screen's picture through dfq_optics' emulation
     * with its noise stream (split 2 of --seed), image after image: what dfq-camera-experiment
     * computes in process */
    int statuses = r.c.n_status;
    start_camera(&r, 1);
    ck_assert_msg(cc_wait(&r.c, &r.c.n_status, statuses, 5000) == 0, "the emulating camera did not come up");
    dfq_optics_config_emulate(&cfg, 320, 240, 80, 60);
    ck_assert_int_eq(dfq_optics_create(&optics, &cfg), 0);
    dfq_rng base, noise;
    dfq_rng_seed(&base, 5);
    noise = dfq_rng_split(&base, 2);
    before = r.c.n_obs;
    dfq_state s = {3.5, 3.5};
    cc_start_at(&r.c, s.x, s.y);
    ck_assert_int_eq(cc_wait(&r.c, &r.c.n_obs, before, 3000), 0);
    int64_t episode = cc_last(&r.c)->episode;
    check_obs(cc_last(&r.c), episode, 0, s, optics, &noise);
    ck_assert_double_eq(cc_last(&r.c)->noise_sigma, 0.05);
    dfq_world_episode ep;
    dfq_world_episode_begin(&ep, s);
    const int moves[5] = {DFQ_ACTION_EAST, DFQ_ACTION_SOUTH, DFQ_ACTION_SOUTH, DFQ_ACTION_WEST, DFQ_ACTION_NORTH};
    for (int k = 0; k < 5; k++) {
        double reward;
        ck_assert_int_eq(dfq_world_episode_step(&ep, moves[k], &reward), 0);
        before = r.c.n_obs;
        cc_act(&r.c, moves[k]);
        ck_assert_int_eq(cc_wait(&r.c, &r.c.n_obs, before, 3000), 0);
        check_obs(cc_last(&r.c), episode, ep.steps, ep.state, optics, &noise);
    }
    dfq_optics_destroy(optics);
    stop_rig(&r);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("screen_camera");
    TCase *tc = tcase_create("screen_camera");
    tcase_set_timeout(tc, 120);
    tcase_add_test(tc, the_camera_sees_what_the_screen_drew);
    suite_add_tcase(s, tc);
    return s;
}
