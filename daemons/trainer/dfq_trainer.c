/* dfq_trainer.c: dfq-trainer, the trainer daemon: steps C-E of DFQ (paper section III-C) over
 * LCM. It stores every transition_t durably before anything else (an LCM event log, appended,
 * flushed and fdatasync'ed before the transition is acknowledged in a trainer_state_t or used),
 * runs the library's DFQ loop (lib/dfq_loop: autoencoders at 100, 200, 400 ... observations,
 * encoding, FQI or Q transfer) in a worker thread while the LCM loop keeps receiving and
 * logging, writes every model atomically into the run folder and hands it out in chunks
 * (model_request_t -> model_chunk_t). After a crash or SIGKILL it resumes from its log and
 * its last autoencoder. `--replay LOG` re-trains offline from a log, without LCM.
 *
 * Updates: one per completed episode in sequence order (--updates episode: a run is
 * reproducible from its transitions, whatever their timing), or one over everything that
 * arrived while the previous update ran (--updates latest: keeps up with an agent that does
 * not wait). Each update is recorded in the log as an update_t, so --replay re-runs the very
 * same updates.
 */
#include <dirent.h>
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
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
#include "dfq_fqi.h"
#include "dfq_loop.h"
#include "dfq_model.h"
#include "dfq_policy.h"
#include "dfq_proto.h"
#include "dfq_transfer.h"
#include "lcmtypes/dfq_model_chunk_t.h"
#include "lcmtypes/dfq_model_request_t.h"
#include "lcmtypes/dfq_model_t.h"
#include "lcmtypes/dfq_status_request_t.h"
#include "lcmtypes/dfq_status_t.h"
#include "lcmtypes/dfq_trainer_state_t.h"
#include "lcmtypes/dfq_transition_t.h"
#include "lcmtypes/dfq_update_t.h"

#define NAME "trainer"
#define PROGRAM "dfq-trainer"
#define MAX_REQUEST_BYTES 256

enum { UPDATES_EPISODE = 0, UPDATES_LATEST = 1, UPDATES_LOGGED = 2 };

typedef struct options {
    const char *url, *run, *replay, *topology, *check, *compare, *check_models;
    int updates, replay_updates; /* replay_updates -1: logged if the log has update_t */
    long first_training, threads, grid, centres, seed;
    long pretrain_epochs, pretrain_local, finetune_epochs, candidates;
    double gamma, status_interval, state_interval, finetune_delta_max;
    int transfer, warm_start, always_replace, approximator, unhit, whole_models, quiet, allow_gaps;
    int force_options; /* resume a run folder although its trainer-config.txt differs */
} options;

/* A stored transition on its way into the loop: its encoded bytes (as logged). */
typedef struct item {
    int64_t seq;
    uint8_t *raw;
    size_t size;
} item;

typedef struct item_list {
    item *v;
    size_t n, cap, head; /* items [head, n) are live */
} item_list;

/* What the worker hands back after an update. */
typedef struct result {
    int rc;
    int64_t seq;
    dfq_loop_report rep;
    uint8_t *model;
    size_t model_size;
    double seconds_total;
    char why[4200]; /* a failed model file: "cannot write PATH: the system's reason" */
} result;

typedef struct trainer {
    options o;
    dfq_loop_config cfg;
    size_t pixels;
    char dir_models[4096], path_log[4096], path_updates[4096];
    lcm_t *lcm;
    dfq_eventlog *log;
    FILE *updates_csv;
    dfq_daemon_counters ctr;
    int64_t duplicates;
    /* gaps: transitions that arrived ahead of the next expected seq (one lost or late before
     * them), the last such, and the seq expected then */
    int64_t gaps, gap_seq, gap_expected;

    /* LCM thread: accepted (appended) transitions, not yet synced */
    int64_t stored_seq, synced_seq;
    item_list unsynced;
    int64_t *unsynced_points;
    size_t n_unsynced_points, cap_unsynced_points;
    dfq_proto_bounds bounds;
    int state_due;

    /* shared with the worker, under mu */
    pthread_mutex_t mu;
    pthread_cond_t cv;
    item_list queue;          /* synced, not yet in the loop */
    int64_t *points;          /* update points (seq) not yet taken, ascending */
    size_t n_points, cap_points;
    int stop, busy, has_result;
    result res;
    int wake[2];
    dfq_loop *loop;           /* the worker's once it runs */

    /* the latest model (LCM thread) */
    uint8_t *model;
    size_t model_size;
    uint32_t model_crc;
    int64_t model_id, model_seq, update_count, model_obs;
    int generation, fqi_iterations;
    double t_start;
    char detail[256];
} trainer;

static volatile int training_aborted;

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " --run DIR [options]\n"
            "The DFQ trainer daemon (paper section III-C, steps C-E). Listens on " DFQ_CHANNEL_TRANSITION ",\n"
            DFQ_CHANNEL_MODEL_REQUEST " and " DFQ_CHANNEL_STATUS_REQUEST "; publishes " DFQ_CHANNEL_TRAINER_STATE
            " (acknowledgements),\n" DFQ_CHANNEL_MODEL_CHUNK ", " DFQ_CHANNEL_UPDATE " and " DFQ_CHANNEL_STATUS
            ". Stores every transition in DIR/transitions.lcmlog\n"
            "(flushed to disk before it is acknowledged), models in DIR/models/, updates in DIR/updates.csv.\n"
            "Started again on the same DIR it resumes where it stopped, with the options of\n"
            "DIR/trainer-config.txt: other options are refused (listed) unless --force-options.\n\n"
            "  --run DIR              run folder (created if needed)\n"
            "  --lcm-url URL          LCM provider (default: $LCM_DEFAULT_URL or LCM's default)\n"
            "  --updates MODE         episode: one update per completed episode, in order (default;\n"
            "                         reproducible); latest: one update over all that arrived meanwhile\n"
            "  --replay LOG           offline: re-train from LOG (a trainer log or an lcm-logger log of a\n"
            "                         run), write the models into DIR and exit; no LCM. Exits 1 if LOG\n"
            "                         is not an LCM log, holds no transition or misses some\n"
            "  --allow-gaps           with --replay: replay the transitions present when some are missing\n"
            "  --replay-updates MODE  with --replay: logged (the updates recorded in LOG; default when\n"
            "                         it has any) or episode\n"
            "  --check-log LOG        print what LOG holds: its damaged regions, transitions by sequence\n"
            "                         number (count, range, duplicates, gaps, a CRC over 1..K) and\n"
            "                         updates; exit 0 only for a clean log (no damage, transitions 1..K\n"
            "                         once each, K > 0), 1 otherwise; no --run needed\n"
            "  --compare LOG2         with --check-log: also every transition of LOG2 (e.g. lcm-logger's\n"
            "                         log of the bus) must be in LOG, byte for byte\n"
            "  --check-models DIR     load every *.dfq of DIR as the agent and a restart would (file CRC,\n"
            "                         sections, network; policies with their Q-function); exit 0 if all\n"
            "                         load, 1 otherwise; lists left-over temporary files\n"
            "  --topology T           autoencoder (default lange2010)\n"
            "  --first-training N     observations before the first autoencoder (default 100)\n"
            "  --warm-start           train each new autoencoder from the previous weights\n"
            "  --always-replace       use every new autoencoder, even one that reconstructs the\n"
            "                         observations worse than the current one\n"
            "  --pretrain-epochs N    per layer pair (default 100)\n"
            "  --pretrain-epochs-local N  instead, for the receptive-field pairs (default 30;\n"
            "                         -1: --pretrain-epochs)\n"
            "  --candidates N         autoencoders per generation from different initial\n"
            "                         weights, the best reconstruction kept (default 1)\n"
            "  --finetune-epochs N    (default 800)\n"
            "  --finetune-delta-max D largest RProp step in fine-tuning (default 0.001)\n"
            "  --threads N            (default 0: one per processor)\n"
            "  --approximator A       grid (default), irregular, kernel\n"
            "  --grid N               cells per feature dimension (default 20)\n"
            "  --centres K            irregular grid: k-means centres (default 400)\n"
            "  --gamma G              discount (default 0.95)\n"
            "  --unhit zero|nearest   a (cell, action) without data: Q_0 = 0 (the paper's, for the\n"
            "                         noise-free proof of concept) or the nearest cell's (default)\n"
            "  --no-transfer          FQI from Q = 0 after a new encoder (default: transfer Q)\n"
            "  --seed S               autoencoder weights and k-means (default 1)\n"
            "  --whole-models         also publish every model whole as model_t on " DFQ_CHANNEL_MODEL "\n"
            "                         (needs large UDP receive buffers; chunks always work)\n"
            "  --status-interval S    seconds between status heartbeats (default 1)\n"
            "  --state-interval S     seconds between trainer_state heartbeats (default 0.25)\n"
            "  --quiet                no progress lines\n"
            "  --force-options        resume DIR with options other than its trainer-config.txt\n"
            "                         (the file is then rewritten with the new ones)\n"
            "  -h, --help             this text\n");
}

