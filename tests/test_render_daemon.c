/* test_render_daemon.c: dfq-render over LCM, run by ctest inside a private network namespace
 * (tools/dfq-netns): episode starts and actions in, the right observations out (states,
 * flags, rewards, pixels equal to lib's reference pipeline, reproducible noise, the same
 * image for an action asked again, streams of its own for a resumed run's world); malformed,
 * oversized, foreign and out-of-sequence messages counted in status_t and dropped while the
 * daemon keeps answering; clean exit on SIGTERM; a dfq-dataset log replayed by
 * lcm-logplayer arrives intact. */
#include "dfq_check.h"
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "bus_wait.h"
#include "child.h"
#include "dfq_channels.h"
#include "dfq_obslog.h"
#include "dfq_world.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"

typedef struct client {
    lcm_t *lcm;
    int n_obs;             /* observations received so far */
    dfq_observation_t obs; /* the last one (pixels copied into px) */
    uint8_t px[900];
    int n_status;
    dfq_status_t st;       /* the last render status (strings not kept) */
    int64_t next_request;  /* request ids for fresh_status */
} client;

static void on_obs(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    client *c = user;
    dfq_observation_t m;
    if (dfq_observation_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    c->obs = m;
    c->obs.pixels = c->px;
    memset(c->px, 0, sizeof c->px);
    if (m.num_pixels <= (int)sizeof c->px)
        memcpy(c->px, m.pixels, (size_t)m.num_pixels);
    dfq_observation_t_decode_cleanup(&m);
    c->n_obs++;
}

static void on_status(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    client *c = user;
    dfq_status_t m;
    if (dfq_status_t_decode(rbuf->data, 0, (int)rbuf->data_size, &m) < 0)
        return;
    if (m.daemon && strcmp(m.daemon, "render") == 0) {
        c->st = m;
        c->st.daemon = NULL;
        c->st.detail = NULL;
        c->n_status++;
    }
    dfq_status_t_decode_cleanup(&m);
}

/* An up-to-date status: asks with a new request id and waits for the status that echoes
 * it; the daemon handles messages in order, so it counts everything sent before. */
static void fresh_status(client *c)
{
    int64_t id = ++c->next_request;
    dfq_status_request_t q = {0, "render", id};
    ck_assert_int_eq(dfq_status_request_t_publish(c->lcm, DFQ_CHANNEL_STATUS_REQUEST, &q), 0);
    for (int k = 0; k < 100; k++) {
        int before = c->n_status;
        ck_assert_msg(bus_wait_count(c->lcm, &c->n_status, before, 2000) == 0, "no status from dfq-render");
        if (c->st.request_id == id)
            return;
    }
    ck_abort_msg("no answer to status request %lld", (long long)id);
}

/* dfq-render with --noise and --seed, and --first-episode unless first is NULL. */
static pid_t spawn_world(const char *noise, const char *seed, const char *first)
{
    char *argv[] = {"dfq-render", "--noise", (char *)noise, "--seed", (char *)seed,
                    "--status-interval", "0.5", first ? "--first-episode" : NULL, (char *)first, NULL};
    pid_t pid = child_spawn(DFQ_RENDER_BIN, argv, NULL);
    ck_assert_int_gt(pid, 0);
    return pid;
}

static pid_t spawn_daemon(const char *noise, const char *seed)
{
    return spawn_world(noise, seed, NULL);
}

static void connect_client(client *c)
{
    memset(c, 0, sizeof *c);
    c->lcm = lcm_create(NULL);
    ck_assert_ptr_nonnull(c->lcm);
    lcm_subscribe(c->lcm, DFQ_CHANNEL_OBSERVATION, on_obs, c);
    lcm_subscribe(c->lcm, DFQ_CHANNEL_STATUS, on_status, c);
    for (int k = 0; k < 100 && c->n_status == 0; k++) { /* until the daemon is up */
        dfq_status_request_t q = {0, "render", 0};
        dfq_status_request_t_publish(c->lcm, DFQ_CHANNEL_STATUS_REQUEST, &q);
        bus_wait_count(c->lcm, &c->n_status, 0, 100);
    }
    ck_assert_msg(c->n_status > 0, "dfq-render did not come up");
}

static void stop_daemon(client *c, pid_t pid)
{
    lcm_destroy(c->lcm);
    ck_assert_int_eq(kill(pid, SIGTERM), 0);
    int st;
    ck_assert_int_eq(waitpid(pid, &st, 0), pid);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 0, "dfq-render did not exit cleanly (status %d)", st);
}

