/* dfq_agent.c: dfq-agent, the agent daemon: step B of DFQ (paper section III-C) and the
 * experiment's driver (section VI). It starts episodes in the world (episode_control_t to the
 * render or camera daemon), encodes each observation with the current encoder, acts
 * epsilon-greedily on the current Q-function (uniformly at random before the first model:
 * the initial strategy pi_0), and publishes every completed transition (o_t, a_t, r_t+1,
 * o_t+1, flags, seq) until the trainer acknowledges it as durably stored (trainer_state_t),
 * sending again what is not acknowledged. New models are fetched in chunks
 * (model_request_t -> model_chunk_t) and swapped in between episodes, only once whole and
 * only if both the announced CRC and the model file's own CRC hold. After every training
 * episode it evaluates the greedy policy from the 30 start states (20-step cap, fresh noise,
 * no exploration, nothing stored) and publishes an evaluation_t and a line of curve.csv.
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
 * synced before it is published; an agent started again on the same spool sends the ones the
 * trainer has not stored, with their numbers and bytes, before any new one. --resume goes on
 * with the episode count of the --curve file. A world that was restarted (its episode numbers
 * start again at 1) is asked for an episode by number after a start timeout.
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <unistd.h>

#include <lcm/lcm.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_channels.h"
#include "dfq_cli.h"
#include "dfq_crc32.h"
#include "dfq_daemon.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_eval.h"
#include "dfq_model.h"
#include "dfq_policy.h"
#include "dfq_proto.h"
#include "dfq_rundir.h"
#include "dfq_train.h"
#include "dfq_world.h"
#include "lcmtypes/dfq_action_t.h"
#include "lcmtypes/dfq_episode_control_t.h"
#include "lcmtypes/dfq_evaluation_t.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_observation_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_transition_t.h"

#define NAME "agent"
#define PROGRAM "dfq-agent"
#define MAX_STATE_BYTES 512
#define CHUNK_BYTES DFQ_MODEL_CHUNK_T_MAX_DATA
#define REQUEST_BYTES (4 * CHUNK_BYTES) /* per model_request_t: 4 datagrams in flight */
#define WINDOW 16                       /* unacknowledged transitions in flight (a burst of 16
                                           fits a default 208 KiB UDP receive buffer) */
#define N_STARTS DFQ_WORLD_EVAL_STARTS
#define LAT_BINS 2001 /* 0.1 ms each up to 200 ms, then one for everything longer */

enum { EVAL_WORLD = 0, EVAL_LOCAL = 1, EVAL_NONE = 2 };
enum { PHASE_IDLE, PHASE_STARTING, PHASE_ACTING, PHASE_WAIT_MODEL, PHASE_DONE };

typedef struct options {
    const char *url, *eval_url, *curve, *topology, *model, *spool;
    long episodes, seed, threads, evaluations;
    double epsilon, noise, step_timeout, status_interval, stop_at, linger;
    int centre_starts, sync, eval, quiet, resume;
} options;

typedef struct agent agent;

/* One LCM bus with a world (render or camera daemon) on it. */
typedef struct world {
    agent *a;
    lcm_t *lcm;
    int64_t last_episode; /* episode of the last observation accepted from it */
    const char *name;
} world;

/* What a model says about itself. */
typedef struct model_info {
    int64_t id, seq, observations;
    int generation, fqi_iterations;
} model_info;

typedef struct unacked {
    int64_t seq; /* 0: not numbered yet (no trainer heard) */
    uint8_t *raw;
    size_t size;
} unacked;

struct agent {
    options o;
    size_t pixels;
    world train_w, eval_w_own, *eval_w;
    dfq_daemon_counters ctr;
    dfq_rng act_rng, eval_rng;
    dfq_policy *policy, *pending;
    model_info cur, pend;

    /* the trainer as last heard */
    int heard;
    int64_t heard_us, silent_logged_us;
    dfq_trainer_state_t ts;

    /* model fetch */
    struct {
        int64_t id, bad_id;
        int32_t size;
        uint32_t crc;
        uint8_t *buf, *have;
        int32_t chunks, got, next_request; /* next chunk index to ask for */
        int64_t progress_us;
        int tries;
        model_info info;
    } f;
    int64_t models_installed, models_rejected;

    /* transitions */
    unacked *q;
    size_t qn, qcap, qhead;
    int64_t seq_base; /* seq of the first transition created (0: unknown yet) */
    int64_t created, acked, sent_upto, ack_progress_us, resends;
    /* the spool (--spool): what a previous run of the agent numbered, by seq; sent first */
    dfq_eventlog *spool;
    unacked *rec;
    size_t nrec;
    int64_t recovered, spooled;
    dfq_eval_result score; /* the last evaluation */

    /* episodes */
    int phase;
    int eval_episode;          /* 1 while an evaluation episode runs */
    int eval_index;            /* start of the evaluation episode */
    int eval_steps[N_STARTS], eval_reached[N_STARTS];
    world *w;                  /* the world of the running episode */
    int64_t episode;           /* its number in that world (0 before its first observation) */
    int64_t start_after;       /* the world's last episode when the start was requested */
    int32_t step;              /* step of the observation awaited */
    int64_t sent_us;
    int retries, start_retries, action;
    int have_prev;
    /* velocity features: the code of this episode's last image under the current policy */
    float last_code[DFQ_APPROX_MAX_DIM / 2];
    int have_code;
    dfq_proto_obs prev;
    uint8_t *prev_pixels;
    long train_done, evals_done;
    int eval_due;
    int64_t wait_seq;          /* sync: the model must cover this transition */
    int64_t wait_logged_us;
    int steps_in_episode;
    int64_t world_timeouts, abandoned;
    int write_failed; /* the spool or the curve could not be written: exit status 1 */
    /* step latency: action sent -> its observation accepted, in 0.1 ms bins (the last: more) */
    int64_t lat_n, lat_sum_us, lat_max_us;
    int64_t lat_bins[LAT_BINS];

    /* results */
    FILE *curve;
    double t_start, t_act, t_wait, t_eval, t_phase;
    double best, last_reward;
    long first_at_5_6, first_at_best;
    char detail[256];
};

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " [options]\n"
            "The DFQ agent daemon (paper sections III-C step B and VI). Drives episodes in the world\n"
            "(" DFQ_CHANNEL_EPISODE_CONTROL ", " DFQ_CHANNEL_ACTION " -> " DFQ_CHANNEL_OBSERVATION
            "), publishes " DFQ_CHANNEL_TRANSITION " until the trainer acknowledges them\n"
            "(" DFQ_CHANNEL_TRAINER_STATE "), fetches models (" DFQ_CHANNEL_MODEL_REQUEST " -> " DFQ_CHANNEL_MODEL_CHUNK
            ", or whole on " DFQ_CHANNEL_MODEL "),\n"
            "evaluates after every episode (" DFQ_CHANNEL_EVALUATION ") and publishes " DFQ_CHANNEL_STATUS ".\n\n"
            "  --lcm-url URL          LCM provider (default: $LCM_DEFAULT_URL or LCM's default)\n"
            "  --episodes N           training episodes, then exit (default 1000; 0: no end)\n"
            "  --mode sync|async      sync: after each episode wait for the model covering it\n"
            "                         (reproducible; default); async: keep acting while it trains\n"
            "  --starts random|centres  episode starts: uniform in the free cells (default) or the 30\n"
            "                         cell centres in turn (the noise-free proof of concept)\n"
            "  --epsilon E            exploration (default 0.2, as dfq-experiment)\n"
            "  --eval world|local|none  evaluation after every episode: through the world (default),\n"
            "                         in process as dfq-experiment does (reference renderer), or none\n"
            "  --eval-lcm-url URL     evaluate in a world on another bus (default: the training world)\n"
            "  --noise SIGMA          image noise of --eval local (default 0.1)\n"
            "  --evaluate N           evaluation mode: no training, only N evaluations of the current\n"
            "                         model (--model or the trainer's), then exit\n"
            "  --model FILE           start with this policy file (encoder and Q-function, e.g. a\n"
            "                         run's models/policy-genG.dfq) instead of the random policy\n"
            "  --seed S               exploration and evaluation random numbers (default 1)\n"
            "  --topology T           the random encoder before the first model (default lange2010)\n"
            "  --threads N            encoder threads (default 1)\n"
            "  --curve FILE           write the learning curve as CSV (one line per evaluation)\n"
            "  --stop-at R            stop once an evaluation reaches R (e.g. -5.1)\n"
            "  --step-timeout S       seconds without an answer from the world before it is asked\n"
            "                         again (default 1)\n"
            "  --linger S             at the end, wait up to S seconds for the trainer to acknowledge the\n"
            "                         last transitions (default 30); exit status 3 if some are not\n"
            "  --spool FILE           append every numbered transition to FILE (synced) before it is\n"
            "                         sent; started again on FILE, send first what the trainer lacks\n"
            "                         (a spool belongs to one run, as the trainer's log does)\n"
            "  --resume               go on with the run of --curve FILE: the episode count from its\n"
            "                         last line, lines appended (after a crash of the agent)\n"
            "  --status-interval S    seconds between status heartbeats (default 1)\n"
            "  --quiet                no progress lines\n"
            "  --help                 this text\n");
}