static int parse(int argc, char **argv, options *o)
{
    dfq_autoencoder_config ad; /* the library's training defaults */
    dfq_autoencoder_config_default(&ad);
    *o = (options){.topology = "lange2010", .replay_updates = -1, .first_training = 100,
                   .grid = 20, .centres = 400, .pretrain_epochs = ad.pretrain_epochs,
                   .pretrain_local = ad.pretrain_epochs_local, .candidates = 1,
                   .finetune_epochs = ad.finetune_epochs,
                   .finetune_delta_max = ad.finetune_rprop.delta_max,
                   .seed = 1, .gamma = 0.95, .status_interval = 1.0, .state_interval = 0.25,
                   .transfer = 1, .approximator = DFQ_APPROX_GRID};
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            exit(0);
        } else if (!strcmp(a, "--no-transfer")) {
            o->transfer = 0;
            continue;
        } else if (!strcmp(a, "--warm-start")) {
            o->warm_start = 1;
            continue;
        } else if (!strcmp(a, "--always-replace")) {
            o->always_replace = 1;
            continue;
        } else if (!strcmp(a, "--whole-models")) {
            o->whole_models = 1;
            continue;
        } else if (!strcmp(a, "--quiet")) {
            o->quiet = 1;
            continue;
        } else if (!strcmp(a, "--allow-gaps")) {
            o->allow_gaps = 1;
            continue;
        } else if (!strcmp(a, "--force-options")) {
            o->force_options = 1;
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
        double d;
        if (!strcmp(a, "--run"))
            o->run = v;
        else if (!strcmp(a, "--lcm-url"))
            o->url = v;
        else if (!strcmp(a, "--replay"))
            o->replay = v;
        else if (!strcmp(a, "--check-log"))
            o->check = v;
        else if (!strcmp(a, "--compare"))
            o->compare = v;
        else if (!strcmp(a, "--check-models"))
            o->check_models = v;
        else if (!strcmp(a, "--topology"))
            o->topology = v;
        else if (!strcmp(a, "--updates")) {
            if (!strcmp(v, "episode"))
                o->updates = UPDATES_EPISODE;
            else if (!strcmp(v, "latest"))
                o->updates = UPDATES_LATEST;
            else
                bad = 1;
        } else if (!strcmp(a, "--replay-updates")) {
            if (!strcmp(v, "logged"))
                o->replay_updates = UPDATES_LOGGED;
            else if (!strcmp(v, "episode"))
                o->replay_updates = UPDATES_EPISODE;
            else
                bad = 1;
        } else if (!strcmp(a, "--unhit")) {
            bad = (o->unhit = dfq_approx_unhit_parse(v)) < 0;
        } else if (!strcmp(a, "--approximator")) {
            if (!strcmp(v, "grid"))
                o->approximator = DFQ_APPROX_GRID;
            else if (!strcmp(v, "irregular"))
                o->approximator = DFQ_APPROX_IRREGULAR;
            else if (!strcmp(v, "kernel"))
                o->approximator = DFQ_APPROX_KERNEL;
            else
                bad = 1;
        } else if (!strcmp(a, "--first-training"))
            bad = dfq_cli_long(v, 1, 100000000, &o->first_training);
        else if (!strcmp(a, "--threads"))
            bad = dfq_cli_long(v, 0, 256, &o->threads);
        else if (!strcmp(a, "--grid"))
            bad = dfq_cli_long(v, 1, 4096, &o->grid);
        else if (!strcmp(a, "--centres"))
            bad = dfq_cli_long(v, 1, 1000000, &o->centres);
        else if (!strcmp(a, "--pretrain-epochs"))
            bad = dfq_cli_long(v, 0, 100000000, &o->pretrain_epochs);
        else if (!strcmp(a, "--pretrain-epochs-local"))
            bad = dfq_cli_long(v, -1, 100000000, &o->pretrain_local);
        else if (!strcmp(a, "--candidates"))
            bad = dfq_cli_long(v, 1, 64, &o->candidates);
        else if (!strcmp(a, "--finetune-epochs"))
            bad = dfq_cli_long(v, 0, 100000000, &o->finetune_epochs);
        else if (!strcmp(a, "--finetune-delta-max"))
            bad = dfq_cli_double(v, 1e-6, 1000, &o->finetune_delta_max);
        else if (!strcmp(a, "--seed"))
            bad = dfq_cli_long(v, 0, 2147483647L, &o->seed);
        else if (!strcmp(a, "--gamma"))
            bad = dfq_cli_double(v, 0, 1, &o->gamma);
        else if (!strcmp(a, "--status-interval")) {
            bad = dfq_cli_double(v, 0.001, 3600, &d);
            o->status_interval = d;
        } else if (!strcmp(a, "--state-interval")) {
            bad = dfq_cli_double(v, 0.001, 3600, &d);
            o->state_interval = d;
        } else {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
        if (bad)
            return dfq_cli_bad(PROGRAM, a, v);
    }
    if (!o->run && !o->check && !o->check_models) {
        fprintf(stderr, PROGRAM ": --run DIR is required (try --help)\n");
        return 2;
    }
    if (o->replay_updates >= 0 && !o->replay) {
        fprintf(stderr, PROGRAM ": --replay-updates needs --replay LOG (try --help)\n");
        return 2;
    }
    return 0;
}

/* ---- small helpers ---------------------------------------------------------------- */

/* A model file's own CRC (its trailer covers every byte before it). The CRC of a whole
 * file is the same constant for every valid file, so it cannot tell models apart. */
static uint32_t model_file_crc(const uint8_t *buf, size_t len)
{
    return len >= 4 ? dfq_crc32(0, buf, len - 4) : 0;
}

static int join(char *buf, size_t size, const char *dir, const char *name)
{
    size_t a = strlen(dir), b = strlen(name);
    if (a + 1 + b + 1 > size)
        return -1;
    memcpy(buf, dir, a);
    buf[a] = '/';
    memcpy(buf + a + 1, name, b + 1);
    return 0;
}

static int list_push(item_list *l, item it)
{
    if (l->n == l->cap) {
        if (l->head > 0) { /* compact first */
            memmove(l->v, l->v + l->head, (l->n - l->head) * sizeof *l->v);
            l->n -= l->head;
            l->head = 0;
        }
        if (l->n == l->cap) {
            size_t cap = l->cap ? 2 * l->cap : 1024;
            item *v = realloc(l->v, cap * sizeof *v);
            if (!v)
                return DFQ_ERR_NOMEM;
            l->v = v;
            l->cap = cap;
        }
    }
    l->v[l->n++] = it;
    return DFQ_OK;
}

static void list_free(item_list *l)
{
    for (size_t i = l->head; i < l->n; i++)
        free(l->v[i].raw);
    free(l->v);
    memset(l, 0, sizeof *l);
}

static int push_point(int64_t **v, size_t *n, size_t *cap, int64_t seq)
{
    if (*n && (*v)[*n - 1] >= seq)
        return DFQ_OK; /* already a point */
    if (*n == *cap) {
        size_t c = *cap ? 2 * *cap : 256;
        int64_t *p = realloc(*v, c * sizeof *p);
        if (!p)
            return DFQ_ERR_NOMEM;
        *v = p;
        *cap = c;
    }
    (*v)[(*n)++] = seq;
    return DFQ_OK;
}

static int configure(trainer *t)
{
    dfq_loop_config *c = &t->cfg;
    dfq_loop_config_default(c);
    if (snprintf(c->topology, sizeof c->topology, "%s", t->o.topology) >= (int)sizeof c->topology)
        return DFQ_ERR_INVALID;
    c->first_training = (size_t)t->o.first_training;
    c->warm_start = t->o.warm_start;
    c->keep_better = !t->o.always_replace;
    c->autoencoder.pretrain_epochs = t->o.pretrain_epochs;
    c->autoencoder.pretrain_epochs_local = t->o.pretrain_local;
    c->candidates = (size_t)t->o.candidates;
    c->autoencoder.finetune_epochs = t->o.finetune_epochs;
    dfq_rprop_config_bound(&c->autoencoder.finetune_rprop, (float)t->o.finetune_delta_max);
    c->autoencoder.threads = (int)t->o.threads;
    c->approximator = t->o.approximator;
    c->grid_cells = (size_t)t->o.grid;
    c->irregular_centres = (size_t)t->o.centres;
    c->fqi.gamma = t->o.gamma;
    c->transfer = t->o.transfer;
    c->unhit = (dfq_approx_unhit)t->o.unhit;
    c->seed = (uint64_t)t->o.seed;
    return DFQ_OK;
}