static void start_at(client *c, int64_t episode, double x, double y)
{
    int before = c->n_obs;
    dfq_episode_control_t m = {0, episode, DFQ_EPISODE_CONTROL_T_START_AT, x, y, 0, 0};
    ck_assert_int_eq(dfq_episode_control_t_publish(c->lcm, DFQ_CHANNEL_EPISODE_CONTROL, &m), 0);
    ck_assert_msg(bus_wait_count(c->lcm, &c->n_obs, before, 2000) == 0, "no observation after an episode start");
}

static void act(client *c, int action)
{
    int before = c->n_obs;
    dfq_action_t a = {0, c->obs.episode, c->obs.step, (int8_t)action};
    ck_assert_int_eq(dfq_action_t_publish(c->lcm, DFQ_CHANNEL_ACTION, &a), 0);
    ck_assert_msg(bus_wait_count(c->lcm, &c->n_obs, before, 2000) == 0, "no observation after an action");
}

static void expect_state(const client *c, double x, double y, int32_t step)
{
    ck_assert_double_eq(c->obs.true_x, x);
    ck_assert_double_eq(c->obs.true_y, y);
    ck_assert_int_eq(c->obs.step, step);
    ck_assert_int_eq(c->obs.width, 30);
    ck_assert_int_eq(c->obs.height, 30);
    ck_assert_int_eq(c->obs.num_pixels, 900);
    ck_assert(c->obs.has_true_state);
    /* noise-free pixels: lib's reference renderer, quantised */
    float ref[900];
    uint8_t want[900];
    ck_assert_int_eq(dfq_world_render((dfq_state){x, y}, 30, 30, 5, ref), 0);
    dfq_world_quantize(ref, 900, want);
    ck_assert_mem_eq(c->px, want, 900);
}

START_TEST(episodes_and_actions_round_trip)
{
    pid_t pid = spawn_daemon("0", "5");
    client c;
    connect_client(&c);

    start_at(&c, 0, 3.5, 0.5);
    ck_assert_int_eq(c.obs.episode, 1);
    ck_assert_int_eq(c.obs.last_action, -1);
    ck_assert_double_eq(c.obs.reward, 0.0);
    ck_assert(!c.obs.terminal && !c.obs.timeout);
    ck_assert_double_eq(c.obs.noise_sigma, 0.0);
    ck_assert_int_eq(c.obs.pixels_per_metre, 5);
    expect_state(&c, 3.5, 0.5, 0);
    act(&c, DFQ_ACTION_T_WEST); /* (2,0) is a wall: stays */
    expect_state(&c, 3.5, 0.5, 1);
    ck_assert_double_eq(c.obs.reward, -1.0);
    ck_assert_int_eq(c.obs.last_action, DFQ_ACTION_T_WEST);
    act(&c, DFQ_ACTION_T_NORTH);
    expect_state(&c, 3.5, 1.5, 2);
    act(&c, DFQ_ACTION_T_SOUTH);
    expect_state(&c, 3.5, 0.5, 3);
    ck_assert(!c.obs.terminal);
    act(&c, DFQ_ACTION_T_EAST); /* into the goal */
    expect_state(&c, 4.5, 0.5, 4);
    ck_assert(c.obs.terminal && !c.obs.timeout);
    ck_assert_double_eq(c.obs.reward, -1.0);

    /* after the end: dropped as out of sequence, nothing published */
    int before = c.n_obs;
    dfq_action_t late = {0, 1, 4, DFQ_ACTION_T_WEST};
    dfq_action_t_publish(c.lcm, DFQ_CHANNEL_ACTION, &late);
    fresh_status(&c);
    ck_assert_int_eq(c.obs.step, 4);
    ck_assert_int_eq(c.st.dropped_out_of_sequence, 1);
    bus_wait_drain(c.lcm, 50);
    ck_assert_int_eq(c.n_obs, before);

    /* a random start: reproducible from --seed (starts come from split(base, 1)) */
    dfq_rng base;
    dfq_rng_seed(&base, 5);
    dfq_rng starts = dfq_rng_split(&base, 1);
    dfq_state want = dfq_world_random_start(&starts);
    before = c.n_obs;
    dfq_episode_control_t rnd = {0, 0, DFQ_EPISODE_CONTROL_T_START_RANDOM, 0, 0, 0, 0};
    dfq_episode_control_t_publish(c.lcm, DFQ_CHANNEL_EPISODE_CONTROL, &rnd);
    ck_assert_int_eq(bus_wait_count(c.lcm, &c.n_obs, before, 2000), 0);
    ck_assert_int_eq(c.obs.episode, 2);
    expect_state(&c, want.x, want.y, 0);

    /* a chosen episode number, then the 20-step timeout: not terminal */
    start_at(&c, 10, 0.5, 0.5);
    ck_assert_int_eq(c.obs.episode, 10);
    for (int k = 1; k <= DFQ_WORLD_MAX_STEPS; k++) {
        act(&c, DFQ_ACTION_T_WEST);
        expect_state(&c, 0.5, 0.5, k);
        ck_assert_int_eq(c.obs.timeout, k == DFQ_WORLD_MAX_STEPS);
        ck_assert_int_eq(c.obs.terminal, 0);
    }
    fresh_status(&c);
    ck_assert_int_eq(c.st.episode, 10);
    ck_assert_int_eq(c.st.step, 20);
    ck_assert_int_eq(c.st.dropped_malformed + c.st.dropped_oversized + c.st.unknown, 0);
    ck_assert_int_ge(c.st.published, 4 + 1 + 1 + 1 + 20);
    stop_daemon(&c, pid);
}
END_TEST