static int parse(int argc, char **argv, options *o)
{
    *o = (options){.topology = "lange2010", .episodes = 1000, .seed = 1, .threads = 1, .epsilon = 0.2,
                   .noise = 0.1, .step_timeout = 1.0, .status_interval = 1.0, .stop_at = NAN, .linger = 30,
                   .sync = 1};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            exit(0);
        } else if (!strcmp(a, "--quiet")) {
            o->quiet = 1;
            continue;
        } else if (!strcmp(a, "--resume")) {
            o->resume = 1;
            continue;
        }
        if (strncmp(a, "--", 2) != 0) {
            fprintf(stderr, PROGRAM ": unexpected argument '%s' (try --help)\n", a);
            return 2;
        }
        if (!v) {
            fprintf(stderr, PROGRAM ": unknown option or missing value: %s (try --help)\n", a);
            return 2;
        }
        i++;
        int bad = 0;
        if (!strcmp(a, "--spool"))
            o->spool = v;
        else if (!strcmp(a, "--lcm-url"))
            o->url = v;
        else if (!strcmp(a, "--eval-lcm-url"))
            o->eval_url = v;
        else if (!strcmp(a, "--curve"))
            o->curve = v;
        else if (!strcmp(a, "--topology"))
            o->topology = v;
        else if (!strcmp(a, "--model"))
            o->model = v;
        else if (!strcmp(a, "--episodes"))
            bad = dfq_cli_long(v, 0, 100000000, &o->episodes);
        else if (!strcmp(a, "--evaluate"))
            bad = dfq_cli_long(v, 1, 100000000, &o->evaluations);
        else if (!strcmp(a, "--seed"))
            bad = dfq_cli_long(v, 0, 2147483647L, &o->seed);
        else if (!strcmp(a, "--threads"))
            bad = dfq_cli_long(v, 0, 256, &o->threads);
        else if (!strcmp(a, "--epsilon"))
            bad = dfq_cli_double(v, 0, 1, &o->epsilon);
        else if (!strcmp(a, "--noise"))
            bad = dfq_cli_double(v, 0, 10, &o->noise);
        else if (!strcmp(a, "--step-timeout"))
            bad = dfq_cli_double(v, 0.01, 3600, &o->step_timeout);
        else if (!strcmp(a, "--linger"))
            bad = dfq_cli_double(v, 0, 86400, &o->linger);
        else if (!strcmp(a, "--status-interval"))
            bad = dfq_cli_double(v, 0.001, 3600, &o->status_interval);
        else if (!strcmp(a, "--stop-at"))
            bad = dfq_cli_double(v, -100, 0, &o->stop_at);
        else if (!strcmp(a, "--mode")) {
            if (!strcmp(v, "sync"))
                o->sync = 1;
            else if (!strcmp(v, "async"))
                o->sync = 0;
            else
                bad = 1;
        } else if (!strcmp(a, "--starts")) {
            if (!strcmp(v, "random"))
                o->centre_starts = 0;
            else if (!strcmp(v, "centres"))
                o->centre_starts = 1;
            else
                bad = 1;
        } else if (!strcmp(a, "--eval")) {
            if (!strcmp(v, "world"))
                o->eval = EVAL_WORLD;
            else if (!strcmp(v, "local"))
                o->eval = EVAL_LOCAL;
            else if (!strcmp(v, "none"))
                o->eval = EVAL_NONE;
            else
                bad = 1;
        } else {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
        if (bad)
            return dfq_cli_bad(PROGRAM, a, v);
    }
    if (o->resume && !o->curve) {
        fprintf(stderr, PROGRAM ": --resume needs --curve FILE (try --help)\n");
        return 2;
    }
    if (o->evaluations && o->eval == EVAL_NONE) {
        fprintf(stderr, PROGRAM ": --evaluate needs --eval world or local (try --help)\n");
        return 2;
    }
    return 0;
}

/* ---- models ---------------------------------------------------------------------------- */

/* "key=" of a model's META section, or -1. */
static long meta_value(const uint8_t *buf, size_t len, const char *key)
{
    dfq_model_section s[DFQ_MODEL_MAX_SECTIONS];
    int n = 0;
    if (dfq_model_unpack(buf, len, s, DFQ_MODEL_MAX_SECTIONS, &n))
        return -1;
    const dfq_model_section *m = dfq_model_find(s, n, DFQ_MODEL_META);
    if (!m)
        return -1;
    char text[512], pat[64];
    size_t k = m->size < sizeof text - 1 ? m->size : sizeof text - 1;
    memcpy(text, m->data, k);
    text[k] = 0;
    snprintf(pat, sizeof pat, "%s=", key);
    for (const char *p = text; (p = strstr(p, pat)) != NULL; p++)
        if (p == text || p[-1] == '\n')
            return strtol(p + strlen(pat), NULL, 10);
    return -1;
}

static void model_rejected(agent *a, const char *why)
{
    a->models_rejected++;
    a->ctr.dropped_malformed++;
    dfq_daemon_log_drop(NAME, a->ctr.dropped_malformed, "rejected a model: %s", why);
}

/* A verified model file becomes the pending policy (installed at the next episode start). */
static int accept_model(agent *a, const uint8_t *buf, size_t len, model_info info)
{
    dfq_policy *p = NULL;
    int gen = -1;
    int rc = dfq_policy_from_model(&p, buf, len, DFQ_WORLD_ACTIONS, (int)a->o.threads, &gen);
    if (rc) {
        char why[128];
        snprintf(why, sizeof why, "model %" PRId64 ": %s", info.id, dfq_strerror(rc));
        model_rejected(a, why);
        return rc;
    }
    if (dfq_policy_inputs(p) != a->pixels) {
        dfq_policy_destroy(p);
        model_rejected(a, "its encoder expects images of another size");
        return DFQ_ERR_TOPOLOGY;
    }
    info.generation = gen;
    info.seq = meta_value(buf, len, "transitions");
    info.observations = meta_value(buf, len, "observations");
    dfq_policy_destroy(a->pending);
    a->pending = p;
    a->pend = info;
    return DFQ_OK;
}

