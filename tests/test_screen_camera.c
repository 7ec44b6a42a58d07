/* test_screen_camera.c: the labyrinth on a screen, filmed: Xvfb, dfq-screen drawing on it,
 * dfq-camera capturing it through GStreamer's ximagesrc (a real screen capture, through
 * OpenCV), and this test playing the agent, all inside a private network namespace. Every
 * observation must carry the state the screen drew and show exactly that state: the
 * lib/dfq_screen picture through lib/dfq_optics (the plain resize, or the emulation with the
 * camera's noise stream), so no frame is paired with a signal it does not show. A repeated
 * action is answered again; the loop runs at 15 images/s or more; both daemons exit 0.
 * Hostile input (issue 16): the probe's malformed datagrams on every channel, then a flood
 * (dfq-flood on the channels the two daemons serve); both must survive, count exactly the
 * flood's messages as drops (status_t; less only by what the kernel dropped at their
 * sockets) and still answer an episode with the right pictures. */
#include "dfq_check.h"

#include <dirent.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include "camera_client.h"
#include "child.h"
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
    r->camera = child_spawn(DFQ_CAMERA_BIN, emulate ? emu : plain, NULL);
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
    r->screen = child_spawn(screen[0], screen, NULL);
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
        ck_assert_int_eq(child_stop(r->camera, 5000), 0);
    ck_assert_int_eq(child_stop(r->screen, 5000), 0);
    child_stop(r->xvfb, 5000);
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