/* The last observation is the state s seen with the next noise of `noise`. */
static void expect_noisy(const client *c, dfq_state s, dfq_rng *noise)
{
    float ref[900];
    uint8_t want[900];
    ck_assert_double_eq(c->obs.true_x, s.x);
    ck_assert_double_eq(c->obs.true_y, s.y);
    dfq_world_render(s, 30, 30, 5, ref);
    dfq_world_add_noise(ref, 900, 0.1, noise);
    dfq_world_quantize(ref, 900, want);
    ck_assert_mem_eq(c->px, want, 900);
}

START_TEST(noise_is_reproducible_from_the_seed)
{
    pid_t pid = spawn_daemon("0.1", "9");
    client c;
    connect_client(&c);
    dfq_rng base;
    dfq_rng_seed(&base, 9);
    (void)dfq_rng_split(&base, 1);
    dfq_rng noise = dfq_rng_split(&base, 2);
    float ref[900];
    uint8_t want[900];

    start_at(&c, 0, 1.5, 4.5);
    ck_assert_double_eq_tol(c.obs.noise_sigma, 0.1, 1e-15);
    dfq_world_render((dfq_state){1.5, 4.5}, 30, 30, 5, ref);
    dfq_world_add_noise(ref, 900, 0.1, &noise);
    dfq_world_quantize(ref, 900, want);
    ck_assert_mem_eq(c.px, want, 900);
    act(&c, DFQ_ACTION_T_EAST);
    dfq_world_render((dfq_state){2.5, 4.5}, 30, 30, 5, ref);
    dfq_world_add_noise(ref, 900, 0.1, &noise);
    dfq_world_quantize(ref, 900, want);
    ck_assert_mem_eq(c.px, want, 900);
    /* the agent lost that observation and asks again (step 0, the same action): the same
     * image again, no noise drawn, so the next step's image is the one it would have been */
    int again = c.n_obs;
    dfq_action_t repeat = {0, c.obs.episode, 0, DFQ_ACTION_T_EAST};
    ck_assert_int_eq(dfq_action_t_publish(c.lcm, DFQ_CHANNEL_ACTION, &repeat), 0);
    ck_assert_msg(bus_wait_count(c.lcm, &c.n_obs, again, 2000) == 0, "no observation for an action asked again");
    ck_assert_int_eq(c.obs.step, 1);
    ck_assert_mem_eq(c.px, want, 900);
    act(&c, DFQ_ACTION_T_NORTH);
    ck_assert_int_eq(c.obs.step, 2);
    dfq_world_render((dfq_state){c.obs.true_x, c.obs.true_y}, 30, 30, 5, ref);
    dfq_world_add_noise(ref, 900, 0.1, &noise);
    dfq_world_quantize(ref, 900, want);
    ck_assert_mem_eq(c.px, want, 900);

    /* reseeding through episode control restarts both streams */
    dfq_rng_seed(&base, 1234);
    dfq_rng starts = dfq_rng_split(&base, 1);
    noise = dfq_rng_split(&base, 2);
    dfq_state s = dfq_world_random_start(&starts);
    int before = c.n_obs;
    dfq_episode_control_t m = {0, 0, DFQ_EPISODE_CONTROL_T_START_RANDOM, 0, 0, 1, 1234};
    dfq_episode_control_t_publish(c.lcm, DFQ_CHANNEL_EPISODE_CONTROL, &m);
    ck_assert_int_eq(bus_wait_count(c.lcm, &c.n_obs, before, 2000), 0);
    expect_noisy(&c, s, &noise);
    stop_daemon(&c, pid);
}
END_TEST