static int progress(void *user, const dfq_train_progress *p)
{
    trainer *t = user;
    if (dfq_daemon_stop_requested()) {
        training_aborted = 1;
        return 1;
    }
    if (!t->o.quiet && p->epoch == p->epochs)
        printf(PROGRAM ":     %s done (stage %d/%d), error %.3f per image, %.1f s\n", p->stage_name, p->stage,
               p->stages, p->error, p->elapsed);
    fflush(stdout);
    return 0;
}

/* Adds a stored transition (its logged bytes) to the loop. */
static int add_to_loop(dfq_loop *loop, const uint8_t *raw, size_t size)
{
    dfq_proto_transition v;
    if (dfq_proto_parse_transition(raw, size, &v))
        return DFQ_ERR_MALFORMED;
    unsigned flags = (v.terminal ? DFQ_FQI_TERMINAL : 0) | (v.timeout ? DFQ_FQI_TIMEOUT : 0);
    return dfq_loop_add_transition_images(loop, v.obs.pixels, v.action, v.reward, v.next.pixels, flags, NULL);
}

/* The reason of a failure RC of a file operation: the system's (errno, cleared before the
 * operation) for DFQ_ERR_IO, e.g. "No space left on device". */
static const char *io_reason(int rc)
{
    return rc == DFQ_ERR_IO && errno ? strerror(errno) : dfq_strerror(rc);
}

/* Writes a model file of an update: the autoencoder NET, or (NULL) the update's model; a
 * failure is described in r->why with the file and the system's reason (errno). */
static int write_model(result *r, const char *path, const dfq_net *net)
{
    errno = 0;
    int rc = net ? dfq_model_save_net(net, path) : dfq_model_write_file(path, r->model, r->model_size);
    if (rc)
        snprintf(r->why, sizeof r->why, "cannot write %s: %s", path, io_reason(rc));
    return rc;
}

/* An update of the loop and its model, and the files it leaves: the autoencoder and first
 * model of a new generation, models/latest.dfq. Used by the worker and by --replay. */
static int run_update(trainer *t, dfq_loop *loop, int64_t seq, result *r)
{
    memset(r, 0, sizeof *r);
    r->seq = seq;
    double t0 = dfq_train_clock();
    int due = dfq_loop_training_due(loop);
    if (due && !t->o.quiet) {
        printf(PROGRAM ": training autoencoder generation %d on %zu observations\n", dfq_loop_generation(loop) + 1,
               dfq_loop_observations(loop));
        fflush(stdout);
    }
    int rc = dfq_loop_update(loop, &r->rep);
    if (!rc && training_aborted)
        rc = DFQ_ERR_STATE; /* stopped mid-training: nothing of it may be kept */
    if (!rc)
        rc = dfq_loop_model(loop, &r->model, &r->model_size);
    char path[4096], name[64];
    if (!rc && r->rep.trained && !r->rep.kept_previous) {
        snprintf(name, sizeof name, "autoencoder-gen%d.dfq", r->rep.generation);
        if (join(path, sizeof path, t->dir_models, name) == 0)
            rc = write_model(r, path, dfq_loop_autoencoder(loop));
        snprintf(name, sizeof name, "policy-gen%d.dfq", r->rep.generation);
        if (!rc && join(path, sizeof path, t->dir_models, name) == 0)
            rc = write_model(r, path, NULL);
    }
    if (!rc && join(path, sizeof path, t->dir_models, "latest.dfq") == 0)
        rc = write_model(r, path, NULL);
    r->seconds_total = dfq_train_clock() - t0;
    r->rc = rc;
    if (rc) {
        dfq_free(r->model);
        r->model = NULL;
    }
    return rc;
}

static void write_update_row(trainer *t, int64_t update, int64_t model_id, const result *r, uint32_t crc)
{
    if (!t->updates_csv)
        return;
    const dfq_loop_report *p = &r->rep;
    fprintf(t->updates_csv,
            "%" PRId64 ",%" PRId64 ",%" PRId64 ",%d,%d,%d,%zu,%zu,%zu,%d,%.4f,%.4f,%.4f,%.4f,%.4f,%zu,%08" PRIx32 ",%d\n",
            update, r->seq, model_id, p->generation, p->trained, p->transferred, p->observations, p->transitions,
            p->fqi.iterations, p->fqi_converged, p->trained ? p->autoencoder.final_error : 0.0, p->seconds_train,
            p->seconds_encode, p->seconds_fqi, r->seconds_total, r->model_size, crc, p->kept_previous);
    fflush(t->updates_csv);
}

static int open_updates_csv(trainer *t, int truncate_it)
{
    struct stat st;
    int fresh = truncate_it || stat(t->path_updates, &st) != 0 || st.st_size == 0;
    t->updates_csv = fopen(t->path_updates, truncate_it ? "w" : "a");
    if (!t->updates_csv)
        return DFQ_ERR_IO;
    if (fresh)
        fprintf(t->updates_csv, "update,seq,model_id,generation,trained,transferred,observations,transitions,"
                                "fqi_iterations,fqi_converged,reconstruction_error,seconds_train,seconds_encode,"
                                "seconds_fqi,seconds_total,model_size,model_crc,kept_previous\n");
    fflush(t->updates_csv);
    return DFQ_OK;
}

static void fill_update_msg(const result *r, int64_t update, int64_t model_id, dfq_update_t *u)
{
    memset(u, 0, sizeof *u);
    u->utime = dfq_daemon_utime_now();
    u->update = update;
    u->seq = r->seq;
    u->model_id = model_id;
    u->generation = r->rep.generation;
    u->trained = r->rep.trained && !r->rep.kept_previous;
    u->kept_previous = r->rep.kept_previous;
    u->transferred = r->rep.transferred;
    u->num_observations = (int64_t)r->rep.observations;
    u->fqi_iterations = (int32_t)r->rep.fqi.iterations;
    u->seconds_train = r->rep.seconds_train;
    u->seconds_encode = r->rep.seconds_encode;
    u->seconds_fqi = r->rep.seconds_fqi;
    u->seconds_total = r->seconds_total;
    u->reconstruction_error = r->rep.trained ? r->rep.autoencoder.final_error : 0.0;
}

static void print_update(const trainer *t, int64_t update, int64_t model_id, const result *r, uint32_t crc)
{
    if (t->o.quiet)
        return;
    const dfq_loop_report *p = &r->rep;
    if (p->kept_previous)
        printf(PROGRAM ":     kept generation %d: the candidate's error %.3f is not below its %.3f\n", p->generation,
               p->autoencoder.final_error, p->previous_error);
    printf(PROGRAM ": update %" PRId64 ": transitions 1..%" PRId64 ", gen %d, %zu obs, FQI %zu it%s, %.2f s -> model %" PRId64
                   " (%zu bytes, crc %08" PRIx32 ")\n",
           update, r->seq, p->generation, p->observations, p->fqi.iterations, p->transferred ? " (transferred)" : "",
           r->seconds_total, model_id, r->model_size, crc);
    fflush(stdout);
}

/* ---- restoring from the run folder -------------------------------------------------- */

/* META "observations=" of a model file, or -1. */
static long model_observations(const char *path)
{
    uint8_t *buf = NULL;
    size_t len = 0;
    if (dfq_model_read_file(path, &buf, &len))
        return -1;
    dfq_model_meta meta;
    dfq_model_meta_read(buf, len, &meta);
    dfq_free(buf);
    return meta.observations;
}

/* Installs the newest autoencoder of the run folder whose generation's first model tells at
 * how many observations it was trained, if the loop holds that many. */
static int restore_autoencoder(trainer *t, dfq_loop *loop)
{
    for (int g = 64; g >= 1; g--) {
        char path[4096], name[64];
        snprintf(name, sizeof name, "policy-gen%d.dfq", g);
        if (join(path, sizeof path, t->dir_models, name))
            return DFQ_ERR_INVALID;
        long trained_at = model_observations(path);
        if (trained_at < 1)
            continue;
        snprintf(name, sizeof name, "autoencoder-gen%d.dfq", g);
        join(path, sizeof path, t->dir_models, name);
        dfq_net *ae = NULL;
        int rc = dfq_model_load_net(path, dfq_loop_autoencoder(loop), &ae);
        if (rc) {
            fprintf(stderr, PROGRAM ": cannot use %s: %s\n", path, dfq_strerror(rc));
            continue;
        }
        if ((size_t)trained_at > dfq_loop_observations(loop)) {
            fprintf(stderr, PROGRAM ": %s was trained on %ld observations but the log holds %zu; not used\n", path,
                    trained_at, dfq_loop_observations(loop));
            dfq_net_destroy(ae);
            continue;
        }
        rc = dfq_loop_restore(loop, ae, g, (size_t)trained_at);
        dfq_net_destroy(ae);
        if (rc)
            return rc;
        fprintf(stderr, PROGRAM ": resumed with autoencoder generation %d (trained on %ld observations)\n", g,
                trained_at);
        return DFQ_OK;
    }
    return DFQ_OK;
}