static void install_pending(agent *a)
{
    if (!a->pending)
        return;
    dfq_policy_destroy(a->policy);
    a->policy = a->pending;
    a->have_code = 0; /* another encoder: a change of code means nothing across it */
    a->cur = a->pend;
    a->pending = NULL;
    a->models_installed++;
}

/* --model: the policy to start with instead of pi_0. 0, or 1 with the reason printed. */
static int start_model(agent *a)
{
    uint8_t *buf = NULL;
    size_t len = 0;
    int rc = dfq_model_read_file(a->o.model, &buf, &len);
    if (!rc)
        rc = accept_model(a, buf, len, (model_info){0, -1, -1, -1, 0});
    dfq_free(buf);
    if (rc) {
        fprintf(stderr, PROGRAM ": cannot use the model %s: %s\n", a->o.model, dfq_strerror(rc));
        return 1;
    }
    /* an encoder without a Q-function is generation 0's random policy (the trainer's
     * latest.dfq before its first training); a whole autoencoder is the wrong file */
    if (!dfq_policy_qfunction(a->pending) && dfq_policy_code_size(a->pending) == a->pixels) {
        fprintf(stderr, PROGRAM ": cannot use the model %s: it is an autoencoder without a "
                        "Q-function; --model needs a policy: encoder and Q-function, as "
                        "models/policy-genG.dfq of a run\n", a->o.model);
        return 1;
    }
    install_pending(a);
    return 0;
}

static int64_t newest_model_id(const agent *a)
{
    return a->pending && a->pend.id > a->cur.id ? a->pend.id : a->cur.id;
}

static void fetch_reset(agent *a)
{
    free(a->f.buf);
    free(a->f.have);
    a->f.buf = a->f.have = NULL;
    a->f.id = 0;
}

static void request_range(agent *a)
{
    if (a->f.next_request >= a->f.chunks) { /* ask again for the first chunk still missing */
        int32_t k = 0;
        while (k < a->f.chunks && a->f.have[k])
            k++;
        a->f.next_request = k;
    }
    dfq_model_request_t r = {dfq_daemon_utime_now(), a->f.id, a->f.next_request * CHUNK_BYTES, REQUEST_BYTES};
    if (dfq_model_request_t_publish(a->train_w.lcm, DFQ_CHANNEL_MODEL_REQUEST, &r) == 0)
        a->ctr.published++;
    a->f.next_request += REQUEST_BYTES / CHUNK_BYTES;
    a->f.progress_us = dfq_daemon_monotonic_us();
}

/* Starts or keeps fetching the model the trainer announced. */
static void fetch_pump(agent *a, int64_t now)
{
    if (!a->heard || a->ts.model_id <= newest_model_id(a) || a->ts.model_id == a->f.bad_id)
        return;
    if (a->f.id != a->ts.model_id) {
        fetch_reset(a);
        if (a->ts.model_size < 1 || a->ts.model_size > DFQ_MODEL_CHUNK_T_MAX_MODEL) {
            a->f.bad_id = a->ts.model_id;
            model_rejected(a, "announced with an impossible size");
            return;
        }
        a->f.size = a->ts.model_size;
        a->f.crc = (uint32_t)a->ts.model_checksum;
        a->f.chunks = (a->f.size + CHUNK_BYTES - 1) / CHUNK_BYTES;
        a->f.buf = malloc((size_t)a->f.size);
        a->f.have = calloc((size_t)a->f.chunks, 1);
        if (!a->f.buf || !a->f.have) {
            fetch_reset(a);
            return;
        }
        a->f.id = a->ts.model_id;
        a->f.got = 0;
        a->f.next_request = 0;
        a->f.tries = 0;
        a->f.info = (model_info){a->ts.model_id, a->ts.model_seq, a->ts.num_observations, a->ts.generation,
                                 a->ts.fqi_iterations};
        request_range(a);
        return;
    }
    if (now - a->f.progress_us > 100000) /* 0.1 s without a chunk: lost; ask again */
        request_range(a);
}

static void on_chunk(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((world *)user)->a;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, CHUNK_BYTES + 256, __dfq_model_chunk_t_get_hash()))
        return;
    dfq_proto_chunk c;
    if (dfq_proto_parse_chunk(rbuf->data, rbuf->data_size, &c)) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "cannot decode");
        return;
    }
    if (!a->f.buf || c.model_id != a->f.id)
        return; /* another model (an older answer, or someone else's fetch) */
    if (c.model_size != a->f.size || (uint32_t)c.model_checksum != a->f.crc || c.offset % CHUNK_BYTES ||
        c.size != (c.model_size - c.offset < CHUNK_BYTES ? c.model_size - c.offset : CHUNK_BYTES)) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "a chunk that does not fit the model being fetched");
        return;
    }
    int32_t k = c.offset / CHUNK_BYTES;
    if (a->f.have[k])
        return;
    memcpy(a->f.buf + c.offset, c.data, (size_t)c.size);
    a->f.have[k] = 1;
    a->f.got++;
    a->f.progress_us = dfq_daemon_monotonic_us();
    if (a->f.got < a->f.chunks) {
        /* the requested range is complete: ask for the next one */
        int32_t upto = a->f.next_request < a->f.chunks ? a->f.next_request : a->f.chunks;
        int complete = 1;
        for (int32_t i = upto - REQUEST_BYTES / CHUNK_BYTES; i < upto; i++)
            if (i >= 0 && !a->f.have[i])
                complete = 0;
        if (complete)
            request_range(a);
        return;
    }
    int64_t id = a->f.id;
    if (a->f.size < 4 || dfq_crc32(0, a->f.buf, (size_t)a->f.size - 4) != a->f.crc) {
        char why[96];
        snprintf(why, sizeof why, "model %" PRId64 " does not match its announced checksum", id);
        model_rejected(a, why);
        if (++a->f.tries >= 2)
            a->f.bad_id = id;
        memset(a->f.have, 0, (size_t)a->f.chunks);
        a->f.got = 0;
        a->f.next_request = 0;
        return;
    }
    if (accept_model(a, a->f.buf, (size_t)a->f.size, a->f.info))
        a->f.bad_id = id;
    fetch_reset(a);
}

static void on_model(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((world *)user)->a;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, (size_t)DFQ_MODEL_T_MAX_SIZE + 256, __dfq_model_t_get_hash()))
        return;
    dfq_proto_model m;
    if (dfq_proto_parse_model(rbuf->data, rbuf->data_size, &m)) {
        model_rejected(a, "undecodable model_t");
        return;
    }
    if (dfq_crc32(0, m.data, (size_t)m.size) != (uint32_t)m.checksum || (m.checksum >> 32) != 0) {
        model_rejected(a, "model_t fails its checksum");
        return;
    }
    if (m.generation <= newest_model_id(a) || m.generation == a->f.bad_id)
        return;
    model_info info = {m.generation, -1, m.num_observations, -1, 0};
    if (a->heard && a->ts.model_id == m.generation)
        info.fqi_iterations = a->ts.fqi_iterations;
    if (accept_model(a, m.data, (size_t)m.size, info) == 0 && a->f.id == m.generation)
        fetch_reset(a);
}

/* ---- transitions ------------------------------------------------------------------------ */

static void patch_seq(uint8_t *raw, int64_t seq)
{
    for (int i = 0; i < 8; i++)
        raw[DFQ_PROTO_TRANSITION_SEQ_OFFSET + i] = (uint8_t)((uint64_t)seq >> (56 - 8 * i));
}