/* Starts an unnumbered episode at a random start and waits for its observation. */
static void start_random(client *c)
{
    int before = c->n_obs;
    dfq_episode_control_t m = {0, 0, DFQ_EPISODE_CONTROL_T_START_RANDOM, 0, 0, 0, 0};
    ck_assert_int_eq(dfq_episode_control_t_publish(c->lcm, DFQ_CHANNEL_EPISODE_CONTROL, &m), 0);
    ck_assert_msg(bus_wait_count(c->lcm, &c->n_obs, before, 2000) == 0, "no observation after a random start");
}

/* A resumed run's world (--first-episode 7) numbers the unnumbered episodes from 7 and draws
 * its starts and noise from base stream 3 + 7 of the seed's, not the first world's again. */
START_TEST(a_resumed_world_draws_streams_of_its_own)
{
    dfq_rng first, seeded;
    dfq_rng_seed(&first, 5);
    seeded = first;
    dfq_rng resumed = dfq_rng_split(&seeded, 3 + 7);
    dfq_rng first_starts = dfq_rng_split(&first, 1);
    dfq_rng starts = dfq_rng_split(&resumed, 1), noise = dfq_rng_split(&resumed, 2);
    pid_t pid = spawn_world("0.1", "5", "7");
    client c;
    connect_client(&c);
    int differs = 0;
    for (int k = 0; k < 3; k++) {
        dfq_state s = dfq_world_random_start(&starts), old = dfq_world_random_start(&first_starts);
        differs += s.x != old.x || s.y != old.y;
        start_random(&c);
        ck_assert_int_eq(c.obs.episode, 7 + k);
        expect_noisy(&c, s, &noise);
    }
    ck_assert_msg(differs > 0, "the resumed world's starts are the first world's");
    stop_daemon(&c, pid);
}
END_TEST

static void send_raw(client *c, const char *channel, const void *data, size_t n)
{
    ck_assert_int_eq(lcm_publish(c->lcm, channel, data, (unsigned int)n), 0);
}

