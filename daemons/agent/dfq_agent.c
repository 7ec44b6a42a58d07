/* dfq_agent.c: dfq-agent, the agent daemon: step B of DFQ (paper section III-C) and the
 * experiment's driver (section VI). It starts episodes in the world (episode_control_t to the
 * render or camera daemon, whose task_t on DFQ_TASK it waits for first and takes the
 * actions, the evaluation starts and the checks of every observation from), encodes each observation with the current encoder, acts
 * epsilon-greedily on the current Q-function (uniformly at random before the first model:
 * the initial strategy pi_0), and publishes every completed transition (o_t, a_t, r_t+1,
 * o_t+1, flags, seq) until the trainer acknowledges it as durably stored (trainer_state_t),
 * sending again what is not acknowledged. New models are fetched in chunks
 * (model_request_t -> model_chunk_t) and swapped in between episodes, only once whole and
 * only if both the announced CRC and the model file's own CRC hold. After every training
 * episode (every N-th with --eval-every N, and the last) it evaluates the greedy policy from
 * the task's evaluation starts (fresh noise, no exploration, nothing stored) and publishes an
 * evaluation_t and a line of curve.csv.
 *
 * Synchronous mode (--mode sync) waits after each training episode for the model that covers
 * all of its transitions, as the paper's loop does, so a run is reproducible from its seeds;
 * asynchronous mode keeps acting with whatever model it has while the trainer trains.
 *
 * Random numbers as in dfq-experiment: the seed seeds a dfq_rng `base`; splits 1 and 2 are the
 * world's (its starts and noise: give dfq-render the same --seed), exploration draws from
 * split 3 and the evaluation from split 4.
 *
 * Surviving its own crash (--spool FILE): every numbered transition is appended to FILE and
 * synced before it is published (one sync per training episode: dfq_agent_transitions.c);
 * an agent started again on the same spool sends the ones the
 * trainer has not stored, with their numbers and bytes, before any new one. --resume goes on
 * with the episode count of the --curve file. A world that was restarted (its episode numbers
 * start again at 1) is asked for an episode by number after a start timeout.
 *
 * A robot of a fleet (--fleet, its identity the training world's --world NAME): its
 * transitions carry that name and the robot's own numbers (fleet_transition_t), the trainer
 * acknowledges them per robot (robot_ack_t), and --trainer-lcm-url may put the trainer on a
 * bus of its own while the world stays on the robot's.
 *
 * This file is the daemon's core: setup, the schedule (drive), the buses, status and the end.
 * The concerns live in files of their own (dfq_agent.h lists them).
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "dfq_agent.h"
#include "dfq_autoencoder.h"
#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_error.h"
#include "dfq_train.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"

/* A file the agent must write could not be: says which and why (errno), stops, exits 1. */
void agent_write_failed(agent *a, const char *path, int rc)
{
    fprintf(stderr, PROGRAM ": cannot write %s: %s; stopping\n", path,
            rc == DFQ_ERR_IO && errno ? strerror(errno) : dfq_strerror(rc));
    a->write_failed = 1;
    dfq_daemon_request_stop();
}

static void publish_status(agent *a, int64_t request_id)
{
    static const char *phases[] = {"idle", "starting an episode", "acting", "waiting for the trainer", "done"};
    const agent_transitions *tx = &a->tx;
    snprintf(a->detail, sizeof a->detail,
             "%s%s; %ld episodes, model %" PRId64 " gen %d; %zu unacknowledged, %" PRId64 " published, %" PRId64
             " re-sends; trainer %s; %" PRId64 " world timeouts",
             a->ep.eval && a->ep.phase != PHASE_IDLE ? "evaluating, " : "", phases[a->ep.phase], a->train_done,
             a->m.cur.id, a->m.cur.generation, tx->qn - tx->qhead, tx->seq_base ? tx->seq_base + tx->created - 1 : 0,
             tx->resends, a->tr.heard ? (a->tr.silent_logged_us ? "silent" : "heard") : "not heard yet",
             a->ep.world_timeouts);
    dfq_status_t st;
    dfq_daemon_fill_status(&a->ctr, NAME, a->detail, a->ep.episode, a->ep.step, &st);
    st.request_id = request_id;
    if (dfq_status_t_publish(a->trainer_w->lcm, DFQ_CHANNEL_STATUS, &st) == 0)
        a->ctr.published++;
}