/* Appends a numbered transition to the spool (before it is ever published). */
static int spool_append(agent *a, const unacked *u)
{
    if (!a->spool)
        return DFQ_OK;
    errno = 0; /* spool_failed reports the system's reason */
    int rc = dfq_eventlog_append(a->spool, DFQ_CHANNEL_TRANSITION, dfq_daemon_utime_now(), u->raw, u->size);
    if (!rc)
        a->spooled++;
    return rc;
}

static int spool_sync(agent *a)
{
    errno = 0;
    return a->spool ? dfq_eventlog_sync(a->spool) : DFQ_OK;
}

/* A file the agent must write could not be: says which and why (errno), stops, exits 1. */
static void write_failed(agent *a, const char *path, int rc)
{
    fprintf(stderr, PROGRAM ": cannot write %s: %s; stopping\n", path,
            rc == DFQ_ERR_IO && errno ? strerror(errno) : dfq_strerror(rc));
    a->write_failed = 1;
    dfq_daemon_request_stop();
}

static void spool_failed(agent *a, int rc)
{
    write_failed(a, a->o.spool, rc);
}

static int number_queue(agent *a)
{
    int rc = DFQ_OK;
    for (size_t i = a->qhead; i < a->qn && !rc; i++)
        if (!a->q[i].seq) {
            a->q[i].seq = a->seq_base + (a->created - (int64_t)(a->qn - i));
            patch_seq(a->q[i].raw, a->q[i].seq);
            rc = spool_append(a, &a->q[i]);
        }
    return rc ? rc : spool_sync(a);
}

/* A spooled transition of an earlier run (spool scan callback): kept by seq, last copy wins. */
static int spool_event(void *user, const dfq_eventlog_event *ev)
{
    agent *a = user;
    const uint8_t *data = ev->data;
    size_t size = ev->size;
    dfq_proto_transition v;
    if (strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) || dfq_proto_parse_transition(data, size, &v) ||
        dfq_proto_transition_check(&v, a->pixels))
        return 0;
    if (a->nrec && v.seq <= a->rec[a->nrec - 1].seq) { /* only ascending runs are kept */
        while (a->nrec && a->rec[a->nrec - 1].seq >= v.seq)
            free(a->rec[--a->nrec].raw);
    }
    unacked *r = realloc(a->rec, (a->nrec + 1) * sizeof *r);
    if (!r)
        return DFQ_ERR_NOMEM;
    a->rec = r;
    uint8_t *raw = malloc(size);
    if (!raw)
        return DFQ_ERR_NOMEM;
    memcpy(raw, data, size);
    a->rec[a->nrec++] = (unacked){v.seq, raw, size};
    return 0;
}

/* The trainer stores 1..stored: the spooled transitions after it (stored + 1 onwards, without
 * a gap) go to the head of the queue, to be sent before anything new. Returns their count. */
static size_t recover_spool(agent *a, int64_t stored)
{
    size_t first = 0, n = 0;
    while (first < a->nrec && a->rec[first].seq <= stored)
        first++;
    while (first + n < a->nrec && a->rec[first + n].seq == stored + 1 + (int64_t)n)
        n++;
    if (first + n < a->nrec || (n == 0 && first < a->nrec))
        fprintf(stderr, PROGRAM ": the spool holds transitions %" PRId64 "..%" PRId64 " but the trainer stores 1..%" PRId64
                        "; %zu cannot follow and are not sent\n",
                a->rec[0].seq, a->rec[a->nrec - 1].seq, stored, a->nrec - first - n);
    size_t live = a->qn - a->qhead;
    unacked *q = n ? malloc((n + live + 1024) * sizeof *q) : NULL;
    if (n && !q) {
        fprintf(stderr, PROGRAM ": out of memory; the spooled transitions are not sent\n");
        n = 0;
    }
    if (n) {
        memcpy(q, a->rec + first, n * sizeof *q);
        if (live)
            memcpy(q + n, a->q + a->qhead, live * sizeof *q);
        free(a->q);
        a->q = q;
        a->qhead = 0;
        a->qn = n + live;
        a->qcap = n + live + 1024;
    }
    for (size_t i = 0; i < a->nrec; i++)
        if (i < first || i >= first + n)
            free(a->rec[i].raw);
    free(a->rec);
    a->rec = NULL;
    a->nrec = 0;
    a->recovered = (int64_t)n;
    return n;
}

static void publish_transition(agent *a, const unacked *u)
{
    if (lcm_publish(a->train_w.lcm, DFQ_CHANNEL_TRANSITION, u->raw, (unsigned)u->size) == 0)
        a->ctr.published++;
}

/* Sends what fits the window; after 0.5 s without progress, goes back and sends again. */
static void transitions_pump(agent *a, int64_t now)
{
    if (!a->seq_base || a->qhead == a->qn)
        return;
    if (a->sent_upto > a->acked && now - a->ack_progress_us > 500000) {
        a->sent_upto = a->acked;
        a->ack_progress_us = now;
        a->resends++;
    }
    for (size_t i = a->qhead; i < a->qn; i++) {
        const unacked *u = &a->q[i];
        if (u->seq > a->acked + WINDOW)
            break;
        if (u->seq > a->sent_upto) {
            if (a->sent_upto == a->acked)
                a->ack_progress_us = now; /* nothing was in flight: the timer starts now */
            publish_transition(a, u);
            a->sent_upto = u->seq;
        }
    }
}

static void on_trainer_state(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((world *)user)->a;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, MAX_STATE_BYTES, __dfq_trainer_state_t_get_hash()))
        return;
    dfq_trainer_state_t s;
    if (dfq_proto_parse_trainer_state(rbuf->data, rbuf->data_size, &s) || s.stored_seq < 0 || s.model_id < 0) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "cannot decode, or a negative sequence number");
        return;
    }
    int64_t now = dfq_daemon_monotonic_us();
    if (!a->heard) {
        size_t r = recover_spool(a, s.stored_seq);
        /* the first transition created gets stored_seq + 1, after what the spool brought back */
        a->seq_base = s.stored_seq + 1 + (int64_t)r;
        a->acked = a->sent_upto = s.stored_seq;
        a->ack_progress_us = now;
        int rc = number_queue(a);
        if (rc)
            spool_failed(a, rc);
        fprintf(stderr, PROGRAM ": trainer heard: %" PRId64 " transitions stored, model %" PRId64 "; numbering from %" PRId64
                        "%s\n",
                s.stored_seq, s.model_id, a->seq_base, r ? " (after the spooled ones, sent first)" : "");
        if (r)
            fprintf(stderr, PROGRAM ": %zu transitions of the spool (%" PRId64 "..%" PRId64 ") are sent again\n", r,
                    s.stored_seq + 1, s.stored_seq + (int64_t)r);
    } else if (a->silent_logged_us) {
        fprintf(stderr, PROGRAM ": trainer heard again\n");
    }
    a->heard = 1;
    a->heard_us = now;
    a->silent_logged_us = 0;
    a->ts = s;
    int64_t last = a->seq_base + a->created - 1;
    int64_t ack = s.stored_seq < last ? s.stored_seq : last;
    if (s.stored_seq < a->acked) {
        a->ctr.dropped_out_of_sequence++;
        dfq_daemon_log_drop(NAME, a->ctr.dropped_out_of_sequence,
                            "the trainer stores %" PRId64 " transitions but acknowledged %" PRId64
                            " before (another log?)",
                            s.stored_seq, a->acked);
    }
    if (ack > a->acked) {
        a->acked = ack;
        a->ack_progress_us = now;
        while (a->qhead < a->qn && a->q[a->qhead].seq && a->q[a->qhead].seq <= ack) {
            free(a->q[a->qhead].raw);
            a->qhead++;
        }
        if (a->qhead == a->qn)
            a->qhead = a->qn = 0;
        if (a->sent_upto < a->acked)
            a->sent_upto = a->acked;
    }
}