/* What a scan of a log collects: transitions by sequence number and the update_t records. */
typedef struct scan {
    size_t pixels;
    item *by_seq;            /* index seq - 1 */
    size_t cap;
    int64_t max_seq;
    int64_t *upd_seq;        /* logged updates' seq, in log order */
    size_t n_upd, cap_upd;
    int64_t last_update, last_model_id;
    long bad, duplicates, other;
} scan;

static int scan_event(void *user, const dfq_eventlog_event *ev)
{
    scan *s = user;
    const char *channel = ev->channel;
    const uint8_t *data = ev->data;
    size_t size = ev->size;
    if (!strcmp(channel, DFQ_CHANNEL_TRANSITION)) {
        dfq_proto_transition v;
        if (dfq_proto_parse_transition(data, size, &v) || dfq_proto_transition_check(&v, s->pixels)) {
            s->bad++;
            return 0;
        }
        if (v.seq > 100000000) {
            s->bad++;
            return 0;
        }
        if ((size_t)v.seq > s->cap) {
            size_t cap = s->cap ? s->cap : 4096;
            while (cap < (size_t)v.seq)
                cap *= 2;
            item *p = realloc(s->by_seq, cap * sizeof *p);
            if (!p)
                return DFQ_ERR_NOMEM;
            memset(p + s->cap, 0, (cap - s->cap) * sizeof *p);
            s->by_seq = p;
            s->cap = cap;
        }
        item *it = &s->by_seq[v.seq - 1];
        if (it->raw) {
            s->duplicates++;
            return 0;
        }
        if (!(it->raw = malloc(size)))
            return DFQ_ERR_NOMEM;
        memcpy(it->raw, data, size);
        it->size = size;
        it->seq = v.seq;
        if (v.seq > s->max_seq)
            s->max_seq = v.seq;
    } else if (!strcmp(channel, DFQ_CHANNEL_UPDATE)) {
        dfq_update_t u;
        if (dfq_proto_parse_update(data, size, &u) || u.seq < 0) {
            s->bad++;
            return 0;
        }
        if (u.update <= s->last_update)
            return 0; /* an update seen twice (bus logs) counts once */
        s->last_update = u.update;
        s->last_model_id = u.model_id > s->last_model_id ? u.model_id : s->last_model_id;
        if (push_point(&s->upd_seq, &s->n_upd, &s->cap_upd, u.seq))
            return DFQ_ERR_NOMEM;
    } else if (strcmp(channel, DFQ_CHANNEL_LOG_SEAL) != 0) {
        s->other++;
    }
    return 0;
}

static void scan_free(scan *s)
{
    for (size_t i = 0; i < s->cap; i++)
        free(s->by_seq[i].raw);
    free(s->by_seq);
    free(s->upd_seq);
}

/* Transitions 1..K present without a gap. */
static int64_t scan_contiguous(const scan *s)
{
    int64_t k = 0;
    while (k < s->max_seq && s->by_seq[k].raw)
        k++;
    return k;
}

/* The transitions present, in sequence order (a gap is skipped): an array of pointers into
 * s->by_seq (free it, not the items). NULL only when out of memory; *n gets the count. */
static item **scan_present(const scan *s, size_t *n)
{
    *n = 0;
    item **v = malloc(((size_t)s->max_seq + 1) * sizeof *v);
    if (!v)
        return NULL;
    for (int64_t q = 0; q < s->max_seq; q++)
        if (s->by_seq[q].raw)
            v[(*n)++] = &s->by_seq[q];
    return v;
}

/* Scans the log at path into s (s->pixels set by the caller); prints why if it cannot.
 * Returns 0, or the scanner's error. */
static int read_log(const char *path, scan *s, dfq_eventlog_report *rep)
{
    int rc = dfq_eventlog_scan(path, scan_event, s, rep);
    if (rc == DFQ_ERR_IO)
        fprintf(stderr, PROGRAM ": cannot read %s: %s\n", path, strerror(errno));
    else if (rc)
        fprintf(stderr, PROGRAM ": cannot read %s: %s\n", path, dfq_strerror(rc));
    return rc;
}

/* ---- checking a log ----------------------------------------------------------------- */

/* Prints what the log at path holds; 0 only for a clean log: intact events only (every one
 * of ours sealed), transitions 1..N without a gap or a duplicate, none unusable, and N > 0. */
static int check_one(const char *path, scan *s)
{
    dfq_eventlog_report r;
    if (read_log(path, s, &r))
        return 1;
    int64_t k = scan_contiguous(s), present = 0;
    uint32_t crc = 0;
    for (int64_t q = 0; q < s->max_seq; q++)
        if (s->by_seq[q].raw) {
            present++;
            if (q < k)
                crc = dfq_crc32(crc, s->by_seq[q].raw, s->by_seq[q].size);
        }
    printf("%s: %" PRId64 " transitions, contiguous 1..%" PRId64 ", highest %" PRId64 ", %ld duplicates, %" PRId64
           " missing, %ld unusable, %zu updates (last covers 1..%" PRId64 "), %ld intact events (%ld sealed), "
           "%ld damaged regions (%ld bytes), crc %08" PRIx32 "\n",
           path, present, k, s->max_seq, s->duplicates, s->max_seq - present, s->bad, s->n_upd,
           s->n_upd ? s->upd_seq[s->n_upd - 1] : 0, r.events, r.sealed, r.damaged, r.damaged_bytes, crc);
    dfq_eventlog_describe(stderr, PROGRAM, path, &r, NULL);
    const char *why = r.damaged ? "damaged regions"
                      : r.sealed > 0 && r.sealed < r.events ? "events without their seal (unverifiable)"
                      : present == 0 ? "no transition"
                      : k < s->max_seq ? "transitions missing"
                      : s->duplicates ? "duplicate transitions"
                      : s->bad ? "unusable events"
                                    : NULL;
    if (why)
        fprintf(stderr, PROGRAM ": %s is not a clean log: %s\n", path, why);
    return why ? 1 : 0;
}

static int check_log(const char *path, const char *other, size_t pixels)
{
    scan s, o;
    memset(&s, 0, sizeof s);
    memset(&o, 0, sizeof o);
    s.pixels = o.pixels = pixels;
    int bad = check_one(path, &s);
    if (other) {
        if (read_log(other, &o, NULL)) { /* a bus log: re-sends and other traffic are normal */
            scan_free(&s);
            scan_free(&o);
            return 1;
        }
        int64_t found = 0, absent = 0, differ = 0;
        for (int64_t q = 0; q < o.max_seq; q++) {
            const item *b = &o.by_seq[q];
            if (!b->raw)
                continue;
            const item *a = q < s.max_seq ? &s.by_seq[q] : NULL;
            if (!a || !a->raw)
                absent++;
            else if (a->size != b->size || memcmp(a->raw, b->raw, a->size) != 0)
                differ++;
            else
                found++;
        }
        printf("%s: %" PRId64 " transitions, all in %s byte for byte: %s (%" PRId64 " absent, %" PRId64 " differ)\n",
               other, found + absent + differ, path, absent + differ ? "no" : "yes", absent, differ);
        bad |= absent + differ != 0;
    }
    scan_free(&s);
    scan_free(&o);
    return bad ? 1 : 0;
}

/* ---- checking the model files ------------------------------------------------------- */

/* Loads every *.dfq of dir as its reader would: autoencoder-gen*.dfq as a network of the
 * configured topology, every other file (policy-gen*.dfq, latest.dfq) as the agent's policy;
 * files ending in .tmp are an interrupted atomic write's, never renamed into place. */