static void on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((agent_world *)user)->a;
    int64_t id;
    if (dfq_daemon_status_request_for(&a->ctr, NAME, rbuf, channel, &id))
        publish_status(a, id);
}

/* PHASE_IDLE: the next evaluation or training episode, or the end, once the worlds they
 * run in have announced their tasks. */
static void drive_idle(agent *a, int64_t now)
{
    int evaluating = a->o.evaluations || a->ev.due;
    const agent_world *w = !evaluating ? &a->train_w : a->o.eval == EVAL_WORLD ? a->eval_w : NULL;
    if (w && !agent_task_ready(a, w, now))
        return; /* (an evaluation in process needs no world) */
    if (a->o.evaluations) { /* evaluation mode: --model's or the trainer's latest model */
        if (a->ev.done >= a->o.evaluations) {
            a->ep.phase = PHASE_DONE;
            return;
        }
        if (!a->o.model && !a->m.pending && a->m.cur.id == 0)
            return; /* no model from the trainer yet */
        agent_begin_evaluation(a);
        return;
    }
    if (a->ev.due) {
        agent_begin_evaluation(a);
        return;
    }
    if (a->o.episodes > 0 && a->train_done >= a->o.episodes) {
        a->ep.phase = PHASE_DONE;
        return;
    }
    a->pr.t_phase = dfq_train_clock();
    agent_begin_episode(a, 0);
}

/* One step of the episode schedule. */
static void drive(agent *a, int64_t now)
{
    switch (a->ep.phase) {
    case PHASE_IDLE:
        drive_idle(a, now);
        return;
    case PHASE_STARTING:
    case PHASE_ACTING:
        if (now - a->ep.sent_us > (int64_t)(a->o.step_timeout * 1e6))
            agent_world_timeout(a);
        return;
    case PHASE_WAIT_MODEL: {
        if (!a->tx.seq_base)
            break;
        if (agent_model_covers(a, a->tx.seq_base + a->wait_seq - 1)) {
            agent_install_pending(a);
            a->pr.t_wait += dfq_train_clock() - a->pr.t_phase;
            a->ep.phase = PHASE_IDLE;
            return;
        }
        break;
    }
    default:
        return;
    }
    if (a->ep.phase == PHASE_WAIT_MODEL && now - a->wait_logged_us > 10000000) {
        a->wait_logged_us = now;
        fprintf(stderr, PROGRAM ": waiting for the model covering transition %" PRId64 " (trainer %s)\n",
                a->tx.seq_base ? a->tx.seq_base + a->wait_seq - 1 : a->wait_seq,
                a->tr.heard ? "heard" : "not heard yet");
    }
}

enum { SIDE_WORLD = 1, SIDE_TRAINER = 2 };

/* Subscribes handler on channel of bus w (with the daemons' queue capacity). */
static int subscribe(agent_world *w, const char *channel, lcm_msg_handler_t handler)
{
    lcm_subscription_t *s = lcm_subscribe(w->lcm, channel, handler, w);
    if (!s)
        return DFQ_ERR_LCM;
    lcm_subscription_set_queue_capacity(s, DFQ_DAEMON_QUEUE_CAPACITY);
    return DFQ_OK;
}