/* Stores the transition prev --action--> o (pixels of o copied in the encoding). */
static int make_transition(agent *a, const dfq_proto_obs *o)
{
    dfq_transition_t t;
    memset(&t, 0, sizeof t);
    dfq_observation_t *m[2] = {&t.observation, &t.next_observation};
    const dfq_proto_obs *src[2] = {&a->prev, o};
    for (int i = 0; i < 2; i++) {
        const dfq_proto_obs *s = src[i];
        *m[i] = (dfq_observation_t){s->utime, s->episode, s->step, s->last_action, s->reward, (int8_t)s->terminal,
                                    (int8_t)s->timeout, s->width, s->height, s->num_pixels,
                                    (uint8_t *)(i == 0 ? a->prev_pixels : s->pixels), s->noise_sigma,
                                    s->pixels_per_metre, (int8_t)s->has_true_state, s->true_x, s->true_y};
    }
    t.utime = dfq_daemon_utime_now();
    t.action = (int8_t)a->action;
    t.reward = o->reward;
    t.terminal = (int8_t)o->terminal;
    t.timeout = (int8_t)o->timeout;
    a->created++;
    t.seq = a->seq_base ? a->seq_base + a->created - 1 : 0;
    int size = dfq_transition_t_encoded_size(&t);
    uint8_t *raw = malloc((size_t)size);
    if (!raw || dfq_transition_t_encode(raw, 0, size, &t) != size) {
        free(raw);
        a->created--;
        return DFQ_ERR_NOMEM;
    }
    if (a->qn == a->qcap) {
        if (a->qhead > 0) {
            memmove(a->q, a->q + a->qhead, (a->qn - a->qhead) * sizeof *a->q);
            a->qn -= a->qhead;
            a->qhead = 0;
        }
        if (a->qn == a->qcap) {
            size_t cap = a->qcap ? 2 * a->qcap : 1024;
            unacked *q = realloc(a->q, cap * sizeof *q);
            if (!q) {
                free(raw);
                a->created--;
                return DFQ_ERR_NOMEM;
            }
            a->q = q;
            a->qcap = cap;
        }
    }
    a->q[a->qn++] = (unacked){t.seq, raw, (size_t)size};
    if (t.seq) { /* numbered: in the spool before it is published */
        int rc = spool_append(a, &a->q[a->qn - 1]);
        if (!rc)
            rc = spool_sync(a);
        if (rc) {
            spool_failed(a, rc);
            return DFQ_OK;
        }
    }
    transitions_pump(a, dfq_daemon_monotonic_us());
    return DFQ_OK;
}

/* ---- episodes --------------------------------------------------------------------------- */

static void send_control(agent *a)
{
    dfq_episode_control_t c;
    memset(&c, 0, sizeof c);
    c.utime = dfq_daemon_utime_now();
    /* the world's next number; after a start timeout every other request names the number
     * after the last one seen (a restarted world counts from 1 again) */
    c.episode = a->start_retries % 2 == 0 ? 0 : a->w->last_episode + (a->start_retries + 1) / 2;
    dfq_state s;
    if (a->eval_episode) {
        dfq_state starts[N_STARTS];
        dfq_world_eval_starts(starts);
        s = starts[a->eval_index];
        c.mode = DFQ_EPISODE_CONTROL_T_START_AT;
    } else if (a->o.centre_starts) {
        dfq_state starts[N_STARTS];
        dfq_world_eval_starts(starts);
        s = starts[a->train_done % N_STARTS];
        c.mode = DFQ_EPISODE_CONTROL_T_START_AT;
    } else {
        s = (dfq_state){0, 0};
        c.mode = DFQ_EPISODE_CONTROL_T_START_RANDOM;
    }
    c.x = s.x;
    c.y = s.y;
    a->start_after = a->w->last_episode;
    if (dfq_episode_control_t_publish(a->w->lcm, DFQ_CHANNEL_EPISODE_CONTROL, &c) == 0)
        a->ctr.published++;
    a->sent_us = dfq_daemon_monotonic_us();
}

static void begin_episode(agent *a, int eval)
{
    if (!eval)
        install_pending(a); /* models change only between episodes and evaluations */
    a->eval_episode = eval;
    a->w = eval ? a->eval_w : &a->train_w;
    a->episode = 0;
    a->step = 0;
    a->retries = 0;
    a->start_retries = 0;
    a->have_prev = 0;
    a->steps_in_episode = 0;
    a->phase = PHASE_STARTING;
    send_control(a);
}

static void send_action(agent *a)
{
    dfq_action_t m = {dfq_daemon_utime_now(), a->episode, a->step - 1, (int8_t)a->action};
    if (dfq_action_t_publish(a->w->lcm, DFQ_CHANNEL_ACTION, &m) == 0)
        a->ctr.published++;
    a->sent_us = dfq_daemon_monotonic_us();
}

/* Publishes, writes and prints a scored evaluation (a->score). */
static void record_evaluation(agent *a)
{
    const dfq_eval_result *score = &a->score;
    const int *steps = score->steps;
    double mean = score->mean_reward;
    int successes = score->successes, optimal = score->optimal;
    double now = dfq_train_clock();
    a->evals_done++;
    a->last_reward = mean;
    if (mean > a->best) {
        a->best = mean;
        a->first_at_best = a->train_done;
    }
    if (a->first_at_5_6 < 0 && mean >= -5.6)
        a->first_at_5_6 = a->train_done;
    int32_t st[N_STARTS];
    for (int i = 0; i < N_STARTS; i++)
        st[i] = steps[i];
    dfq_evaluation_t e = {dfq_daemon_utime_now(), a->train_done, mean, successes, optimal, N_STARTS, st, a->cur.id,
                          a->cur.generation, a->cur.observations, a->cur.seq, a->cur.fqi_iterations};
    if (dfq_evaluation_t_publish(a->train_w.lcm, DFQ_CHANNEL_EVALUATION, &e) == 0)
        a->ctr.published++;
    if (a->curve) {
        errno = 0;
        fprintf(a->curve, "%ld,%.4f,%d,%d,%d,%" PRId64 ",%" PRId64 ",%d,%.3f\n", a->train_done, mean, successes, optimal,
                a->cur.generation, a->cur.observations, a->cur.seq, a->cur.fqi_iterations, now - a->t_start);
        if (fflush(a->curve) != 0 || ferror(a->curve))
            write_failed(a, a->o.curve, DFQ_ERR_IO);
    }
    if (!a->o.quiet) {
        double elapsed = now - a->t_start;
        printf("episode %4ld: %2d steps | eval %6.2f (%2d/30 reach, %2d optimal) | model %" PRId64 " gen %d, %" PRId64
               " obs, FQI %d it | %.0f s",
               a->train_done, a->steps_in_episode, mean, successes, optimal, a->cur.id, a->cur.generation,
               a->cur.observations, a->cur.fqi_iterations, elapsed);
        if (a->o.episodes > 0 && a->train_done > 0)
            printf(", eta %.0f s", elapsed / (double)a->train_done * (double)(a->o.episodes - a->train_done));
        printf("\n");
        fflush(stdout);
    }
    if (!isnan(a->o.stop_at) && mean >= a->o.stop_at)
        a->phase = PHASE_DONE;
}