static int check_models(const char *dir, const char *topology)
{
    DIR *d = opendir(dir);
    if (!d) {
        fprintf(stderr, PROGRAM ": cannot open %s: %s\n", dir, strerror(errno));
        return 1;
    }
    dfq_net *ae = NULL;
    if (dfq_autoencoder_create(&ae, topology, 1)) {
        closedir(d);
        return 2;
    }
    long ok = 0, bad = 0, tmp = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        size_t n = strlen(e->d_name);
        char path[4096];
        if (n > 4 && !strcmp(e->d_name + n - 4, ".tmp")) {
            tmp++;
            printf("%s/%s: temporary file of an interrupted write (not a model)\n", dir, e->d_name);
            continue;
        }
        if (n < 5 || strcmp(e->d_name + n - 4, ".dfq") || join(path, sizeof path, dir, e->d_name))
            continue;
        int rc;
        if (!strncmp(e->d_name, "autoencoder-", 12)) {
            dfq_net *net = NULL;
            rc = dfq_model_load_net(path, ae, &net);
            dfq_net_destroy(net);
        } else {
            uint8_t *buf = NULL;
            size_t len = 0;
            dfq_policy *p = NULL;
            int gen = -1;
            rc = dfq_model_read_file(path, &buf, &len);
            if (!rc)
                rc = dfq_policy_from_model(&p, buf, len, 4, 1, &gen);
            if (!rc && !dfq_policy_qfunction(p))
                rc = DFQ_ERR_MALFORMED; /* a trainer's model always has a Q-function */
            dfq_policy_destroy(p);
            dfq_free(buf);
        }
        if (rc) {
            bad++;
            printf("%s: does not load: %s\n", path, dfq_strerror(rc));
        } else {
            ok++;
        }
    }
    closedir(d);
    dfq_net_destroy(ae);
    printf("%s: %ld model files load, %ld do not, %ld temporary files\n", dir, ok, bad, tmp);
    return bad || ok == 0 ? 1 : 0;
}

/* ---- offline replay ----------------------------------------------------------------- */

/* Feeds the transitions v[0..n) (in sequence order) to b and records where episodes end:
 * each end's seq is pushed onto points (if points is not NULL) and the last one goes to
 * *last_end (if not NULL; 0 if none). 0 or DFQ_ERR_NOMEM. */
static int episode_ends(item *const *v, size_t n, dfq_proto_bounds *b, int64_t **points, size_t *n_points,
                        size_t *cap_points, int64_t *last_end)
{
    int rc = 0;
    if (last_end)
        *last_end = 0;
    for (size_t i = 0; i < n && !rc; i++) {
        dfq_proto_transition tr;
        dfq_proto_parse_transition(v[i]->raw, v[i]->size, &tr);
        int64_t previous = b->last_seq;
        int closes = 0;
        int ends = dfq_proto_bounds_feed(b, &tr, &closes);
        if (closes && last_end)
            *last_end = previous;
        if (closes && points)
            rc = push_point(points, n_points, cap_points, previous);
        if (ends && last_end)
            *last_end = tr.seq;
        if (!rc && ends && points)
            rc = push_point(points, n_points, cap_points, tr.seq);
    }
    return rc;
}

/* Re-trains from the log t->o.replay: 0 on success, 1 if the log cannot be read, holds no
 * transition, or misses transitions (unless --allow-gaps), or an update fails. */
static int replay(trainer *t)
{
    scan s;
    memset(&s, 0, sizeof s);
    s.pixels = t->pixels;
    dfq_eventlog_report r;
    if (read_log(t->o.replay, &s, &r)) {
        scan_free(&s);
        return 1;
    }
    dfq_eventlog_describe(stderr, PROGRAM, t->o.replay, &r, NULL);
    size_t n = 0;
    item **v = scan_present(&s, &n);
    int64_t k = scan_contiguous(&s);
    printf(PROGRAM ": replay of %s: %zu transitions, 1..%" PRId64 " contiguous, highest %" PRId64
                   " (%ld duplicates, %ld unusable, %ld other events), %zu logged updates\n",
           t->o.replay, n, k, s.max_seq, s.duplicates, s.bad, s.other, s.n_upd);
    const char *refuse = !v ? "out of memory" : n == 0 ? "it holds no transition" : NULL;
    if (!refuse && k < s.max_seq && !t->o.allow_gaps) {
        fprintf(stderr, PROGRAM ": %s misses %" PRId64 " of transitions 1..%" PRId64 " (the first: %" PRId64
                        "); --allow-gaps replays the %zu present\n",
                t->o.replay, s.max_seq - (int64_t)n, s.max_seq, k + 1, n);
        refuse = "transitions are missing";
    }
    if (refuse) {
        fprintf(stderr, PROGRAM ": not replaying %s: %s\n", t->o.replay, refuse);
        free(v);
        scan_free(&s);
        return 1;
    }
    int mode = t->o.replay_updates >= 0 ? t->o.replay_updates : s.n_upd ? UPDATES_LOGGED : UPDATES_EPISODE;
    int64_t *points = NULL;
    size_t n_points = 0, cap_points = 0;
    int rc = 0;
    if (mode == UPDATES_LOGGED) {
        for (size_t i = 0; i < s.n_upd; i++)
            if (s.upd_seq[i] <= s.max_seq && push_point(&points, &n_points, &cap_points, s.upd_seq[i]))
                rc = DFQ_ERR_NOMEM;
    } else {
        dfq_proto_bounds b;
        dfq_proto_bounds_init(&b);
        rc = episode_ends(v, n, &b, &points, &n_points, &cap_points, NULL);
    }
    printf(PROGRAM ": %zu updates (%s)\n", n_points, mode == UPDATES_LOGGED ? "as logged" : "one per episode");
    dfq_loop *loop = NULL;
    if (!rc)
        rc = dfq_loop_create(&loop, &t->cfg);
    size_t added = 0;
    double t0 = dfq_train_clock();
    result res;
    res.why[0] = 0;
    for (size_t i = 0; i < n_points && !rc && !dfq_daemon_stop_requested(); i++) {
        for (; added < n && v[added]->seq <= points[i] && !rc; added++)
            rc = add_to_loop(loop, v[added]->raw, v[added]->size);
        if (!rc)
            rc = run_update(t, loop, points[i], &res);
        if (!rc) {
            uint32_t crc = model_file_crc(res.model, res.model_size);
            write_update_row(t, (int64_t)i + 1, (int64_t)i + 1, &res, crc);
            print_update(t, (int64_t)i + 1, (int64_t)i + 1, &res, crc);
            dfq_free(res.model);
        }
    }
    if (rc)
        fprintf(stderr, PROGRAM ": replay failed: %s\n", res.why[0] ? res.why : dfq_strerror(rc));
    else if (dfq_daemon_stop_requested())
        fprintf(stderr, PROGRAM ": replay interrupted\n");
    else
        printf(PROGRAM ": replay done in %.1f s: %zu updates, generation %d; models in %s\n", dfq_train_clock() - t0,
               n_points, loop ? dfq_loop_generation(loop) : 0, t->dir_models);
    dfq_loop_destroy(loop);
    free(points);
    free(v);
    scan_free(&s);
    return rc || dfq_daemon_stop_requested() ? 1 : 0;
}

/* ---- the worker --------------------------------------------------------------------- */

static void *worker_main(void *arg)
{
    trainer *t = arg;
    pthread_mutex_lock(&t->mu);
    while (!t->stop) {
        if (t->n_points == 0 || t->has_result) {
            pthread_cond_wait(&t->cv, &t->mu);
            continue;
        }
        int64_t target = t->o.updates == UPDATES_LATEST ? t->points[t->n_points - 1] : t->points[0];
        size_t drop = 0;
        while (drop < t->n_points && t->points[drop] <= target)
            drop++;
        memmove(t->points, t->points + drop, (t->n_points - drop) * sizeof *t->points);
        t->n_points -= drop;
        size_t first = t->queue.head, last = first;
        while (last < t->queue.n && t->queue.v[last].seq <= target)
            last++;
        size_t n = last - first;
        item *batch = malloc((n ? n : 1) * sizeof *batch);
        if (!batch) {
            t->res.rc = DFQ_ERR_NOMEM;
            t->has_result = 1;
            break;
        }
        if (n) /* none after a restart's first update: they are in the loop already */
            memcpy(batch, t->queue.v + first, n * sizeof *batch);
        t->queue.head = last;
        t->busy = 1;
        pthread_mutex_unlock(&t->mu);

        int rc = DFQ_OK;
        for (size_t i = 0; i < n; i++) {
            if (!rc)
                rc = add_to_loop(t->loop, batch[i].raw, batch[i].size);
            free(batch[i].raw);
        }
        free(batch);
        result r;
        if (!rc)
            rc = run_update(t, t->loop, target, &r);
        else
            memset(&r, 0, sizeof r);
        r.rc = rc;
        r.seq = target;

        pthread_mutex_lock(&t->mu);
        t->res = r;
        t->has_result = 1;
        t->busy = 0;
        char one = 1;
        if (write(t->wake[1], &one, 1) < 0) { /* the main loop also polls on a timeout */
        }
        if (rc)
            break;
    }
    pthread_mutex_unlock(&t->mu);
    return NULL;
}