/* A bus with a world on it (SIDE_WORLD), the trainer (SIDE_TRAINER), or both. */
static int open_world(agent *a, agent_world *w, const char *url, const char *name, int sides)
{
    w->a = a;
    w->name = name;
    w->lcm = lcm_create(url);
    if (!w->lcm)
        return DFQ_ERR_LCM;
    int rc = DFQ_OK;
    if (sides & SIDE_WORLD) {
        rc = subscribe(w, DFQ_CHANNEL_OBSERVATION, agent_on_observation);
        if (!rc)
            rc = subscribe(w, DFQ_CHANNEL_TASK, agent_on_task);
    }
    if (!rc && (sides & SIDE_TRAINER)) {
        rc = subscribe(w, DFQ_CHANNEL_TRAINER_STATE, agent_on_trainer_state);
        if (!rc)
            rc = subscribe(w, DFQ_CHANNEL_MODEL_CHUNK, agent_on_chunk);
        if (!rc)
            rc = subscribe(w, DFQ_CHANNEL_MODEL, agent_on_model);
        if (!rc)
            rc = subscribe(w, DFQ_CHANNEL_STATUS_REQUEST, on_status_request);
        if (!rc && a->o.fleet)
            rc = subscribe(w, DFQ_CHANNEL_ROBOT_ACK, agent_on_robot_ack);
    }
    return rc;
}

/* Handles what arrived on the buses (training, evaluation, trainer's), waiting at most
 * timeout_ms. */
static int handle_messages(agent *a, int timeout_ms)
{
    agent_world *ws[3] = {&a->train_w, a->eval_w != &a->train_w ? a->eval_w : NULL,
                          a->trainer_w != &a->train_w ? a->trainer_w : NULL};
    struct pollfd p[3];
    int n = 0;
    for (int i = 0; i < 3; i++)
        if (ws[i])
            ws[n] = ws[i], p[n++] = (struct pollfd){lcm_get_fileno(ws[i]->lcm), POLLIN, 0};
    int r = poll(p, (nfds_t)n, timeout_ms);
    if (r < 0)
        return errno == EINTR ? 0 : DFQ_ERR_LCM;
    for (int i = 0; i < n; i++)
        for (int k = 0; k < 64 && (p[i].revents & POLLIN); k++) {
            if (lcm_handle(ws[i]->lcm) != 0)
                return DFQ_ERR_LCM;
            struct pollfd q = {p[i].fd, POLLIN, 0};
            if (poll(&q, 1, 0) <= 0)
                break;
        }
    return 0;
}

/* pi_0: a random encoder (step A, the same for the same seed) and no Q-function, acting
 * with a->num_actions actions; replaces the current policy. 0, or the exit status. */
int agent_random_policy(agent *a)
{
    dfq_net *ae = NULL, *enc = NULL;
    dfq_policy *p = NULL;
    int rc = dfq_autoencoder_create(&ae, a->o.topology, (uint64_t)a->o.seed);
    if (!rc)
        rc = dfq_autoencoder_encoder(&enc, ae);
    if (!rc)
        rc = dfq_policy_create(&p, enc, NULL, a->num_actions, (int)a->o.threads);
    dfq_net_destroy(ae);
    dfq_net_destroy(enc);
    if (rc) {
        fprintf(stderr, PROGRAM ": bad --topology '%s': %s\n", a->o.topology, dfq_strerror(rc));
        return 2;
    }
    dfq_policy_destroy(a->m.policy);
    a->m.policy = p;
    return 0;
}

/* The random numbers (as dfq-experiment's), pi_0 or --model's policy, the buses, then the
 * curve and the spool (nothing is written before the buses exist). 0, the exit status, or -1
 * after --check-options (exit 0). */