/* The evaluation after an episode: through the world (episode by episode) or in process. */
static void begin_evaluation(agent *a)
{
    a->eval_due = 0;
    a->t_phase = dfq_train_clock();
    install_pending(a);
    if (a->o.eval == EVAL_LOCAL) {
        dfq_eval_result *r = &a->score;
        dfq_sensor sensor = dfq_task_maze_sensor(a->o.noise);
        int rc = dfq_eval_run(dfq_task_maze(), &sensor, a->policy, &a->eval_rng, r);
        if (rc) {
            fprintf(stderr, PROGRAM ": evaluation failed: %s\n", dfq_strerror(rc));
            dfq_daemon_request_stop();
            return;
        }
        a->t_eval += dfq_train_clock() - a->t_phase;
        record_evaluation(a);
        if (a->phase != PHASE_DONE)
            a->phase = PHASE_IDLE;
        return;
    }
    a->eval_index = 0;
    begin_episode(a, 1);
}

static void end_episode(agent *a, const dfq_proto_obs *o)
{
    double now = dfq_train_clock();
    if (a->eval_episode) {
        a->eval_steps[a->eval_index] = o->step;
        a->eval_reached[a->eval_index] = o->terminal;
        if (++a->eval_index < N_STARTS) {
            begin_episode(a, 1);
            return;
        }
        a->t_eval += now - a->t_phase;
        a->phase = PHASE_IDLE;
        dfq_eval_score(dfq_task_maze(), N_STARTS, a->eval_steps, a->eval_reached, NULL, &a->score);
        record_evaluation(a);
        return;
    }
    a->t_act += now - a->t_phase;
    a->train_done++;
    a->eval_due = a->o.eval != EVAL_NONE;
    a->wait_seq = a->created; /* numbered later if the trainer was not heard yet */
    a->phase = a->o.sync ? PHASE_WAIT_MODEL : PHASE_IDLE;
    a->t_phase = now;
    a->wait_logged_us = dfq_daemon_monotonic_us();
    if (a->o.eval == EVAL_NONE && !a->o.quiet) {
        printf("episode %4ld: %2d steps | model %" PRId64 " gen %d | %.0f s\n", a->train_done, a->steps_in_episode,
               a->cur.id, a->cur.generation, now - a->t_start);
        fflush(stdout);
    }
}

static void on_observation(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    world *w = user;
    agent *a = w->a;
    if (!dfq_daemon_accept(&a->ctr, NAME, rbuf, channel, (size_t)DFQ_OBSERVATION_T_MAX_PIXELS + 256,
                           __dfq_observation_t_get_hash()))
        return;
    dfq_proto_obs o;
    if (dfq_proto_parse_observation(rbuf->data, rbuf->data_size, &o)) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "cannot decode");
        return;
    }
    if (o.num_pixels < 0 || (size_t)o.num_pixels != a->pixels || (int64_t)o.width * o.height != o.num_pixels) {
        a->ctr.dropped_malformed++;
        dfq_daemon_log_drop(NAME, a->ctr.dropped_malformed,
                            "dropped an observation of the wrong size (%d x %d, %d pixels; the encoder takes %zu)",
                            o.width, o.height, o.num_pixels, a->pixels);
        return;
    }
    if (o.last_action < -1 || o.last_action > 3 || !isfinite(o.reward) || o.step < 0) {
        dfq_daemon_drop_malformed(&a->ctr, NAME, channel, "impossible fields");
        return;
    }
    int expected = w == a->w && ((a->phase == PHASE_STARTING && o.step == 0 && o.episode > a->start_after) ||
                                 (a->phase == PHASE_ACTING && o.episode == a->episode && o.step == a->step));
    if (!expected) {
        a->ctr.dropped_out_of_sequence++;
        dfq_daemon_log_drop(NAME, a->ctr.dropped_out_of_sequence,
                            "dropped an observation out of sequence (episode %" PRId64 " step %d)", o.episode, o.step);
        return;
    }
    w->last_episode = o.episode; /* only accepted ones: a stray number cannot block the next start */
    if (a->phase == PHASE_ACTING) {
        int64_t us = dfq_daemon_monotonic_us() - a->sent_us;
        int64_t bin = us / 100 < LAT_BINS - 1 ? us / 100 : LAT_BINS - 1;
        a->lat_bins[bin]++;
        a->lat_n++;
        a->lat_sum_us += us;
        if (us > a->lat_max_us)
            a->lat_max_us = us;
    }
    if (a->phase == PHASE_STARTING) {
        a->episode = o.episode;
        a->phase = PHASE_ACTING;
        if (!a->eval_episode)
            a->t_phase = dfq_train_clock();
    } else if (!a->eval_episode && a->have_prev && make_transition(a, &o)) {
        fprintf(stderr, PROGRAM ": out of memory; stopping\n");
        dfq_daemon_request_stop();
        return;
    }
    a->retries = 0;
    a->steps_in_episode = o.step;
    if (o.terminal || o.timeout) {
        end_episode(a, &o);
        return;
    }
    /* remember o as the next transition's first observation */
    a->prev = o;
    memcpy(a->prev_pixels, o.pixels, a->pixels);
    a->prev.pixels = a->prev_pixels;
    a->have_prev = 1;
    int action = 0;
    int velocity = dfq_policy_velocity(a->policy);
    float code[DFQ_APPROX_MAX_DIM / 2];
    const float *prev = velocity && o.step > 0 && a->have_code ? a->last_code : NULL;
    int rc = dfq_policy_act_after(a->policy, o.pixels, prev, 1, a->eval_episode ? 0.0 : a->o.epsilon,
                                  a->eval_episode ? &a->eval_rng : &a->act_rng, &action, velocity ? code : NULL, NULL);
    if (velocity && !rc) {
        memcpy(a->last_code, code, dfq_policy_code_size(a->policy) * sizeof *code);
        a->have_code = 1;
    }
    if (rc) {
        fprintf(stderr, PROGRAM ": acting failed: %s; stopping\n", dfq_strerror(rc));
        dfq_daemon_request_stop();
        return;
    }
    a->action = action;
    a->step = o.step + 1;
    send_action(a);
}

/* The q-quantile of the step latency in ms (the upper edge of its 0.1 ms bin). */
static double latency_quantile(const agent *a, double q)
{
    int64_t want = (int64_t)ceil(q * (double)a->lat_n), seen = 0;
    for (int i = 0; i < LAT_BINS; i++)
        if ((seen += a->lat_bins[i]) >= want && want > 0)
            return i == LAT_BINS - 1 ? (double)a->lat_max_us / 1000.0 : (i + 1) * 0.1;
    return 0.0;
}

/* The world did not answer in time: ask again once, then give the episode up. */
static void world_timeout(agent *a)
{
    a->world_timeouts++;
    dfq_daemon_log_drop(NAME, a->world_timeouts, "no answer from the world on %s within %.1f s (is %s running?)",
                        a->w->name, a->o.step_timeout, "dfq-render");
    if (a->phase == PHASE_STARTING) {
        a->start_retries++;
        send_control(a);
        return;
    }
    if (a->retries++ == 0) {
        send_action(a);
        return;
    }
    a->abandoned++;
    fprintf(stderr, PROGRAM ": giving up episode %" PRId64 " at step %d; starting another\n", a->episode, a->step);
    begin_episode(a, a->eval_episode); /* an evaluation start is tried again from the same state */
}

static void on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user);