/* ---- the LCM side ------------------------------------------------------------------- */

static void publish_state(trainer *t)
{
    dfq_trainer_state_t s;
    memset(&s, 0, sizeof s);
    s.utime = dfq_daemon_utime_now();
    s.stored_seq = t->synced_seq;
    /* after a restart the ids go on from the log, but until the first update there is no model
     * to hand out: announce none (an id with size 0 is an impossible announcement) */
    s.model_id = t->model ? t->model_id : 0;
    s.model_seq = t->model ? t->model_seq : 0;
    s.model_size = (int32_t)t->model_size;
    s.model_checksum = t->model_crc;
    s.generation = t->generation;
    s.num_observations = t->model_obs;
    s.fqi_iterations = t->fqi_iterations;
    pthread_mutex_lock(&t->mu);
    s.training = t->busy;
    s.pending_seq = t->queue.n > t->queue.head ? t->queue.v[t->queue.n - 1].seq : t->model_seq;
    pthread_mutex_unlock(&t->mu);
    if (dfq_trainer_state_t_publish(t->lcm, DFQ_CHANNEL_TRAINER_STATE, &s) == 0)
        t->ctr.published++;
    t->state_due = 0;
}

static void publish_status(trainer *t, int64_t request_id)
{
    pthread_mutex_lock(&t->mu);
    int busy = t->busy;
    pthread_mutex_unlock(&t->mu);
    snprintf(t->detail, sizeof t->detail,
             "stored %" PRId64 ", model %" PRId64 " (gen %d) covers %" PRId64 ", %s, %" PRId64 " duplicates, %" PRId64
             " gaps (last: %" PRId64 " while %" PRId64 " expected)",
             t->synced_seq, t->model_id, t->generation, t->model_seq, busy ? "training" : "idle", t->duplicates, t->gaps,
             t->gap_seq, t->gap_expected);
    dfq_status_t st;
    dfq_daemon_fill_status(&t->ctr, NAME, t->detail, 0, 0, &st);
    st.request_id = request_id;
    if (dfq_status_t_publish(t->lcm, DFQ_CHANNEL_STATUS, &st) == 0)
        t->ctr.published++;
}

static void on_transition(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    trainer *t = user;
    size_t max = 2 * (t->pixels + 128) + 256;
    if (!dfq_daemon_accept(&t->ctr, NAME, rbuf, channel, max, __dfq_transition_t_get_hash()))
        return;
    dfq_proto_transition v;
    if (dfq_proto_parse_transition(rbuf->data, rbuf->data_size, &v)) {
        dfq_daemon_drop_malformed(&t->ctr, NAME, channel, "cannot decode");
        return;
    }
    const char *why = dfq_proto_transition_check(&v, t->pixels);
    if (why) {
        dfq_daemon_drop_malformed(&t->ctr, NAME, channel, why);
        return;
    }
    if (v.seq <= t->stored_seq) { /* a re-send: already stored; acknowledge again */
        t->duplicates++;
        t->state_due = 1;
        return;
    }
    if (v.seq != t->stored_seq + 1) {
        t->ctr.dropped_out_of_sequence++;
        t->gaps++;
        t->gap_seq = v.seq;
        t->gap_expected = t->stored_seq + 1;
        dfq_daemon_log_drop(NAME, t->ctr.dropped_out_of_sequence,
                            "dropped transition %" PRId64 ": expected %" PRId64 " (it will be sent again)", v.seq,
                            t->stored_seq + 1);
        t->state_due = 1;
        return;
    }
    item it = {v.seq, malloc(rbuf->data_size), rbuf->data_size};
    if (!it.raw || list_push(&t->unsynced, it)) {
        free(it.raw);
        fprintf(stderr, PROGRAM ": out of memory; transition %" PRId64 " not stored\n", v.seq);
        return;
    }
    memcpy(it.raw, rbuf->data, rbuf->data_size);
    errno = 0;
    int rc = dfq_eventlog_append(t->log, DFQ_CHANNEL_TRANSITION, rbuf->recv_utime, rbuf->data, rbuf->data_size);
    if (rc) {
        fprintf(stderr, PROGRAM ": cannot append to %s: %s; stopping\n", t->path_log, io_reason(rc));
        t->unsynced.n--;
        free(it.raw);
        dfq_daemon_request_stop();
        return;
    }
    t->stored_seq = v.seq;
    int closes = 0;
    int ends = dfq_proto_bounds_feed(&t->bounds, &v, &closes);
    if (closes)
        push_point(&t->unsynced_points, &t->n_unsynced_points, &t->cap_unsynced_points, v.seq - 1);
    if (ends)
        push_point(&t->unsynced_points, &t->n_unsynced_points, &t->cap_unsynced_points, v.seq);
}

/* Makes the appended transitions durable, then hands them to the worker and acknowledges. */
static int commit(trainer *t)
{
    if (t->stored_seq == t->synced_seq)
        return DFQ_OK;
    errno = 0;
    int rc = dfq_eventlog_sync(t->log);
    if (rc) {
        fprintf(stderr, PROGRAM ": cannot sync %s: %s; stopping\n", t->path_log, io_reason(rc));
        return rc;
    }
    pthread_mutex_lock(&t->mu);
    for (size_t i = t->unsynced.head; i < t->unsynced.n && !rc; i++)
        rc = list_push(&t->queue, t->unsynced.v[i]);
    for (size_t i = 0; i < t->n_unsynced_points && !rc; i++)
        rc = push_point(&t->points, &t->n_points, &t->cap_points, t->unsynced_points[i]);
    pthread_cond_signal(&t->cv);
    pthread_mutex_unlock(&t->mu);
    if (rc) {
        fprintf(stderr, PROGRAM ": out of memory; stopping\n");
        return rc;
    }
    t->unsynced.n = t->unsynced.head = 0;
    t->n_unsynced_points = 0;
    t->synced_seq = t->stored_seq;
    publish_state(t);
    return DFQ_OK;
}

/* Publishes one chunk of the model served (dfq_transfer_serve's callback). */
static int publish_chunk(void *user, const dfq_model_chunk_t *c)
{
    trainer *t = user;
    int rc = dfq_model_chunk_t_publish(t->lcm, DFQ_CHANNEL_MODEL_CHUNK, c);
    if (rc == 0)
        t->ctr.published++;
    return rc;
}

static void on_model_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    trainer *t = user;
    if (!dfq_daemon_accept(&t->ctr, NAME, rbuf, channel, MAX_REQUEST_BYTES, __dfq_model_request_t_get_hash()))
        return;
    dfq_model_request_t m;
    if (dfq_proto_parse_model_request(rbuf->data, rbuf->data_size, &m)) {
        dfq_daemon_drop_malformed(&t->ctr, NAME, channel, "cannot decode");
        return;
    }
    dfq_transfer_model served = {t->model_id, t->model, t->model_size, t->model_crc};
    int verdict = dfq_transfer_serve(&served, &m, dfq_daemon_utime_now(), publish_chunk, t, NULL);
    if (verdict == DFQ_TRANSFER_BAD_RANGE) {
        dfq_daemon_drop_malformed(&t->ctr, NAME, channel, "negative offset or empty range");
    } else if (verdict == DFQ_TRANSFER_NOT_LATEST) {
        t->ctr.dropped_out_of_sequence++;
        dfq_daemon_log_drop(NAME, t->ctr.dropped_out_of_sequence,
                            "request for model %" PRId64 " at %d: the latest is %" PRId64 " (%zu bytes)", m.model_id,
                            m.offset, t->model_id, t->model_size);
        publish_state(t);
    }
}

static void on_status_request(const lcm_recv_buf_t *rbuf, const char *channel, void *user)
{
    trainer *t = user;
    int64_t id;
    if (dfq_daemon_status_request_for(&t->ctr, NAME, rbuf, channel, &id)) {
        commit(t); /* the status counts what was received before the request */
        publish_status(t, id);
    }
}