START_TEST(bad_messages_are_counted_and_dropped)
{
    pid_t pid = spawn_daemon("0", "1");
    client c;
    connect_client(&c);
    fresh_status(&c);
    dfq_status_t s0 = c.st;
    uint8_t buf[1024];

    /* before any episode: out of sequence */
    dfq_action_t early = {0, 1, 0, DFQ_ACTION_T_EAST};
    dfq_action_t_publish(c.lcm, DFQ_CHANNEL_ACTION, &early);
    /* unknown: too short for a fingerprint; random bytes; another type on the channel */
    send_raw(&c, DFQ_CHANNEL_ACTION, "abc", 3);
    for (int i = 0; i < 64; i++)
        buf[i] = (uint8_t)(i * 37 + 11);
    send_raw(&c, DFQ_CHANNEL_ACTION, buf, 64);
    dfq_status_request_t q = {0, "render", 0};
    int n = dfq_status_request_t_encode(buf, 0, sizeof buf, &q);
    ck_assert_int_gt(n, 0);
    send_raw(&c, DFQ_CHANNEL_ACTION, buf, (size_t)n);
    /* malformed: a truncated action, an action out of range, bad episode controls */
    dfq_action_t a = {0, 1, 0, DFQ_ACTION_T_EAST};
    n = dfq_action_t_encode(buf, 0, sizeof buf, &a);
    send_raw(&c, DFQ_CHANNEL_ACTION, buf, (size_t)n - 3);
    dfq_status_request_t cut = {0, "render", 5};
    n = dfq_status_request_t_encode(buf, 0, sizeof buf, &cut);
    send_raw(&c, DFQ_CHANNEL_STATUS_REQUEST, buf, (size_t)n - 4); /* string kept, id cut off */
    n = dfq_action_t_encode(buf, 0, sizeof buf, &a);
    a.action = 9;
    dfq_action_t_publish(c.lcm, DFQ_CHANNEL_ACTION, &a);
    dfq_episode_control_t ec = {0, 0, 7, 0, 0, 0, 0};
    dfq_episode_control_t_publish(c.lcm, DFQ_CHANNEL_EPISODE_CONTROL, &ec);
    dfq_episode_control_t wall = {0, 0, DFQ_EPISODE_CONTROL_T_START_AT, 2.5, 0.5, 0, 0};
    dfq_episode_control_t_publish(c.lcm, DFQ_CHANNEL_EPISODE_CONTROL, &wall);
    dfq_episode_control_t nan = {0, 0, DFQ_EPISODE_CONTROL_T_START_AT, NAN, 0.5, 0, 0};
    dfq_episode_control_t_publish(c.lcm, DFQ_CHANNEL_EPISODE_CONTROL, &nan);
    dfq_episode_control_t outside = {0, 0, DFQ_EPISODE_CONTROL_T_START_AT, 6.5, 0.5, 0, 0};
    dfq_episode_control_t_publish(c.lcm, DFQ_CHANNEL_EPISODE_CONTROL, &outside);
    /* oversized: on the action and the control channel */
    uint8_t *big = calloc(1, 100000);
    ck_assert_ptr_nonnull(big);
    memcpy(big, buf, 8); /* even with the right fingerprint */
    send_raw(&c, DFQ_CHANNEL_ACTION, big, 100000);
    send_raw(&c, DFQ_CHANNEL_EPISODE_CONTROL, big, 300);
    free(big);
    fresh_status(&c);
    ck_assert_int_eq(c.st.unknown - s0.unknown, 3);
    ck_assert_int_eq(c.st.dropped_malformed - s0.dropped_malformed, 7);
    ck_assert_int_eq(c.st.dropped_oversized - s0.dropped_oversized, 2);
    ck_assert_int_eq(c.st.dropped_out_of_sequence - s0.dropped_out_of_sequence, 1);
    ck_assert_int_eq(c.n_obs, 0); /* none of them started an episode */

    /* still serving: an episode, then stale and duplicate actions */
    start_at(&c, 0, 5.5, 5.5);
    ck_assert_int_eq(c.obs.episode, 1);
    act(&c, DFQ_ACTION_T_SOUTH);
    expect_state(&c, 5.5, 4.5, 1);
    dfq_action_t dup = {0, 1, 0, DFQ_ACTION_T_WEST};       /* step 0 again, another action */
    dfq_action_t_publish(c.lcm, DFQ_CHANNEL_ACTION, &dup);
    dfq_action_t wrong_ep = {0, 7, 1, DFQ_ACTION_T_SOUTH}; /* another episode */
    dfq_action_t_publish(c.lcm, DFQ_CHANNEL_ACTION, &wrong_ep);
    dfq_episode_control_t old = {0, 1, DFQ_EPISODE_CONTROL_T_START_AT, 1.5, 1.5, 0, 0};
    dfq_episode_control_t_publish(c.lcm, DFQ_CHANNEL_EPISODE_CONTROL, &old); /* not above 1 */
    fresh_status(&c);
    ck_assert_int_eq(c.st.dropped_out_of_sequence - s0.dropped_out_of_sequence, 4);
    ck_assert_int_eq(c.obs.step, 1);
    act(&c, DFQ_ACTION_T_WEST);
    expect_state(&c, 4.5, 4.5, 2);
    /* status requests for other daemons are not answered */
    int before = c.n_status;
    dfq_status_request_t other = {0, "trainer", 99};
    dfq_status_request_t_publish(c.lcm, DFQ_CHANNEL_STATUS_REQUEST, &other);
    bus_wait_drain(c.lcm, 100);
    ck_assert_int_le(c.n_status - before, 1); /* at most a heartbeat (every 0.5 s) */
    ck_assert(c.st.request_id != 99);
    stop_daemon(&c, pid);
}
END_TEST