static void publish_status(agent *a, int64_t request_id)
{
    static const char *phases[] = {"idle", "starting an episode", "acting", "waiting for the trainer", "done"};
    snprintf(a->detail, sizeof a->detail,
             "%s%s; %ld episodes, model %" PRId64 " gen %d; %zu unacknowledged, %" PRId64 " published, %" PRId64
             " re-sends; trainer %s; %" PRId64 " world timeouts",
             a->eval_episode && a->phase != PHASE_IDLE ? "evaluating, " : "", phases[a->phase], a->train_done,
             a->cur.id, a->cur.generation, a->qn - a->qhead, a->seq_base ? a->seq_base + a->created - 1 : 0,
             a->resends, a->heard ? (a->silent_logged_us ? "silent" : "heard") : "not heard yet", a->world_timeouts);
    dfq_status_t st;
    dfq_daemon_fill_status(&a->ctr, NAME, a->detail, a->episode, a->step, &st);
    st.request_id = request_id;
    if (dfq_status_t_publish(a->train_w.lcm, DFQ_CHANNEL_STATUS, &st) == 0)
        a->ctr.published++;
}

static void on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    agent *a = ((world *)user)->a;
    int64_t id;
    if (dfq_daemon_status_request_for(&a->ctr, NAME, rbuf, channel, &id))
        publish_status(a, id);
}

/* One step of the episode schedule. */
static void drive(agent *a, int64_t now)
{
    switch (a->phase) {
    case PHASE_IDLE:
        if (a->o.evaluations) { /* evaluation mode: --model's or the trainer's latest model */
            if (a->evals_done >= a->o.evaluations) {
                a->phase = PHASE_DONE;
                return;
            }
            if (!a->o.model && !a->pending && a->cur.id == 0)
                return; /* no model from the trainer yet */
            begin_evaluation(a);
            return;
        }
        if (a->eval_due) {
            begin_evaluation(a);
            return;
        }
        if (a->o.episodes > 0 && a->train_done >= a->o.episodes) {
            a->phase = PHASE_DONE;
            return;
        }
        a->t_phase = dfq_train_clock();
        begin_episode(a, 0);
        return;
    case PHASE_STARTING:
    case PHASE_ACTING:
        if (now - a->sent_us > (int64_t)(a->o.step_timeout * 1e6))
            world_timeout(a);
        return;
    case PHASE_WAIT_MODEL: {
        if (!a->seq_base)
            break;
        int64_t need = a->seq_base + a->wait_seq - 1;
        if ((a->pending && a->pend.seq >= need) || a->cur.seq >= need) {
            install_pending(a);
            a->t_wait += dfq_train_clock() - a->t_phase;
            a->phase = PHASE_IDLE;
            return;
        }
        break;
    }
    default:
        return;
    }
    if (a->phase == PHASE_WAIT_MODEL && now - a->wait_logged_us > 10000000) {
        a->wait_logged_us = now;
        fprintf(stderr, PROGRAM ": waiting for the model covering transition %" PRId64 " (trainer %s)\n",
                a->seq_base ? a->seq_base + a->wait_seq - 1 : a->wait_seq, a->heard ? "heard" : "not heard yet");
    }
}

static int open_world(agent *a, world *w, const char *url, const char *name, int trainer_side)
{
    w->a = a;
    w->name = name;
    w->lcm = lcm_create(url);
    if (!w->lcm)
        return DFQ_ERR_LCM;
    lcm_subscription_t *s = lcm_subscribe(w->lcm, DFQ_CHANNEL_OBSERVATION, on_observation, w);
    if (!s)
        return DFQ_ERR_LCM;
    lcm_subscription_set_queue_capacity(s, DFQ_DAEMON_QUEUE_CAPACITY);
    if (trainer_side) {
        lcm_subscription_t *s1 = lcm_subscribe(w->lcm, DFQ_CHANNEL_TRAINER_STATE, on_trainer_state, w);
        lcm_subscription_t *s2 = lcm_subscribe(w->lcm, DFQ_CHANNEL_MODEL_CHUNK, on_chunk, w);
        lcm_subscription_t *s3 = lcm_subscribe(w->lcm, DFQ_CHANNEL_MODEL, on_model, w);
        lcm_subscription_t *s4 = lcm_subscribe(w->lcm, DFQ_CHANNEL_STATUS_REQUEST, on_status_request, w);
        if (!s1 || !s2 || !s3 || !s4)
            return DFQ_ERR_LCM;
        lcm_subscription_set_queue_capacity(s1, DFQ_DAEMON_QUEUE_CAPACITY);
        lcm_subscription_set_queue_capacity(s2, DFQ_DAEMON_QUEUE_CAPACITY);
        lcm_subscription_set_queue_capacity(s3, DFQ_DAEMON_QUEUE_CAPACITY);
        lcm_subscription_set_queue_capacity(s4, DFQ_DAEMON_QUEUE_CAPACITY);
    }
    return DFQ_OK;
}