/* Takes the worker's result: logs the update, makes its model the latest, announces it. */
static int take_result(trainer *t)
{
    pthread_mutex_lock(&t->mu);
    if (!t->has_result) {
        pthread_mutex_unlock(&t->mu);
        return DFQ_OK;
    }
    result r = t->res;
    t->has_result = 0;
    pthread_cond_signal(&t->cv);
    pthread_mutex_unlock(&t->mu);
    if (r.rc) {
        if (!dfq_daemon_stop_requested())
            fprintf(stderr, PROGRAM ": update failed: %s; stopping\n", r.why[0] ? r.why : dfq_strerror(r.rc));
        return r.rc;
    }
    int64_t update = ++t->update_count, model_id = ++t->model_id;
    dfq_update_t u;
    fill_update_msg(&r, update, model_id, &u);
    int size = dfq_update_t_encoded_size(&u);
    uint8_t buf[512];
    int rc = DFQ_OK;
    if (size > (int)sizeof buf || dfq_update_t_encode(buf, 0, size, &u) < 0)
        rc = DFQ_ERR_INVALID;
    errno = 0;
    if (!rc)
        rc = dfq_eventlog_append(t->log, DFQ_CHANNEL_UPDATE, u.utime, buf, (size_t)size);
    if (!rc)
        rc = dfq_eventlog_sync(t->log);
    if (rc) {
        fprintf(stderr, PROGRAM ": cannot log update %" PRId64 " in %s: %s; stopping\n", update, t->path_log,
                io_reason(rc));
        dfq_free(r.model);
        return rc;
    }
    dfq_free(t->model);
    t->model = r.model;
    t->model_size = r.model_size;
    t->model_crc = model_file_crc(r.model, r.model_size);
    t->model_seq = r.seq;
    t->generation = r.rep.generation;
    t->model_obs = (int64_t)r.rep.observations;
    t->fqi_iterations = (int)r.rep.fqi.iterations;
    write_update_row(t, update, model_id, &r, t->model_crc);
    print_update(t, update, model_id, &r, t->model_crc);
    if (dfq_update_t_publish(t->lcm, DFQ_CHANNEL_UPDATE, &u) == 0)
        t->ctr.published++;
    if (t->o.whole_models && t->model_size <= (size_t)DFQ_MODEL_T_MAX_SIZE) {
        dfq_model_t m = {dfq_daemon_utime_now(), model_id, t->model_obs, (int32_t)t->model_size, t->model,
                         (int64_t)dfq_crc32(0, t->model, t->model_size)}; /* model_t: CRC of the data */
        if (dfq_model_t_publish(t->lcm, DFQ_CHANNEL_MODEL, &m) == 0)
            t->ctr.published++;
    }
    publish_state(t);
    return DFQ_OK;
}

/* Reads the run folder's (recovered) log back (a restart): the loop gets every complete
 * episode, the newest autoencoder is restored and one update over them is scheduled; the
 * rest waits. Transitions missing from the log (damaged, quarantined by the recovery) are
 * reported and skipped: every intact one is used, and new ones continue after the highest. */
static int resume(trainer *t)
{
    scan s;
    memset(&s, 0, sizeof s);
    s.pixels = t->pixels;
    struct stat st;
    if (stat(t->path_log, &st) != 0 || st.st_size == 0)
        return DFQ_OK;
    int rc = read_log(t->path_log, &s, NULL);
    size_t n = 0;
    item **v = rc ? NULL : scan_present(&s, &n);
    if (!rc && !v)
        rc = DFQ_ERR_NOMEM;
    int64_t k = rc ? 0 : scan_contiguous(&s);
    if (!rc && k < s.max_seq)
        fprintf(stderr, PROGRAM ": %s misses %" PRId64 " of transitions 1..%" PRId64 " (the first: %" PRId64
                        "); using the %zu present\n",
                t->path_log, s.max_seq - (int64_t)n, s.max_seq, k + 1, n);
    dfq_proto_bounds_init(&t->bounds);
    int64_t last_end = 0;
    if (!rc)
        rc = episode_ends(v, n, &t->bounds, NULL, NULL, NULL, &last_end);
    size_t i = 0;
    for (; i < n && v[i]->seq <= last_end && !rc; i++)
        rc = add_to_loop(t->loop, v[i]->raw, v[i]->size);
    if (!rc && last_end > 0)
        rc = restore_autoencoder(t, t->loop);
    if (!rc && last_end > 0)
        rc = push_point(&t->points, &t->n_points, &t->cap_points, last_end);
    for (; i < n && !rc; i++) {
        rc = list_push(&t->queue, *v[i]);
        if (!rc)
            v[i]->raw = NULL; /* now the queue's */
    }
    if (!rc) {
        t->stored_seq = t->synced_seq = s.max_seq;
        t->update_count = s.last_update;
        t->model_id = s.last_model_id;
        fprintf(stderr,
                PROGRAM ": resumed from %s: %zu transitions (%ld unusable events), %" PRId64
                        " updates so far; updating over 1..%" PRId64 "\n",
                t->path_log, n, s.bad, s.last_update, last_end);
    }
    free(v);
    scan_free(&s);
    return rc;
}

static int heartbeat_due(int64_t *next, double interval, int64_t now)
{
    if (now < *next)
        return 0;
    *next = now + (int64_t)(interval * 1e6);
    return 1;
}

static int serve(trainer *t)
{
    lcm_subscription_t *s1 = lcm_subscribe(t->lcm, DFQ_CHANNEL_TRANSITION, on_transition, t);
    lcm_subscription_t *s2 = lcm_subscribe(t->lcm, DFQ_CHANNEL_MODEL_REQUEST, on_model_request, t);
    lcm_subscription_t *s3 = lcm_subscribe(t->lcm, DFQ_CHANNEL_STATUS_REQUEST, on_status_request, t);
    int rc = s1 && s2 && s3 ? DFQ_OK : DFQ_ERR_LCM;
    if (s1)
        lcm_subscription_set_queue_capacity(s1, 100000);
    if (s2)
        lcm_subscription_set_queue_capacity(s2, DFQ_DAEMON_QUEUE_CAPACITY);
    if (s3)
        lcm_subscription_set_queue_capacity(s3, DFQ_DAEMON_QUEUE_CAPACITY);
    int fd = lcm_get_fileno(t->lcm);
    int64_t next_status = 0, next_state = 0;
    while (!rc && !dfq_daemon_stop_requested()) {
        int64_t now = dfq_daemon_monotonic_us();
        if (heartbeat_due(&next_status, t->o.status_interval, now))
            publish_status(t, 0);
        if (heartbeat_due(&next_state, t->o.state_interval, now))
            t->state_due = 1;
        if (t->state_due)
            publish_state(t);
        struct pollfd p[2] = {{fd, POLLIN, 0}, {t->wake[0], POLLIN, 0}};
        int n = poll(p, 2, 50);
        if (n < 0 && errno != EINTR) {
            rc = DFQ_ERR_LCM;
            break;
        }
        if (n > 0 && (p[0].revents & POLLIN)) {
            /* drain what is there, then one durable write for all of it (group commit) */
            for (int k = 0; k < 512; k++) {
                if (lcm_handle(t->lcm) != 0) {
                    rc = DFQ_ERR_LCM;
                    break;
                }
                struct pollfd q = {fd, POLLIN, 0};
                if (poll(&q, 1, 0) <= 0)
                    break;
            }
        }
        if (!rc)
            rc = commit(t);
        if (!rc && n > 0 && (p[1].revents & POLLIN)) {
            char buf[64];
            if (read(t->wake[0], buf, sizeof buf) < 0) { /* nothing to do: take_result checks */
            }
        }
        if (!rc)
            rc = take_result(t);
    }
    if (s1)
        lcm_unsubscribe(t->lcm, s1);
    if (s2)
        lcm_unsubscribe(t->lcm, s2);
    if (s3)
        lcm_unsubscribe(t->lcm, s3);
    return rc;
}

/* The loop's configuration as trainer-config.txt holds it: key=value lines. */
static void format_config(const trainer *t, char *buf, size_t size)
{
    const dfq_loop_config *c = &t->cfg;
    snprintf(buf, size,
             "topology=%s\nfirst_training=%zu\ngrowth=%g\nwarm_start=%d\npretrain_epochs=%ld\n"
             "pretrain_epochs_local=%ld\ncandidates=%zu\nfinetune_epochs=%ld\n"
             "finetune_delta0=%g\nfinetune_delta_max=%g\nthreads=%d\napproximator=%d\nunhit=%d\n"
             "grid_cells=%zu\nirregular_centres=%zu\ngamma=%g\ntransfer=%d\nkeep_better=%d\n"
             "seed=%" PRIu64 "\nupdates=%s\n",
             c->topology, c->first_training, c->growth, c->warm_start, c->autoencoder.pretrain_epochs,
             c->autoencoder.pretrain_epochs_local, c->candidates, c->autoencoder.finetune_epochs,
             (double)c->autoencoder.finetune_rprop.delta0,
             (double)c->autoencoder.finetune_rprop.delta_max, c->autoencoder.threads, (int)c->approximator,
             (int)c->unhit, c->grid_cells,
             c->irregular_centres, c->fqi.gamma, c->transfer, c->keep_better, c->seed,
             t->o.updates == UPDATES_LATEST ? "latest" : "episode");
}