/* The rig with a camera that resizes plainly, and those optics (cfg: their configuration). */
static dfq_optics *start_filming(rig *r, dfq_optics_config *cfg)
{
    start_rig(r);
    start_camera(r, 0);
    dfq_optics_config_plain(cfg, 320, 240, 80, 60);
    dfq_optics *optics = NULL;
    ck_assert_int_eq(dfq_optics_create(&optics, cfg), 0);
    return optics;
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

START_TEST(the_camera_sees_what_the_screen_drew)
{
    rig r;
    dfq_optics_config cfg;
    dfq_optics *optics = start_filming(&r, &cfg);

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
            int64_t sent = bus_wait_clock_us();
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
    ck_assert_int_eq(child_stop(r.camera, 5000), 0);
    r.camera = 0;
    char text[4096];
    cc_read_file(r.stats, text, sizeof text);
    printf("%s", text);
    ck_assert_msg(strstr(text, "frame-to-action (capture -> action published), all: n ") != NULL, "stats: %s", text);

    /* the emulation: the camera's images are the screen's picture through dfq_optics' emulation
     * with its noise stream (split 2 of --seed), image after image: what dfq-experiment --sensor camera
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

/* Datagrams the kernel dropped at the UDP sockets of process pid (/proc/net/udp). */
static long socket_drops(pid_t pid)
{
    char path[64], link[128], line[512];
    long inodes[64];
    int n = 0;
    snprintf(path, sizeof path, "/proc/%d/fd", (int)pid);
    DIR *dir = opendir(path);
    if (!dir)
        return 0;
    struct dirent *e;
    while ((e = readdir(dir)) != NULL && n < 64) {
        char fd[400];
        snprintf(fd, sizeof fd, "%s/%s", path, e->d_name);
        ssize_t k = readlink(fd, link, sizeof link - 1);
        if (k > 0) {
            link[k] = 0;
            long inode;
            if (sscanf(link, "socket:[%ld]", &inode) == 1)
                inodes[n++] = inode;
        }
    }
    closedir(dir);
    FILE *f = fopen("/proc/net/udp", "r");
    long drops = 0;
    if (!f)
        return 0;
    while (fgets(line, sizeof line, f)) {
        long inode, d;
        /* sl local rem st tx:rx tr:when retrnsmt uid timeout inode ref pointer drops */
        if (sscanf(line, " %*s %*s %*s %*s %*s %*s %*s %*s %*s %ld %*s %*s %ld", &inode, &d) == 2)
            for (int i = 0; i < n; i++)
                if (inodes[i] == inode)
                    drops += d;
    }
    fclose(f);
    return drops;
}

/* The sum of "sent CHANNEL KIND COUNT" lines of dfq-flood's output for the channels in
 * `channels` (",A,B,"). */
static long flood_sent(const char *out, const char *channels, const char *kind)
{
    FILE *f = fopen(out, "r");
    ck_assert_ptr_nonnull(f);
    char ch[64], k[32], key[70];
    long count, sum = 0;
    while (fscanf(f, "sent %63s %31s %ld\n", ch, k, &count) == 3) {
        snprintf(key, sizeof key, ",%s,", ch);
        if (strstr(channels, key) && !strcmp(k, kind))
            sum += count;
    }
    fclose(f);
    return sum;
}

/* 1 if the child pid has not exited. */
static int running(pid_t pid)
{
    int st;
    return waitpid(pid, &st, WNOHANG) == 0;
}

#define SERVED_BY_SCREEN ",DFQ_EPISODE_CONTROL,DFQ_ACTION,DFQ_STATUS_REQUEST,"
#define SERVED_BY_CAMERA ",DFQ_DRAWN,DFQ_ACTION,DFQ_STATUS,DFQ_STATUS_REQUEST,"

START_TEST(screen_and_camera_survive_the_probe_and_a_flood)
{
    rig r;
    dfq_optics_config cfg;
    dfq_optics *optics = start_filming(&r, &cfg);
    const cc_obs *o = first_episode(&r, 1.5, 0.5);
    check_obs(o, o->episode, 0, (dfq_state){1.5, 0.5}, optics, NULL);

    /* the probe: every kind of malformed datagram on every channel the two serve (before the
     * fix one status request with a negative string length killed both daemons, exit 139) */
    char cmd[1024], out[300], text[8192];
    snprintf(out, sizeof out, "%s/probe.out", tmpdir);
    snprintf(cmd, sizeof cmd,
             "for c in DFQ_EPISODE_CONTROL DFQ_ACTION DFQ_STATUS_REQUEST DFQ_DRAWN DFQ_STATUS; do "
             "%s --channel $c --pause 50 || exit 1; done > %s && %s --channel none --status screen,camera >> %s",
             DFQ_PROBE_BIN, out, DFQ_PROBE_BIN, out);
    int st = system(cmd);
    cc_read_file(out, text, sizeof text);
    printf("%s", text);
    ck_assert_msg(st == 0 && running(r.screen) && running(r.camera), "after the probe (%d):\n%s", st, text);

    /* the flood: malformed, oversized and wrong-type messages on the channels the two serve */
    cc_drain(&r.c, 300);
    ck_assert_int_eq(cc_ask_status(&r.c, 501, 3000), 0);
    dfq_proto_status before[2] = {r.c.last[CC_SCREEN], r.c.last[CC_CAMERA]};
    long drops0[2] = {socket_drops(r.screen), socket_drops(r.camera)};
    snprintf(out, sizeof out, "%s/flood.out", tmpdir);
    snprintf(cmd, sizeof cmd,
             "%s --lcm-url udpm://239.255.76.67:7667?ttl=0 --rate 4000 --seconds 3 --channels "
             "DFQ_EPISODE_CONTROL,DFQ_ACTION,DFQ_STATUS_REQUEST,DFQ_DRAWN,DFQ_STATUS > %s",
             DFQ_FLOOD_BIN, out);
    ck_assert_int_eq(system(cmd), 0);
    cc_drain(&r.c, 500); /* what is still queued */
    ck_assert_msg(running(r.screen) && running(r.camera), "a daemon died in the flood");
    ck_assert_int_eq(cc_ask_status(&r.c, 502, 3000), 0);
    long lost[2] = {socket_drops(r.screen) - drops0[0], socket_drops(r.camera) - drops0[1]};
    for (int k = 0; k < 2; k++) {
        const char *served = k == CC_SCREEN ? SERVED_BY_SCREEN : SERVED_BY_CAMERA;
        long sm = flood_sent(out, served, "malformed"), so = flood_sent(out, served, "oversized"),
             su = flood_sent(out, served, "wrong");
        const dfq_proto_status *a = &before[k], *b = &r.c.last[k];
        long m = (long)(b->dropped_malformed - a->dropped_malformed), ov = (long)(b->dropped_oversized - a->dropped_oversized),
             u = (long)(b->unknown - a->unknown);
        printf("flood: %s: sent malformed %ld, oversized %ld, wrong type %ld; counted malformed %ld, oversized %ld, "
               "unknown %ld (kernel socket drops %ld)\n",
               k == CC_SCREEN ? "screen" : "camera", sm, so, su, m, ov, u, lost[k]);
        ck_assert_int_gt(sm, 1000);
        ck_assert(m <= sm && ov <= so && u <= su);
        ck_assert_msg(sm + so + su - m - ov - u <= lost[k], "%ld flood messages uncounted, %ld dropped by the kernel",
                      sm + so + su - m - ov - u, lost[k]);
    }

    /* and both still do their job: an episode, every picture the drawn state */
    dfq_state s = {0.5, 4.5};
    int n0 = r.c.n_obs;
    cc_start_at(&r.c, s.x, s.y);
    ck_assert_int_eq(cc_wait(&r.c, &r.c.n_obs, n0, 3000), 0);
    int64_t episode = cc_last(&r.c)->episode;
    check_obs(cc_last(&r.c), episode, 0, s, optics, NULL);
    dfq_world_episode ep;
    dfq_world_episode_begin(&ep, s);
    const int moves[4] = {DFQ_ACTION_NORTH, DFQ_ACTION_EAST, DFQ_ACTION_SOUTH, DFQ_ACTION_SOUTH};
    for (int k = 0; k < 4; k++) {
        double reward;
        ck_assert_int_eq(dfq_world_episode_step(&ep, moves[k], &reward), 0);
        n0 = r.c.n_obs;
        cc_act(&r.c, moves[k]);
        ck_assert_int_eq(cc_wait(&r.c, &r.c.n_obs, n0, 3000), 0);
        check_obs(cc_last(&r.c), episode, ep.steps, ep.state, optics, NULL);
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
    tcase_add_test(tc, screen_and_camera_survive_the_probe_and_a_flood);
    suite_add_tcase(s, tc);
    return s;
}