static int setup(agent *a)
{
    a->pr.best = -1e9;
    a->pr.first_at_5_6 = a->pr.first_at_best = -1;
    dfq_transfer_rx_init(&a->m.rx);
    dfq_rng base;
    dfq_rng_seed(&base, (uint64_t)a->o.seed);
    (void)dfq_rng_split(&base, 1); /* the world's starts */
    (void)dfq_rng_split(&base, 2); /* the world's noise */
    a->act_rng = dfq_rng_split(&base, 3);
    a->eval_rng = dfq_rng_split(&base, 4);
    a->num_actions = DFQ_WORLD_ACTIONS;
    int rc = agent_check_curve(a);
    if (!rc)
        rc = agent_random_policy(a);
    if (rc)
        return rc;
    if (a->o.check_only)
        return -1; /* --check-options: the options and the topology hold; nothing opened */
    a->inputs = dfq_policy_inputs(a->m.policy);
    a->ep.prev_pixels = malloc(a->inputs);
    a->ep.pair = malloc(a->inputs);
    if (!a->ep.prev_pixels || !a->ep.pair)
        return 1;
    if (a->o.model && agent_start_model(a))
        return 1;
    dfq_daemon_counters_init(&a->ctr);
    int sides = a->o.trainer_url ? SIDE_WORLD : SIDE_WORLD | SIDE_TRAINER;
    if (open_world(a, &a->train_w, a->o.url, "the training bus", sides)) {
        fprintf(stderr, PROGRAM ": cannot create the LCM instance (check --lcm-url)\n");
        return 1;
    }
    a->eval_w = a->trainer_w = &a->train_w;
    if (a->o.trainer_url) {
        if (open_world(a, &a->trainer_w_own, a->o.trainer_url, "the trainer's bus", SIDE_TRAINER)) {
            fprintf(stderr, PROGRAM ": cannot create the LCM instance (check --trainer-lcm-url)\n");
            return 1;
        }
        a->trainer_w = &a->trainer_w_own;
    }
    if (a->o.eval_url) {
        if (open_world(a, &a->eval_w_own, a->o.eval_url, "the evaluation bus", SIDE_WORLD)) {
            fprintf(stderr, PROGRAM ": cannot create the LCM instance (check --eval-lcm-url)\n");
            return 1;
        }
        a->eval_w = &a->eval_w_own;
    }
    if (agent_open_curve(a) || agent_open_spool(a))
        return 1;
    if (dfq_daemon_install_signals() != 0) {
        fprintf(stderr, PROGRAM ": cannot install signal handlers\n");
        return 1;
    }
    return 0;
}

static void print_start(const agent *a)
{
    if (a->o.quiet)
        return;
    if (a->o.evaluations)
        printf(PROGRAM ": evaluation mode: %ld evaluations, %s\n", a->o.evaluations,
               a->o.eval == EVAL_LOCAL ? "in process" : "through the world");
    else
        printf(PROGRAM ": %ld episodes, %s mode, %s starts, epsilon %g, evaluation %s, seed %ld\n", a->o.episodes,
               a->o.sync ? "sync" : "async", a->o.centre_starts ? "cell-centre" : "random", a->o.epsilon,
               a->o.eval == EVAL_WORLD ? (a->o.eval_url ? "through the evaluation world" : "through the world")
               : a->o.eval == EVAL_LOCAL ? "in process" : "off",
               a->o.seed);
    fflush(stdout);
}

/* After the episodes: up to --linger seconds to deliver what the trainer has not
 * acknowledged (a resumed agent may have nothing left to do but the spool's transitions).
 * Stopped by a signal, the same while the trainer answers, at most DRAIN_ON_SIGNAL_S, unless a
 * second signal comes: a robot of a fleet stopped at the end of a run hands its last
 * transitions over (they are in its spool either way). 0 or the error. */