/* The value of the key (key_len characters) in the key=value lines of text, or NULL; *len gets
 * its length. */
static const char *config_value(const char *text, const char *key, size_t key_len, size_t *len)
{
    for (const char *q = text; *q;) {
        size_t n = strcspn(q, "\n");
        if (n > key_len && !strncmp(q, key, key_len) && q[key_len] == '=') {
            *len = n - key_len - 1;
            return q + key_len + 1;
        }
        q += n + (q[n] != 0);
    }
    return NULL;
}

/* Before a run folder is resumed: the options given must be those of its trainer-config.txt
 * (none there yet: a new run). 0, or prints every option that differs and returns 2 (a usage
 * error: the command does not fit the folder). */
static int check_config(const trainer *t, const char *path, const char *now)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    char was[4096] = "", line[512];
    size_t used = 0;
    while (fgets(line, sizeof line, f) && used + strlen(line) < sizeof was)
        used += (size_t)snprintf(was + used, sizeof was - used, "%s", line);
    fclose(f);
    if (!strcmp(was, now) || t->o.force_options)
        return 0;
    fprintf(stderr, PROGRAM ": %s holds a run with other options (%s); they differ in:\n", t->o.run, path);
    for (const char *p = now; *p;) {
        size_t len = strcspn(p, "\n"), key = strcspn(p, "="), old_len = 0;
        const char *old = config_value(was, p, key, &old_len), *value = p + key + 1;
        size_t value_len = len - key - 1;
        if (!old || old_len != value_len || strncmp(old, value, value_len))
            fprintf(stderr, "  %.*s: the run's %.*s, now %.*s\n", (int)key, p, old ? (int)old_len : 6,
                    old ? old : "(none)", (int)value_len, value);
        p += len + (p[len] != 0);
    }
    fprintf(stderr, PROGRAM ": start it with the run's options, or add --force-options\n");
    return 2;
}

/* trainer-config.txt of the run folder, checked against the options given when it exists. */
static int write_config(const trainer *t)
{
    char path[4096], now[4096];
    if (join(path, sizeof path, t->o.run, "trainer-config.txt")) {
        fprintf(stderr, PROGRAM ": run folder path too long\n");
        return 2;
    }
    format_config(t, now, sizeof now);
    int rc = t->o.replay ? 0 : check_config(t, path, now);
    if (rc)
        return rc;
    FILE *f = fopen(path, "w");
    if (!f || fputs(now, f) < 0 || fclose(f) != 0) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-trainer");
    static trainer t;
    int rc = parse(argc, argv, &t.o);
    if (rc)
        return rc;
    if ((rc = configure(&t))) {
        fprintf(stderr, PROGRAM ": topology name too long\n");
        return 2;
    }
    if (t.o.check_models)
        return check_models(t.o.check_models, t.cfg.topology);
    if (t.o.check) {
        dfq_net *ae = NULL;
        if ((rc = dfq_autoencoder_create(&ae, t.cfg.topology, 1))) {
            fprintf(stderr, PROGRAM ": bad --topology: %s\n", dfq_strerror(rc));
            return 2;
        }
        size_t pixels = dfq_net_inputs(ae);
        dfq_net_destroy(ae);
        return check_log(t.o.check, t.o.compare, pixels);
    }
    t.cfg.autoencoder.progress = progress;
    t.cfg.autoencoder.user = &t;
    if (mkdir(t.o.run, 0755) != 0 && errno != EEXIST) {
        fprintf(stderr, PROGRAM ": cannot create %s: %s\n", t.o.run, strerror(errno));
        return 1;
    }
    if (join(t.dir_models, sizeof t.dir_models, t.o.run, "models") ||
        join(t.path_log, sizeof t.path_log, t.o.run, "transitions.lcmlog") ||
        join(t.path_updates, sizeof t.path_updates, t.o.run, "updates.csv")) {
        fprintf(stderr, PROGRAM ": run folder path too long\n");
        return 2;
    }
    if (mkdir(t.dir_models, 0755) != 0 && errno != EEXIST) {
        fprintf(stderr, PROGRAM ": cannot create %s: %s\n", t.dir_models, strerror(errno));
        return 1;
    }
    /* the loop validates the configuration and tells the image size */
    if ((rc = dfq_loop_create(&t.loop, &t.cfg))) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return rc == DFQ_ERR_INVALID || rc == DFQ_ERR_MALFORMED ? 2 : 1;
    }
    t.pixels = dfq_net_inputs(dfq_loop_autoencoder(t.loop));
    if (dfq_daemon_install_signals() != 0) {
        fprintf(stderr, PROGRAM ": cannot install signal handlers\n");
        return 1;
    }
    if ((rc = write_config(&t))) {
        dfq_loop_destroy(t.loop);
        return rc;
    }
    if (t.o.replay) {
        dfq_loop_destroy(t.loop);
        if (open_updates_csv(&t, 1)) {
            fprintf(stderr, PROGRAM ": cannot write %s: %s\n", t.path_updates, strerror(errno));
            return 1;
        }
        rc = replay(&t);
        fclose(t.updates_csv);
        return rc;
    }

    pthread_mutex_init(&t.mu, NULL);
    pthread_cond_init(&t.cv, NULL);
    dfq_daemon_counters_init(&t.ctr);
    dfq_proto_bounds_init(&t.bounds);
    t.t_start = dfq_train_clock();
    dfq_eventlog_report recovered;
    char quarantine[4200];
    if ((rc = dfq_eventlog_open(t.path_log, &t.log, &recovered, quarantine, sizeof quarantine))) {
        fprintf(stderr, PROGRAM ": cannot open %s: %s\n", t.path_log,
                rc == DFQ_ERR_IO ? strerror(errno) : dfq_strerror(rc));
        return 1;
    }
    dfq_eventlog_describe(stderr, PROGRAM, t.path_log, &recovered, quarantine);
    rc = resume(&t);
    if (rc) {
        fprintf(stderr, PROGRAM ": cannot resume from %s: %s\n", t.path_log, dfq_strerror(rc));
        return 1;
    }
    if (open_updates_csv(&t, 0)) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", t.path_updates, strerror(errno));
        return 1;
    }
    t.lcm = lcm_create(t.o.url);
    if (!t.lcm) {
        fprintf(stderr, PROGRAM ": cannot create the LCM instance (check --lcm-url)\n");
        return 1;
    }
    if (pipe(t.wake) != 0) {
        fprintf(stderr, PROGRAM ": cannot create a pipe\n");
        return 1;
    }
    pthread_t worker;
    if (pthread_create(&worker, NULL, worker_main, &t) != 0) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(DFQ_ERR_THREAD));
        return 1;
    }
    fprintf(stderr, PROGRAM ": serving; %zu-pixel images, %s, run folder %s, %" PRId64 " transitions stored\n",
            t.pixels, t.cfg.topology, t.o.run, t.synced_seq);
    rc = serve(&t);
    int crc = commit(&t);
    pthread_mutex_lock(&t.mu);
    t.stop = 1;
    pthread_cond_broadcast(&t.cv);
    pthread_mutex_unlock(&t.mu);
    dfq_daemon_request_stop(); /* a training in progress stops at its next epoch */
    pthread_join(worker, NULL);
    if (!rc)
        rc = crc;
    int lrc = dfq_eventlog_close(t.log);
    if (!rc)
        rc = lrc;
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    fprintf(stderr, PROGRAM ": CPU time %.1f s (user %.1f s, system %.1f s), %.1f s since the start, peak memory %.0f MB\n",
            (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6,
            (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6, (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6,
            dfq_train_clock() - t.t_start, (double)ru.ru_maxrss / 1024.0);
    fprintf(stderr,
            PROGRAM ": stopping: %" PRId64 " transitions stored, %" PRId64 " updates; %" PRId64 " received, %" PRId64
                    " published, dropped %" PRId64 " malformed, %" PRId64 " oversized, %" PRId64
                    " out of sequence, %" PRId64 " unknown, %" PRId64 " duplicates\n",
            t.synced_seq, t.update_count, t.ctr.received, t.ctr.published, t.ctr.dropped_malformed,
            t.ctr.dropped_oversized, t.ctr.dropped_out_of_sequence, t.ctr.unknown, t.duplicates);
    lcm_destroy(t.lcm);
    if (t.has_result)
        dfq_free(t.res.model);
    dfq_free(t.model);
    list_free(&t.queue);
    list_free(&t.unsynced);
    free(t.points);
    free(t.unsynced_points);
    dfq_loop_destroy(t.loop);
    if (t.updates_csv)
        fclose(t.updates_csv);
    close(t.wake[0]);
    close(t.wake[1]);
    if (rc && rc != DFQ_ERR_STATE) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    return 0;
}