START_TEST(logplayer_replays_a_dataset_log)
{
    char path[64], cmd[512];
    snprintf(path, sizeof path, "/tmp/dfq_test_replay_%ld.lcmlog", (long)getpid());
    snprintf(cmd, sizeof cmd, "'%s' --count 40 --noise 0.1 --seed 3 --out '%s' 2>/dev/null",
             DFQ_DATASET_BIN, path);
    ck_assert_int_eq(system(cmd), 0);
    dfq_obslog log;
    ck_assert_int_eq(dfq_obslog_read(path, NULL, &log), 0);
    ck_assert_uint_eq(log.count, 40);
    client c;
    memset(&c, 0, sizeof c);
    c.lcm = lcm_create(NULL);
    ck_assert_ptr_nonnull(c.lcm);
    lcm_subscribe(c.lcm, DFQ_CHANNEL_OBSERVATION, on_obs, &c);
    char *player[] = {"lcm-logplayer", "--speed=1", path, NULL};
    pid_t pid = child_spawn("lcm-logplayer", player, NULL);
    ck_assert_int_gt(pid, 0);
    /* 40 images 1 ms apart; compare each as it arrives */
    int seen = 0;
    while (seen < 40 && bus_wait_count(c.lcm, &c.n_obs, seen, 5000) == 0) {
        ck_assert_int_eq(c.n_obs, seen + 1);
        ck_assert_mem_eq(c.px, log.pixels + (size_t)seen * 900, 900);
        ck_assert_double_eq(c.obs.true_x, log.states[2 * seen]);
        seen++;
    }
    int st;
    waitpid(pid, &st, 0);
    ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 0, "lcm-logplayer failed (%d)", st);
    ck_assert_int_eq(seen, 40);
    lcm_destroy(c.lcm);
    dfq_obslog_free(&log);
    unlink(path);
}
END_TEST

START_TEST(command_line)
{
    char cmd[512];
    snprintf(cmd, sizeof cmd, "'%s' --help >/dev/null", DFQ_RENDER_BIN);
    ck_assert_int_eq(system(cmd), 0);
    static const char *bad[] = {"--noise -1", "--noise abc", "--seed -3", "--width 0", "--ppm x", "--first-episode 0",
                                "--frobnicate", "--noise"};
    for (size_t k = 0; k < sizeof bad / sizeof bad[0]; k++) {
        snprintf(cmd, sizeof cmd, "'%s' %s 2>/dev/null", DFQ_RENDER_BIN, bad[k]);
        int st = system(cmd);
        ck_assert_msg(WIFEXITED(st) && WEXITSTATUS(st) == 2, "'%s' exited %d", bad[k], st);
    }
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("render_daemon");
    TCase *tc = tcase_create("lcm");
    tcase_add_test(tc, command_line);
    tcase_add_test(tc, episodes_and_actions_round_trip);
    tcase_add_test(tc, noise_is_reproducible_from_the_seed);
    tcase_add_test(tc, a_resumed_world_draws_streams_of_its_own);
    tcase_add_test(tc, bad_messages_are_counted_and_dropped);
    tcase_add_test(tc, logplayer_replays_a_dataset_log);
    tcase_set_timeout(tc, 100);
    suite_add_tcase(s, tc);
    return s;
}