/* Handles what arrived on both buses, waiting at most timeout_ms. */
static int handle_messages(agent *a, int timeout_ms)
{
    world *ws[2] = {&a->train_w, a->eval_w != &a->train_w ? a->eval_w : NULL};
    struct pollfd p[2];
    int n = 0;
    for (int i = 0; i < 2; i++)
        if (ws[i])
            p[n++] = (struct pollfd){lcm_get_fileno(ws[i]->lcm), POLLIN, 0};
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

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-agent");
    static agent a;
    int rc = parse(argc, argv, &a.o);
    if (rc)
        return rc;
    a.best = -1e9;
    a.first_at_5_6 = a.first_at_best = -1;
    a.cur.id = 0;
    a.cur.seq = 0;
    dfq_rng base;
    dfq_rng_seed(&base, (uint64_t)a.o.seed);
    (void)dfq_rng_split(&base, 1); /* the world's starts */
    (void)dfq_rng_split(&base, 2); /* the world's noise */
    a.act_rng = dfq_rng_split(&base, 3);
    a.eval_rng = dfq_rng_split(&base, 4);

    /* pi_0: a random encoder (step A) and no Q-function */
    dfq_net *ae = NULL, *enc = NULL;
    rc = dfq_autoencoder_create(&ae, a.o.topology, (uint64_t)a.o.seed);
    if (!rc)
        rc = dfq_autoencoder_encoder(&enc, ae);
    if (!rc)
        rc = dfq_policy_create(&a.policy, enc, NULL, DFQ_WORLD_ACTIONS, (int)a.o.threads);
    dfq_net_destroy(ae);
    dfq_net_destroy(enc);
    if (rc) {
        fprintf(stderr, PROGRAM ": bad --topology '%s': %s\n", a.o.topology, dfq_strerror(rc));
        return 2;
    }
    a.pixels = dfq_policy_inputs(a.policy);
    a.prev_pixels = malloc(a.pixels);
    if (!a.prev_pixels)
        return 1;
    if (a.o.model && start_model(&a)) {
        dfq_policy_destroy(a.policy);
        dfq_policy_destroy(a.pending);
        free(a.prev_pixels);
        return 1;
    }
    if (a.o.curve && a.o.resume) { /* go on after the last episode the curve holds */
        FILE *f = fopen(a.o.curve, "r");
        char line[512];
        long last = 0;
        while (f && fgets(line, sizeof line, f))
            if (line[0] >= '0' && line[0] <= '9')
                last = strtol(line, NULL, 10);
        if (f)
            fclose(f);
        a.train_done = last;
        a.curve = fopen(a.o.curve, "a");
        if (a.curve && ftell(a.curve) == 0) {
            fputs(DFQ_RUNDIR_CURVE_HEADER, a.curve);
            fflush(a.curve);
        }
        if (!a.o.quiet)
            printf(PROGRAM ": resuming after episode %ld of %s\n", last, a.o.curve);
    } else if (a.o.curve) {
        a.curve = fopen(a.o.curve, "w");
        if (a.curve) {
            fputs(DFQ_RUNDIR_CURVE_HEADER, a.curve);
            fflush(a.curve);
        }
    }
    if (a.o.curve && !a.curve) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", a.o.curve, strerror(errno));
        return 1;
    }
    if (a.o.spool) {
        dfq_eventlog_report recovered;
        char quarantine[4200];
        if ((rc = dfq_eventlog_open(a.o.spool, &a.spool, &recovered, quarantine, sizeof quarantine)) != 0 ||
            (rc = dfq_eventlog_scan(a.o.spool, spool_event, &a, NULL)) != 0) {
            fprintf(stderr, PROGRAM ": cannot use the spool %s: %s\n", a.o.spool,
                    rc == DFQ_ERR_IO ? strerror(errno) : dfq_strerror(rc));
            return 1;
        }
        dfq_eventlog_describe(stderr, PROGRAM, a.o.spool, &recovered, quarantine);
        if (a.nrec)
            fprintf(stderr, PROGRAM ": the spool %s holds transitions %" PRId64 "..%" PRId64
                            " of an earlier run; those the trainer lacks go first\n",
                    a.o.spool, a.rec[0].seq, a.rec[a.nrec - 1].seq);
    }
    dfq_daemon_counters_init(&a.ctr);
    if (open_world(&a, &a.train_w, a.o.url, "the training bus", 1)) {
        fprintf(stderr, PROGRAM ": cannot create the LCM instance (check --lcm-url)\n");
        return 1;
    }
    a.eval_w = &a.train_w;
    if (a.o.eval_url) {
        if (open_world(&a, &a.eval_w_own, a.o.eval_url, "the evaluation bus", 0)) {
            fprintf(stderr, PROGRAM ": cannot create the LCM instance (check --eval-lcm-url)\n");
            return 1;
        }
        a.eval_w = &a.eval_w_own;
    }
    if (dfq_daemon_install_signals() != 0) {
        fprintf(stderr, PROGRAM ": cannot install signal handlers\n");
        return 1;
    }
    a.t_start = dfq_train_clock();
    a.phase = PHASE_IDLE;
    if (!a.o.quiet) {
        if (a.o.evaluations)
            printf(PROGRAM ": evaluation mode: %ld evaluations, %s\n", a.o.evaluations,
                   a.o.eval == EVAL_LOCAL ? "in process" : "through the world");
        else
            printf(PROGRAM ": %ld episodes, %s mode, %s starts, epsilon %g, evaluation %s, seed %ld\n", a.o.episodes,
                   a.o.sync ? "sync" : "async", a.o.centre_starts ? "cell-centre" : "random", a.o.epsilon,
                   a.o.eval == EVAL_WORLD ? (a.o.eval_url ? "through the evaluation world" : "through the world")
                   : a.o.eval == EVAL_LOCAL ? "in process" : "off",
                   a.o.seed);
        fflush(stdout);
    }
    int64_t next_status = 0;
    int64_t startup = dfq_daemon_monotonic_us();
    while (!dfq_daemon_stop_requested() && a.phase != PHASE_DONE) {
        int64_t now = dfq_daemon_monotonic_us();
        if (now >= next_status) {
            publish_status(&a, 0);
            next_status = now + (int64_t)(a.o.status_interval * 1e6);
        }
        int64_t since = a.heard ? now - a.heard_us : now - startup;
        if (since > 5000000 && now - a.silent_logged_us > 10000000) {
            a.silent_logged_us = now;
            fprintf(stderr, PROGRAM ": no trainer state for %.0f s (is dfq-trainer running?)%s\n", (double)since / 1e6,
                    a.o.sync ? "; waiting for it" : "; acting on, transitions kept");
        }
        transitions_pump(&a, now);
        fetch_pump(&a, now);
        drive(&a, now);
        if (a.phase == PHASE_DONE)
            break;
        if ((rc = handle_messages(&a, 5)))
            break;
    }
    /* deliver what is not acknowledged yet (--linger seconds at most) */
    int64_t until = dfq_daemon_monotonic_us() + (int64_t)(a.o.linger * 1e6);
    /* (a resumed agent may have nothing left to do but the spool's transitions) */
    if (!rc && (a.qhead < a.qn || a.nrec) && !dfq_daemon_stop_requested())
        fprintf(stderr, PROGRAM ": waiting up to %.0f s for the trainer to acknowledge %zu transitions\n", a.o.linger,
                a.qn - a.qhead + a.nrec);
    while (!rc && (a.qhead < a.qn || a.nrec) && dfq_daemon_monotonic_us() < until && !dfq_daemon_stop_requested()) {
        transitions_pump(&a, dfq_daemon_monotonic_us());
        rc = handle_messages(&a, 10);
    }
    double total = dfq_train_clock() - a.t_start;
    if (!a.o.quiet && a.evals_done) {
        char first[64];
        printf("episodes %ld, final evaluation %.2f, best %.2f (first at episode %ld), first >= -5.6 %s\n",
               a.train_done, a.last_reward, a.best, a.first_at_best,
               dfq_rundir_first_text(a.first_at_5_6, first, sizeof first));
        printf("time %.1f s: acting %.1f s, waiting for the trainer %.1f s, evaluation %.1f s\n", total, a.t_act,
               a.t_wait, a.t_eval);
    }
    fprintf(stderr,
            PROGRAM ": stopping: %ld episodes, %ld evaluations, %" PRId64 " transitions (%" PRId64
                    " acknowledged, %zu not), %" PRId64 " models installed, %" PRId64 " rejected, %" PRId64
                    " world timeouts, %" PRId64 " episodes given up; %" PRId64 " received, %" PRId64
                    " published, dropped %" PRId64 " malformed, %" PRId64 " oversized, %" PRId64 " out of sequence, %" PRId64
                    " unknown\n",
            a.train_done, a.evals_done, a.created, a.acked, a.qn - a.qhead, a.models_installed, a.models_rejected,
            a.world_timeouts, a.abandoned, a.ctr.received, a.ctr.published, a.ctr.dropped_malformed,
            a.ctr.dropped_oversized, a.ctr.dropped_out_of_sequence, a.ctr.unknown);
    fprintf(stderr,
            PROGRAM ": step latency (action to observation): %" PRId64 " steps, mean %.2f ms, median %.1f ms, "
                    "p99 %.1f ms, max %.1f ms\n",
            a.lat_n, a.lat_n ? (double)a.lat_sum_us / (double)a.lat_n / 1000.0 : 0.0, latency_quantile(&a, 0.5),
            latency_quantile(&a, 0.99), (double)a.lat_max_us / 1000.0);
    int left_over = (a.qhead < a.qn || a.nrec) && !dfq_daemon_stop_requested(); /* SIGTERM: a clean exit */
    if (a.spool)
        fprintf(stderr, PROGRAM ": spool: %" PRId64 " transitions appended, %" PRId64 " brought back from it\n",
                a.spooled, a.recovered);
    dfq_eventlog_close(a.spool);
    for (size_t i = 0; i < a.nrec; i++)
        free(a.rec[i].raw);
    free(a.rec);
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    fprintf(stderr, PROGRAM ": CPU time %.1f s (user %.1f s, system %.1f s), %.1f s since the start, peak memory %.0f MB\n",
            (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6,
            (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6, (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6,
            total, (double)ru.ru_maxrss / 1024.0);
    for (size_t i = a.qhead; i < a.qn; i++)
        free(a.q[i].raw);
    free(a.q);
    fetch_reset(&a);
    dfq_policy_destroy(a.policy);
    dfq_policy_destroy(a.pending);
    free(a.prev_pixels);
    if (a.curve)
        fclose(a.curve);
    lcm_destroy(a.train_w.lcm);
    if (a.eval_w != &a.train_w)
        lcm_destroy(a.eval_w->lcm);
    if (rc) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    if (a.write_failed)
        return 1;
    return left_over ? 3 : 0;
}