#define DRAIN_ON_SIGNAL_S 5.0
static int deliver_rest(agent *a)
{
    int signalled = dfq_daemon_signals() > 0;
    if (!agent_unacknowledged(a) || (dfq_daemon_stop_requested() && !signalled))
        return 0;
    double wait = signalled && a->o.linger > DRAIN_ON_SIGNAL_S ? DRAIN_ON_SIGNAL_S : a->o.linger;
    int64_t now = dfq_daemon_monotonic_us(), until = now + (int64_t)(wait * 1e6);
    if (signalled && (!a->tr.heard || now - a->tr.heard_us > 2000000))
        return 0; /* no trainer to hand them to: the spool keeps them */
    fprintf(stderr, PROGRAM ": waiting up to %.0f s for the trainer to acknowledge %zu transitions%s\n", wait,
            agent_unacknowledged(a), signalled ? " (a second signal stops at once)" : "");
    int rc = 0;
    while (!rc && agent_unacknowledged(a) && (now = dfq_daemon_monotonic_us()) < until &&
           (signalled ? dfq_daemon_signals() < 2 : !dfq_daemon_stop_requested())) {
        agent_transitions_pump(a, now);
        rc = handle_messages(a, 10);
    }
    return rc;
}

/* The daemon's loop until the episodes are done or a signal stops it, then deliver_rest. 0
 * or the error. */
static int run(agent *a)
{
    int rc = 0;
    int64_t next_status = 0;
    int64_t startup = dfq_daemon_monotonic_us();
    while (!dfq_daemon_stop_requested() && a->ep.phase != PHASE_DONE) {
        int64_t now = dfq_daemon_monotonic_us();
        if (now >= next_status) {
            publish_status(a, 0);
            next_status = now + (int64_t)(a->o.status_interval * 1e6);
        }
        int64_t since = a->tr.heard ? now - a->tr.heard_us : now - startup;
        if (since > 5000000 && now - a->tr.silent_logged_us > 10000000) {
            a->tr.silent_logged_us = now;
            fprintf(stderr, PROGRAM ": no trainer state for %.0f s (is dfq-trainer running?)%s\n", (double)since / 1e6,
                    a->o.sync ? "; waiting for it" : "; acting on, transitions kept");
        }
        agent_transitions_pump(a, now);
        agent_fetch_pump(a, now);
        drive(a, now);
        if (a->ep.phase == PHASE_DONE)
            break;
        if ((rc = handle_messages(a, 5)))
            break;
    }
    return rc ? rc : deliver_rest(a);
}

static void teardown(agent *a)
{
    agent_transitions_free(a);
    agent_models_free(a);
    agent_task_free(a);
    free(a->ep.prev_pixels);
    a->ep.prev_pixels = NULL;
    free(a->ep.pair);
    a->ep.pair = NULL;
    if (a->pr.curve)
        fclose(a->pr.curve);
    a->pr.curve = NULL;
    if (a->train_w.lcm)
        lcm_destroy(a->train_w.lcm);
    if (a->eval_w_own.lcm)
        lcm_destroy(a->eval_w_own.lcm);
    if (a->trainer_w_own.lcm)
        lcm_destroy(a->trainer_w_own.lcm);
    a->train_w.lcm = a->eval_w_own.lcm = a->trainer_w_own.lcm = NULL;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-agent");
    static agent a;
    int rc = agent_parse(argc, argv, &a.o);
    if (rc)
        return rc < 0 ? 0 : rc;
    if ((rc = setup(&a)) != 0) {
        teardown(&a);
        agent_options_free();
        return rc < 0 ? 0 : rc;
    }
    a.pr.t_start = dfq_train_clock();
    a.ep.phase = PHASE_IDLE;
    a.task_wait_since_us = dfq_daemon_monotonic_us();
    print_start(&a);
    rc = run(&a);
    agent_report_end(&a, (int64_t)(a.tx.qn - a.tx.qhead));
    int left_over = agent_unacknowledged(&a) && !dfq_daemon_stop_requested(); /* SIGTERM: a clean exit */
    agent_transitions_free(&a); /* (says what the spool did) */
    agent_report_cpu(&a);
    teardown(&a);
    agent_options_free();
    if (rc) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    if (a.write_failed || a.task_failed)
        return 1;
    return left_over ? 3 : 0;
}
