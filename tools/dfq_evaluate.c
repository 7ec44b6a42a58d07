/* dfq_evaluate.c: dfq-evaluate, the paper's section V with one command. Samples noisy images
 * of the grid world by perfect sampling, trains the lange2010 autoencoder (or loads one),
 * and evaluates its feature space by the paper's four criteria: reconstruction, the feature
 * space as it unfolds during fine-tuning, task nets on fixed and adapted features, PCA, and
 * robustness and topology figures. Writes a report folder (summary.md beside the paper's
 * numbers, CSV data, PNG pictures) and prints where it is. See docs/evaluate.md. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_cli.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_evaluate_pca.h"
#include "dfq_featspace.h"
#include "dfq_model.h"
#include "dfq_plot.h"
#include "dfq_tasknet.h"
#include "dfq_world.h"

#define PROGRAM "dfq-evaluate"
#define SIDE DFQ_WORLD_IMAGE_SIDE
#define NPIX ((size_t)SIDE * SIDE)
#define PPM DFQ_WORLD_PIXELS_PER_METRE
#define TILES 6
#define MAX_ROWS 8
#define MAX_SNAPSHOTS 8
#define MAX_CANDIDATES 16
#define PCA_MAX 10

/* The paper's numbers (the paper's section V; docs/world.md). */
#define PAPER_RE_PRETRAIN 17.0
#define PAPER_RE_FINAL 7.3
#define PAPER_CR_FIXED 0.8010
#define PAPER_CR_ADAPTED 0.9946
#define PAPER_VALUE_FIXED 0.7865
#define PAPER_VALUE_ADAPTED 0.9945
#define PAPER_PCA2_VARIANCE 0.06

static volatile sig_atomic_t interrupted; /* SIGINT/SIGTERM: stop training, still report */

static void usage(FILE *f)
{
    fprintf(f,
        "usage: " PROGRAM " [options]\n"
        "Reproduces the paper's section V and writes a report folder: summary.md (every number\n"
        "beside the paper's), CSV data and PNG pictures. Prints the report's path at the end.\n\n"
        "Data (perfect sampling, image i shows free agent position i mod 775):\n"
        "  --out DIR              report folder (default evaluate-report)\n"
        "  --train N              training images (default 3100)\n"
        "  --test N               test images (default 3100)\n"
        "  --noise SIGMA          sensor noise (default 0.1)\n"
        "  --seed S               noise, sampling and initial weights (default 1)\n"
        "Autoencoder (paper §V-A):\n"
        "  --model FILE           evaluate this trained autoencoder instead of training one\n"
        "  --topology T           lange2010 (default) or the syntax of dfq-train-ae\n"
        "  --pretrain-epochs N    per layer pair (default 100)\n"
        "  --pretrain-epochs-local N  instead, for the receptive-field and convolution pairs\n"
        "                         (default 30: longer, they pass the noise on and fine-tuning\n"
        "                         no longer unfolds the feature space; -1: --pretrain-epochs)\n"
        "  --finetune-epochs N    of the whole net (default 800)\n"
        "  --candidates N         autoencoders from different initial weights, the one with\n"
        "                         the lowest training error kept (default 3)\n"
        "  --delta0 D             RProp initial step in pre-training (default 0.1)\n"
        "  --finetune-delta0 D    RProp initial step in fine-tuning (default 0.001)\n"
        "  --delta-max D          RProp largest step in pre-training (default 50)\n"
        "  --finetune-delta-max D RProp largest step in fine-tuning (default 0.001: bounded\n"
        "                         steps overfit the noise of the training images less)\n"
        "  --rprop V              irprop- (default), irprop+, rprop+, rprop-\n"
        "  --snapshots LIST       fine-tuning epochs at which the feature space is pictured\n"
        "                         (Fig. 5; default 0,50,200,500,800: 0 is after pre-training)\n"
        "  --eval-every N         test error every N fine-tuning epochs, and the rate on\n"
        "                         the check images every N adapting epochs (default 50)\n"
        "Task nets (paper §V-C, E, F):\n"
        "  --task-epochs N        task nets on fixed features (default 3000)\n"
        "  --head-epochs N        task layers alone before adapting the encoder (default 1000)\n"
        "  --adapt-epochs N       whole net, error back-propagated into the encoder, for the\n"
        "                         2-3-2 classification and Table I's rows (default 1500);\n"
        "                         the weights of the epoch with the best rate on the check\n"
        "                         images are kept\n"
        "  --value-adapt-epochs N the same for the 2-12-1 value net (default 250)\n"
        "  --adapt-delta0 D       RProp initial step while adapting (default 0.001)\n"
        "  --adapt-delta-max D    RProp largest step while adapting (default 0.01)\n"
        "  --adapt-noise-copies K while adapting, each training image also in K copies with\n"
        "                         more noise added (default 15; 0: the training images alone,\n"
        "                         whose own noise the whole encoder then learns; none\n"
        "                         when the added noise is 0)\n"
        "  --adapt-noise SIGMA    the noise added to those copies (default: as --noise)\n"
        "  --adapt-starts N       initial weights of the 2-3-2 task layers on the main\n"
        "                         encoder, the best kept by its rate on the check images,\n"
        "                         the training images with new noise (default 2; the\n"
        "                         2-12-1 value net and Table I's further rows: one)\n"
        "  --rows LIST            further Table I rows: training-set sizes with an autoencoder\n"
        "                         of their own (default 1550,775,310; 'none' for none; below\n"
        "                         1550 the positions are drawn at random, as in the paper)\n"
        "  --row-finetune-epochs N  fine-tuning epochs of those autoencoders (default: as main)\n"
        "  --row-candidates N     --candidates for those rows (default 1)\n"
        "  --row-adapt-copies K   --adapt-noise-copies for those rows (default 3)\n"
        "Criteria b and d, Fig. 6c:\n"
        "  --robust-samples M     noisy images per position for robustness (default 10)\n"
        "  --cloud-samples M      noisy images of each of Fig. 6c's four positions (default 300)\n"
        "  --noise-free-epochs N  fine-tuning epochs of the encoder trained only on noise-free\n"
        "                         images (default: as main; 0 skips Fig. 6c's encoder)\n"
        "  --threads N            worker threads (default 0: one per processor)\n"
        "  --help                 this text\n"
        "Ctrl-C stops the current training early; the report is still written.\n");
}

typedef struct options {
    const char *out, *model, *topology;
    long n_train, n_test, seed, threads;
    double noise;
    long pretrain_epochs, pretrain_local, finetune_epochs, eval_every, candidates;
    double delta0, finetune_delta0, delta_max, finetune_delta_max;
    int variant; /* dfq_rprop_variant, both phases */
    long snapshots[MAX_SNAPSHOTS];
    int n_snapshots;
    long task_epochs, head_epochs, adapt_epochs;
    double adapt_delta0, adapt_delta_max;
    long value_adapt_epochs; /* adapt_epochs of the 2-12-1 value net */
    long adapt_copies;       /* noisy copies of each training image while adapting */
    long row_adapt_copies;   /* the same for Table I's further rows */
    long adapt_starts;       /* of the main encoder's 2-3-2 task layers */
    double adapt_noise;      /* their added noise; -1: as --noise */
    long rows[MAX_ROWS];
    int n_rows;
    long row_finetune_epochs; /* -1: as main */
    long row_candidates;      /* autoencoders per further Table I row */
    long robust_samples, cloud_samples;
    long noise_free_epochs;   /* -1: as main */
} options;

/* ---- output ------------------------------------------------------------------------------ */

static double t_start;
static FILE *md; /* summary.md */

static void say(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    printf("[%7.1f s] ", dfq_train_clock() - t_start);
    vprintf(fmt, ap);
    printf("\n");
    fflush(stdout);
    va_end(ap);
}

static void mdf(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfprintf(md, fmt, ap);
    va_end(ap);
}

static char out_dir[2048];

static const char *path_of(const char *name)
{
    static char buf[4][4096];
    static int k;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", out_dir, name);
    return buf[k];
}

static FILE *open_csv(const char *name, const char *header)
{
    FILE *f = fopen(path_of(name), "w");
    if (!f) {
        fprintf(stderr, PROGRAM ": cannot write %s\n", path_of(name));
        exit(1);
    }
    fprintf(f, "%s\n", header);
    return f;
}

static void check(int rc, const char *what)
{
    if (rc) {
        fprintf(stderr, PROGRAM ": %s: %s\n", what, dfq_strerror(rc));
        exit(1);
    }
}

static void *xalloc(size_t bytes)
{
    void *p = dfq_alloc(bytes ? bytes : 1);
    if (!p) {
        fprintf(stderr, PROGRAM ": out of memory\n");
        exit(1);
    }
    return p;
}

static const char *pct(double rate, char *buf)
{
    snprintf(buf, 32, "%.2f %%", 100.0 * rate);
    return buf;
}

/* ---- data: perfect sampling -------------------------------------------------------------- */

/* The free agent positions: pixels (px, py), py from the bottom, whose centre lies in a free
 * cell, bottom row first, left to right (dfq-dataset's numbering). */
typedef struct positions {
    size_t n;
    int px[NPIX], py[NPIX];
    int neighbours[NPIX * 4];
} positions;

static positions P;

static dfq_state position_state(size_t p)
{
    return (dfq_state){(P.px[p] + 0.5) / PPM, (P.py[p] + 0.5) / PPM};
}

static void positions_init(void)
{
    P.n = 0;
    for (int py = 0; py < SIDE; py++)
        for (int px = 0; px < SIDE; px++) {
            int col, row;
            dfq_world_cell_of((dfq_state){(px + 0.5) / PPM, (py + 0.5) / PPM}, &col, &row);
            if (dfq_world_cell_is_free(col, row)) {
                P.px[P.n] = px;
                P.py[P.n] = py;
                P.n++;
            }
        }
    check(dfq_featspace_grid_neighbours(P.px, P.py, P.n, P.neighbours), "grid neighbours");
}

typedef struct dataset {
    size_t n;
    float *x;     /* [n][NPIX] noisy (8-bit quantised, as on the wire) */
    float *clean; /* [n][NPIX] noise-free */
    int *pos;     /* [n] position index */
    int *tile;    /* [n] class of the 6 x 6 tiling */
    int *value;   /* [n] optimal steps of the cell (0 .. 10) */
} dataset;

/* x [NPIX] as the wire carries it: N(0, sigma^2) added per pixel (sigma > 0), clipped and
 * 8-bit quantised, back in [0, 1]. */
static void wire_image(float *x, double sigma, dfq_rng *rng)
{
    uint8_t bytes[NPIX];
    if (sigma > 0)
        dfq_world_add_noise(x, NPIX, sigma, rng);
    dfq_world_quantize(x, NPIX, bytes);
    for (size_t k = 0; k < NPIX; k++)
        x[k] = (float)bytes[k] / 255.0f;
}

/* Images of the positions pos[0 .. n-1] with noise sigma from rng. */
static void dataset_make(dataset *d, size_t n, const int *pos, double sigma, dfq_rng *rng)
{
    d->n = n;
    d->x = xalloc(n * NPIX * sizeof *d->x);
    d->clean = xalloc(n * NPIX * sizeof *d->clean);
    d->pos = xalloc(n * sizeof *d->pos);
    d->tile = xalloc(n * sizeof *d->tile);
    d->value = xalloc(n * sizeof *d->value);
    for (size_t i = 0; i < n; i++) {
        dfq_state s = position_state((size_t)pos[i]);
        float *c = d->clean + i * NPIX, *x = d->x + i * NPIX;
        check(dfq_world_render(s, SIDE, SIDE, PPM, c), "render");
        memcpy(x, c, NPIX * sizeof *x);
        wire_image(x, sigma, rng);
        d->pos[i] = pos[i];
        d->tile[i] = dfq_tasknet_tile_class(s.x, s.y, TILES, TILES);
        d->value[i] = dfq_tasknet_value_class(s.x, s.y);
    }
}

static void dataset_perfect(dataset *d, size_t n, double sigma, dfq_rng *rng)
{
    int *pos = xalloc(n * sizeof *pos);
    for (size_t i = 0; i < n; i++)
        pos[i] = (int)(i % P.n);
    dataset_make(d, n, pos, sigma, rng);
    dfq_free(pos);
}

static void dataset_random(dataset *d, size_t n, double sigma, dfq_rng *rng)
{
    int *pos = xalloc(n * sizeof *pos);
    for (size_t i = 0; i < n; i++)
        pos[i] = (int)dfq_rng_below(rng, P.n);
    dataset_make(d, n, pos, sigma, rng);
    dfq_free(pos);
}

static void dataset_free(dataset *d)
{
    dfq_free(d->x);
    dfq_free(d->clean);
    dfq_free(d->pos);
    dfq_free(d->tile);
    dfq_free(d->value);
    memset(d, 0, sizeof *d);
}

/* Targets [n][2] (scaled tile centres) and [n][1] (scaled optimal value) of a data set. */
static float *tile_targets(const dataset *d)
{
    float centres[TILES * TILES * 2];
    dfq_tasknet_tile_centres(TILES, TILES, centres);
    float *t = xalloc(d->n * 2 * sizeof *t);
    for (size_t i = 0; i < d->n; i++) {
        t[2 * i] = centres[2 * d->tile[i]];
        t[2 * i + 1] = centres[2 * d->tile[i] + 1];
    }
    return t;
}

static float *value_targets(const dataset *d)
{
    float levels[DFQ_TASKNET_VALUE_LEVELS];
    dfq_tasknet_value_levels(levels);
    float *t = xalloc(d->n * sizeof *t);
    for (size_t i = 0; i < d->n; i++)
        t[i] = levels[d->value[i]];
    return t;
}

/* ---- networks ---------------------------------------------------------------------------- */

/* codes [n][outputs of the first `layers` layers of net] of images x [n][inputs]. */
static float *forward(const dfq_net *net, int layers, const float *x, size_t n, int threads)
{
    dfq_engine *e = NULL;
    float *y = xalloc(n * dfq_net_units(net, layers) * sizeof *y);
    check(dfq_engine_create(&e, net, threads, 0), "engine");
    check(dfq_engine_forward(e, x, n, layers, y), "forward pass");
    dfq_engine_destroy(e);
    return y;
}

static double re_of(const dfq_net *ae, const float *x, const float *target, size_t n, int threads)
{
    double e = NAN;
    check(dfq_autoencoder_error(ae, x, target, n, threads, &e), "reconstruction error");
    return e;
}

/* Fine-tuning progress: prints, writes progress.csv, records Fig. 5 snapshots and test error. */
typedef struct tracker {
    const options *o;
    const char *name;      /* printed */
    int candidate;         /* 1-based, the CSV's last column */
    FILE *csv;             /* may be NULL */
    const dfq_net *ae;
    const dataset *test;
    dfq_engine *engine;    /* forward passes on ae (test error, codes) */
    float *recon;          /* [test n][NPIX] scratch */
    double last_print;
    int snap_next;
    float *snap_codes[MAX_SNAPSHOTS]; /* [test n][2] at o->snapshots[k] */
    long snap_epoch[MAX_SNAPSHOTS];
    long epochs_done;
    double *curve;         /* [capacity][3]: epoch, train error, test error (NaN: not measured) */
    size_t curve_n, curve_cap;
    double best_test;      /* lowest test error seen during fine-tuning, and its epoch */
    long best_epoch;
} tracker;

static double tracker_test_error(tracker *t)
{
    size_t n = t->test->n;
    check(dfq_engine_forward(t->engine, t->test->x, n, t->ae->n_layers, t->recon), "forward pass");
    double s = 0.0;
    for (size_t i = 0; i < n * NPIX; i++) {
        double e = (double)t->recon[i] - (double)t->test->x[i];
        s += e * e;
    }
    return s / (double)n;
}

static void tracker_snapshot(tracker *t, int k, long epoch)
{
    t->snap_codes[k] = xalloc(t->test->n * 2 * sizeof(float));
    check(dfq_engine_forward(t->engine, t->test->x, t->test->n, t->ae->n_layers / 2, t->snap_codes[k]),
          "forward pass");
    t->snap_epoch[k] = epoch;
}

static int on_progress(void *user, const dfq_train_progress *p)
{
    tracker *t = user;
    int finetune = p->stage == p->stages;
    double test_error = NAN;
    if (finetune) {
        t->epochs_done = p->epoch;
        if (t->test && (p->epoch % t->o->eval_every == 0 || p->epoch == p->epochs)) {
            test_error = tracker_test_error(t);
            if (!(test_error >= t->best_test)) {
                t->best_test = test_error;
                t->best_epoch = p->epoch;
            }
        }
        while (t->test && t->snap_next < t->o->n_snapshots &&
               t->o->snapshots[t->snap_next] <= p->epoch) {
            if (t->o->snapshots[t->snap_next] == p->epoch || p->epoch == p->epochs)
                tracker_snapshot(t, t->snap_next, p->epoch);
            t->snap_next++;
        }
    }
    if (t->csv)
        fprintf(t->csv, "%d,%s,%ld,%.6f,%.6f,%.3f,%d\n", p->stage, p->stage_name, p->epoch, p->error,
                test_error, p->elapsed, t->candidate);
    if (finetune && t->curve && t->curve_n < t->curve_cap) {
        double *c = t->curve + 3 * t->curve_n++;
        c[0] = (double)p->epoch, c[1] = p->error, c[2] = test_error;
    }
    double now = dfq_train_clock();
    if (now - t->last_print >= 10.0 || p->epoch == p->epochs || interrupted) {
        say("%s: %s %d/%d epoch %ld/%ld, train error %.3f%s", t->name, p->stage_name, p->stage,
            p->stages, p->epoch, p->epochs, p->error, interrupted ? " (interrupted)" : "");
        t->last_print = now;
    }
    return interrupted;
}

typedef struct ae_result {
    dfq_net *ae, *encoder;
    double re_pre_noisy, re_pre_clean, re_noisy, re_clean, re_train;
    double pretrain_s, finetune_s;
    long epochs_done;
    float *pre_recon; /* [3][NPIX] reconstructions of the Fig. 6 images after pre-training */
    int candidates, kept; /* autoencoders trained from different initial weights; 0-based kept */
    double cand_train[MAX_CANDIDATES], cand_test[MAX_CANDIDATES]; /* their final errors */
} ae_result;

static size_t fig6_index[3]; /* the test images of Fig. 6 a-b, chosen in main */

/* Trains an autoencoder on train (pre-training, then fine-tuning), measuring the test error
 * after each; tr (may be NULL) tracks fine-tuning. */
static void train_ae(const options *o, const char *name, const dataset *train, const dataset *test,
                     long finetune, tracker *tr, ae_result *r, uint64_t seed)
{
    memset(r, 0, sizeof *r);
    check(dfq_autoencoder_create(&r->ae, o->topology, seed), "autoencoder");
    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    cfg.pretrain_epochs = o->pretrain_epochs;
    cfg.pretrain_epochs_local = o->pretrain_local;
    cfg.finetune_epochs = 0;
    cfg.rprop.delta0 = (float)o->delta0;
    cfg.finetune_rprop.delta0 = (float)o->finetune_delta0;
    cfg.rprop.delta_max = (float)o->delta_max;
    cfg.finetune_rprop.delta_max = (float)o->finetune_delta_max;
    cfg.rprop.variant = cfg.finetune_rprop.variant = (dfq_rprop_variant)o->variant;
    cfg.threads = (int)o->threads;
    if (tr)
        name = tr->name;
    tracker quiet = {.o = o, .name = name, .last_print = -1e9};
    cfg.progress = on_progress;
    cfg.user = tr ? tr : &quiet;
    dfq_autoencoder_report rep;
    double t0 = dfq_train_clock();
    check(dfq_autoencoder_train(r->ae, train->x, train->n, &cfg, &rep), "pre-training");
    r->pretrain_s = dfq_train_clock() - t0;
    r->re_pre_noisy = re_of(r->ae, test->x, NULL, test->n, cfg.threads);
    r->re_pre_clean = re_of(r->ae, test->x, test->clean, test->n, cfg.threads);
    if (tr) {
        check(dfq_engine_create(&tr->engine, r->ae, cfg.threads, 0), "engine");
        tr->ae = r->ae;
        tr->test = test;
        tr->recon = xalloc(test->n * NPIX * sizeof(float));
        if (o->n_snapshots && o->snapshots[0] == 0) {
            tracker_snapshot(tr, 0, 0);
            tr->snap_next = 1;
        }
        float x3[3 * NPIX];
        for (int k = 0; k < 3; k++)
            memcpy(x3 + k * NPIX, test->x + fig6_index[k] * NPIX, NPIX * sizeof(float));
        r->pre_recon = forward(r->ae, r->ae->n_layers, x3, 3, 1);
        if (tr->csv)
            fprintf(tr->csv, "0,pre-trained,0,%.6f,%.6f,%.3f,%d\n", rep.pretrain_error, r->re_pre_noisy,
                    r->pretrain_s, tr->candidate);
        tr->curve_cap = (size_t)finetune + 1;
        tr->curve = xalloc(3 * tr->curve_cap * sizeof *tr->curve);
        tr->curve[0] = 0, tr->curve[1] = rep.pretrain_error, tr->curve[2] = r->re_pre_noisy;
        tr->curve_n = 1;
    }
    say("%s: after pre-training (%.0f s): test error %.3f per image (noise-free target %.3f)",
        name, r->pretrain_s, r->re_pre_noisy, r->re_pre_clean);
    if (finetune > 0 && !interrupted) {
        cfg.pretrain_epochs = 0;
        cfg.finetune_epochs = finetune;
        t0 = dfq_train_clock();
        check(dfq_autoencoder_train(r->ae, train->x, train->n, &cfg, &rep), "fine-tuning");
        r->finetune_s = dfq_train_clock() - t0;
        r->epochs_done = tr ? tr->epochs_done : quiet.epochs_done;
    }
    r->re_noisy = re_of(r->ae, test->x, NULL, test->n, cfg.threads);
    r->re_clean = re_of(r->ae, test->x, test->clean, test->n, cfg.threads);
    r->re_train = re_of(r->ae, train->x, NULL, train->n, cfg.threads);
    check(dfq_autoencoder_encoder(&r->encoder, r->ae), "encoder");
    say("%s: after %ld fine-tuning epochs (%.0f s): test error %.3f per image (noise-free target "
        "%.3f), train error %.3f", name, r->epochs_done, r->finetune_s,
        r->re_noisy, r->re_clean, r->re_train);
}

static void ae_result_free(ae_result *r)
{
    dfq_net_destroy(r->ae);
    dfq_net_destroy(r->encoder);
    dfq_free(r->pre_recon);
    memset(r, 0, sizeof *r);
}

static void tracker_free(tracker *t)
{
    for (int k = 0; k < MAX_SNAPSHOTS; k++)
        dfq_free(t->snap_codes[k]);
    dfq_engine_destroy(t->engine);
    dfq_free(t->curve);
    dfq_free(t->recon);
}

/* Trains `candidates` autoencoders on train, candidate k from the initial weights of
 * dfq_autoencoder_candidate_seed(seed, k), and keeps the one with the lowest training error:
 * whether fine-tuning unfolds the feature space depends on the initial weights (one seed in
 * three fails, docs/evaluate.md), and the training error tells the outcomes apart without
 * looking at the test images. tr (may be NULL) is the template of every candidate's tracker;
 * it ends as the kept candidate's (its curve and snapshots). */
static void train_ae_best(const options *o, const char *name, const dataset *train,
                          const dataset *test, long finetune, long candidates, tracker *tr,
                          ae_result *r, uint64_t seed)
{
    int n = (int)candidates, done = 0;
    double cand_train[MAX_CANDIDATES], cand_test[MAX_CANDIDATES];
    tracker kept_tr = {0};
    memset(r, 0, sizeof *r);
    for (int k = 0; k < n && !(k > 0 && interrupted); k++) {
        char cname[128];
        snprintf(cname, sizeof cname, n > 1 ? "%s %d/%d" : "%s", tr ? tr->name : name, k + 1, n);
        tracker t = {0};
        if (tr) {
            t = *tr;
            t.name = cname;
            t.candidate = k + 1;
        }
        ae_result c;
        train_ae(o, cname, train, test, finetune, tr ? &t : NULL, &c,
                 dfq_autoencoder_candidate_seed(seed, k));
        cand_train[k] = c.re_train;
        cand_test[k] = c.re_noisy;
        done = k + 1;
        if (k == 0 || c.re_train < r->re_train) { /* trackers first: engines refer to their nets */
            tracker_free(&kept_tr);
            ae_result_free(r);
            *r = c;
            r->kept = k;
            if (tr) {
                kept_tr = t;
                kept_tr.name = tr->name;
            }
        } else {
            tracker_free(&t);
            ae_result_free(&c);
        }
    }
    r->candidates = done;
    memcpy(r->cand_train, cand_train, (size_t)done * sizeof *cand_train);
    memcpy(r->cand_test, cand_test, (size_t)done * sizeof *cand_test);
    if (n > 1)
        say("%s: kept candidate %d of %d (training error %.3f, test error %.3f)", name, r->kept + 1,
            r->candidates, r->re_train, r->re_noisy);
    if (tr)
        *tr = kept_tr;
}

/* ---- task nets --------------------------------------------------------------------------- */

typedef struct task {
    const char *name;
    size_t out_dim;      /* 2: tile centres; 1: value */
    const float *centres;
    size_t n_centres;
} task;

static float tile_centres[TILES * TILES * 2];
static float value_levels[DFQ_TASKNET_VALUE_LEVELS];
static const task TASK_TILES = {"6x6 tiles", 2, tile_centres, TILES * TILES};
static const task TASK_VALUE = {"optimal value", 1, value_levels, DFQ_TASKNET_VALUE_LEVELS};

static const int *labels_of(const task *t, const dataset *d)
{
    return t->out_dim == 2 ? d->tile : d->value;
}

static float *targets_of(const task *t, const dataset *d)
{
    return t->out_dim == 2 ? tile_targets(d) : value_targets(d);
}

/* A task net on fixed features ftrain [n_train][dim], ftest [n_test][dim] (standardised with
 * the training set's moments). Returns the test rate; *train_rate too. */
static double fixed_task(const options *o, const task *t, const float *ftrain, const float *ftest,
                         size_t dim, const dataset *train, const dataset *test, const int *hidden,
                         int n_hidden, double *train_rate)
{
    float *a = xalloc(train->n * dim * sizeof *a), *b = xalloc(test->n * dim * sizeof *b);
    memcpy(a, ftrain, train->n * dim * sizeof *a);
    memcpy(b, ftest, test->n * dim * sizeof *b);
    double mean[PCA_MAX + 2], sd[PCA_MAX + 2];
    check(dfq_tasknet_moments(a, train->n, dim, mean, sd), "moments");
    dfq_tasknet_standardize(a, train->n, dim, mean, sd);
    dfq_tasknet_standardize(b, test->n, dim, mean, sd);
    dfq_net *net = NULL;
    check(dfq_tasknet_create(&net, NULL, dim, hidden, n_hidden, t->out_dim, (uint64_t)o->seed + 7),
          "task net");
    float *targets = targets_of(t, train);
    dfq_tasknet_config cfg;
    dfq_tasknet_config_default(&cfg);
    cfg.epochs = o->task_epochs;
    cfg.threads = 1; /* tiny nets: one thread beats the pool's overhead */
    check(dfq_tasknet_train(net, 0, a, targets, train->n, &cfg, NULL), "task net training");
    double rtest = 0, rtrain = 0;
    check(dfq_tasknet_rate(net, a, labels_of(t, train), train->n, t->centres, t->n_centres, t->out_dim,
                           1, &rtrain, NULL), "rate");
    check(dfq_tasknet_rate(net, b, labels_of(t, test), test->n, t->centres, t->n_centres, t->out_dim,
                           1, &rtest, NULL), "rate");
    if (train_rate)
        *train_rate = rtrain;
    dfq_free(targets);
    dfq_net_destroy(net);
    dfq_free(a);
    dfq_free(b);
    return rtest;
}

typedef struct adapted {
    double rate_head, rate, rate_train; /* test rate before adapting (head only), after; train */
    double rate_check;                  /* on the check images (adapted_task) */
    long best_epoch;                    /* the adapting epoch whose weights were kept; 0: none */
    long copies;                        /* noisy copies of each training image while adapting */
    dfq_net *net;                       /* the combined net after adapting */
    double *check_curve;                /* [check_n][2]: adapting epoch, rate on the check images */
    size_t check_n;
    double seconds;                     /* all starts */
    int candidates, kept;               /* task layers from different initial weights; 0-based */
} adapted;

/* Frees what an adapted result holds and zeroes it (a zeroed one too). */
static void adapted_free(adapted *a)
{
    dfq_net_destroy(a->net);
    dfq_free(a->check_curve);
    memset(a, 0, sizeof *a);
}

/* "start 2 of 2, epoch 1450, 99.58 % on the check images", or that nothing adapted. */
static void kept_text(const adapted *a, char *text, size_t size)
{
    if (a->best_epoch > 0)
        snprintf(text, size, "start %d of %d, epoch %ld, %.2f %% on the check images", a->kept + 1,
                 a->candidates, a->best_epoch, 100 * a->rate_check);
    else
        snprintf(text, size, "no adapting epoch, %.2f %% on the check images", 100 * a->rate_check);
}

/* How one encoder is adapted to one task: adapting epochs, noisy copies of each training image
 * in the adapting set, starts of the task layers. */
typedef struct adapt_plan {
    long epochs, copies, starts;
} adapt_plan;

/* The test images an adapted net misses: all of them, and those of positions with two or more
 * test images, every one of them missed (a misplaced position rather than noise). */
typedef struct miss_stats {
    size_t misses, positions, position_images;
} miss_stats;

/* nearest[n], labels[n], pos[n] (positions 0 .. n_pos-1) -> *m. */
static void miss_stats_of(const int *nearest, const int *labels, const int *pos, size_t n,
                          size_t n_pos, miss_stats *m)
{
    size_t *seen = xalloc(n_pos * sizeof *seen), *missed = xalloc(n_pos * sizeof *missed);
    memset(seen, 0, n_pos * sizeof *seen);
    memset(missed, 0, n_pos * sizeof *missed);
    memset(m, 0, sizeof *m);
    for (size_t i = 0; i < n; i++) {
        seen[pos[i]]++;
        if (nearest[i] != labels[i])
            missed[pos[i]]++, m->misses++;
    }
    for (size_t p = 0; p < n_pos; p++)
        if (seen[p] >= 2 && missed[p] == seen[p])
            m->positions++, m->position_images += missed[p];
    dfq_free(seen);
    dfq_free(missed);
}

/* Why an adapted encoder falls short, for the closing note: most misses on positions missed in
 * every image is a misplacement; a rate on the training images more than 2 points above the
 * test rate is overfitting; otherwise the training has not converged. */
static const char *adapt_reason(const adapted *a, const miss_stats *m, size_t n_train,
                                const char *epochs_option)
{
    static char text[400];
    if (m->position_images * 2 >= m->misses && m->positions > 0)
        snprintf(text, sizeof text, "%zu of its %zu misses are all the test images of %zu "
                 "positions, which it places in another class whatever the noise "
                 "(adapted_test.csv): the arrangement the adapting found leaves them on the wrong "
                 "side of a border; the rest is noise. Another start of the task layers "
                 "(--adapt-starts, the 2-3-2 net only) or larger steps (--adapt-delta-max) may "
                 "find another arrangement", m->position_images, m->misses, m->positions);
    else if (a->rate_train > a->rate + 0.02)
        snprintf(text, sizeof text, "the whole encoder, adapted to %zu training images (and %ld "
                 "noisier copies of each), fits them better than new noisy images", n_train,
                 a->copies);
    else
        snprintf(text, sizeof text, "the training images are not fitted either: more %s or "
                 "larger steps (--adapt-delta-max)", epochs_option);
    return text;
}

/* total images [total][NPIX]: image k is training image k mod n, with N(0, sigma^2) added per
 * pixel, clipped and 8-bit quantised as on the wire, when k >= n_plain; the noise from stream
 * `stream` of the seed. */
static float *noisy_training_images(const options *o, const dataset *train, double sigma,
                                    size_t total, size_t n_plain, uint64_t stream)
{
    size_t n = train->n;
    float *x = xalloc(total * NPIX * sizeof *x);
    dfq_rng base, rng;
    dfq_rng_seed(&base, (uint64_t)o->seed);
    rng = dfq_rng_split(&base, stream);
    for (size_t k = 0; k < total; k++) {
        float *xk = x + k * NPIX;
        memcpy(xk, train->x + (k % n) * NPIX, NPIX * sizeof *xk);
        if (k >= n_plain && sigma > 0)
            wire_image(xk, sigma, &rng);
    }
    return x;
}

static FILE *adapt_csv; /* adapt.csv: every check of every adapting run; NULL: none */

/* Watches an adapting run: every o->eval_every epochs (and after the last) the rate on the
 * check images, and the weights with the highest rate so far (early stopping on images never
 * trained on). */
typedef struct adapt_watch {
    tracker print;
    const task *t;
    dfq_net *net;
    const float *xc;    /* [n][NPIX] check images */
    const int *labels;  /* [n] */
    size_t n;
    int start;          /* 1-based, for the CSV */
    float *best_params; /* [net->n_params] */
    double best_rate;
    long best_epoch;
    double *curve;      /* [epochs / eval_every + 2][2]: epoch, check rate */
    size_t curve_n;
} adapt_watch;

/* The adapting run's progress callback (user: its adapt_watch): prints, checks, keeps the
 * best weights; stops when interrupted. */
static int on_adapt_progress(void *user, const dfq_train_progress *p)
{
    adapt_watch *w = user;
    int stop = on_progress(&w->print, p);
    if (p->epoch % w->print.o->eval_every && p->epoch != p->epochs && !stop)
        return stop;
    double rate = 0.0;
    check(dfq_tasknet_rate(w->net, w->xc, w->labels, w->n, w->t->centres, w->t->n_centres,
                           w->t->out_dim, (int)w->print.o->threads, &rate, NULL), "rate");
    if (adapt_csv)
        fprintf(adapt_csv, "%s,%zu,%d,%ld,%.6f,%.6f\n", w->t->name, w->n, w->start, p->epoch,
                p->error, rate);
    w->curve[2 * w->curve_n] = (double)p->epoch;
    w->curve[2 * w->curve_n++ + 1] = rate;
    if (rate > w->best_rate) {
        w->best_rate = rate;
        w->best_epoch = p->epoch;
        memcpy(w->best_params, w->net->params, w->net->n_params * sizeof *w->best_params);
    }
    return stop;
}

/* Encoder + task layers: the task layers trained alone on the training images (head_epochs),
 * then the whole net (plan->epochs, the error back-propagated through the encoder) on the
 * adapting set xa [na][NPIX], ta [na][out_dim], whose first train->n rows are the training
 * images and their targets, keeping the weights of the epoch with the highest rate on the
 * check images xc [train->n][NPIX] (the training images with noise of their own); rated on
 * the test images, the training images and the check images. */
static void adapted_task_once(const options *o, const task *t, const dfq_net *encoder,
                              const dataset *train, const dataset *test, const float *xa,
                              const float *ta, size_t na, const float *xc, const int *hidden,
                              int n_hidden, long epochs, int start, uint64_t seed, adapted *r)
{
    double t0 = dfq_train_clock();
    memset(r, 0, sizeof *r);
    check(dfq_tasknet_create(&r->net, encoder, 0, hidden, n_hidden, t->out_dim, seed), "combined net");
    dfq_tasknet_config cfg;
    dfq_tasknet_config_default(&cfg);
    cfg.threads = (int)o->threads;
    cfg.epochs = o->head_epochs;
    check(dfq_tasknet_train(r->net, encoder->n_layers, train->x, ta, train->n, &cfg, NULL),
          "task layers");
    check(dfq_tasknet_rate(r->net, test->x, labels_of(t, test), test->n, t->centres, t->n_centres,
                           t->out_dim, cfg.threads, &r->rate_head, NULL), "rate");
    if (epochs > 0 && !interrupted) {
        cfg.adapt = 1;
        cfg.epochs = epochs;
        cfg.rprop.delta0 = (float)o->adapt_delta0;
        cfg.rprop.delta_max = (float)o->adapt_delta_max;
        adapt_watch w = {.print = {.o = o, .name = t->name, .last_print = -1e9}, .t = t,
                         .net = r->net, .xc = xc, .labels = labels_of(t, train), .n = train->n,
                         .start = start, .best_rate = -1.0};
        w.best_params = xalloc(r->net->n_params * sizeof *w.best_params);
        w.curve = xalloc(2 * ((size_t)(epochs / o->eval_every) + 2) * sizeof *w.curve);
        cfg.progress = on_adapt_progress;
        cfg.user = &w;
        check(dfq_tasknet_train(r->net, encoder->n_layers, xa, ta, na, &cfg, NULL),
              "adapting the encoder");
        if (w.best_rate >= 0.0)
            memcpy(r->net->params, w.best_params, r->net->n_params * sizeof *w.best_params);
        r->best_epoch = w.best_epoch;
        r->check_curve = w.curve;
        r->check_n = w.curve_n;
        dfq_free(w.best_params);
    }
    check(dfq_tasknet_rate(r->net, test->x, labels_of(t, test), test->n, t->centres, t->n_centres,
                           t->out_dim, cfg.threads, &r->rate, NULL), "rate");
    check(dfq_tasknet_rate(r->net, train->x, labels_of(t, train), train->n, t->centres, t->n_centres,
                           t->out_dim, cfg.threads, &r->rate_train, NULL), "rate");
    check(dfq_tasknet_rate(r->net, xc, labels_of(t, train), train->n, t->centres, t->n_centres,
                           t->out_dim, cfg.threads, &r->rate_check, NULL), "rate");
    r->seconds = dfq_train_clock() - t0;
}

/* adapted_task_once for plan->starts initial weights of the task layers, keeping the combined
 * net with the highest rate on the check images: with 3 hidden units, whether adapting finds a
 * good arrangement depends on where the task layers start, and the rate on the training images
 * favours the start that learnt their noise best.
 *
 * The adapting set: the n training images, then plan->copies copies of them with more noise
 * (noise injection; without it the whole encoder learns the noise of the training images and
 * scores far lower on new ones; the more copies, the closer each full-batch gradient is to the
 * error expected under noise). The check images: one further copy with noise of its own, never
 * trained on; the test images are not used to choose. */
static void adapted_task(const options *o, const task *t, const dfq_net *encoder,
                         const dataset *train, const dataset *test, const int *hidden, int n_hidden,
                         const adapt_plan *plan, adapted *r)
{
    double seconds = 0.0;
    memset(r, 0, sizeof *r);
    /* copies of nothing but the same images would only cost time */
    long copies = o->adapt_noise > 0 && plan->epochs > 0 ? plan->copies : 0;
    size_t n = train->n, dim = t->out_dim, na = n * (size_t)(copies + 1);
    float *xa = noisy_training_images(o, train, o->adapt_noise, na, n, 15);
    /* check images carry noise even when the copies do not: they are never the training images */
    float *xc = noisy_training_images(o, train, o->adapt_noise > 0 ? o->adapt_noise : o->noise, n,
                                      0, 16);
    float *targets = targets_of(t, train), *ta = xalloc(na * dim * sizeof *ta);
    for (size_t i = 0; i < na; i++)
        memcpy(ta + i * dim, targets + (i % n) * dim, dim * sizeof *ta);
    int k = 0;
    for (; k < plan->starts && !(k > 0 && interrupted); k++) {
        adapted c;
        adapted_task_once(o, t, encoder, train, test, xa, ta, na, xc, hidden, n_hidden,
                          plan->epochs, k + 1,
                          dfq_autoencoder_candidate_seed((uint64_t)o->seed + 11, (int)k), &c);
        seconds += c.seconds;
        say("%s: start %d of %ld: %.2f %% on the check images at adapting epoch %ld (training "
            "%.2f %%, test %.2f %%)", t->name, k + 1, plan->starts, 100 * c.rate_check,
            c.best_epoch, 100 * c.rate_train, 100 * c.rate);
        if (k == 0 || c.rate_check > r->rate_check) {
            adapted_free(r);
            *r = c;
            r->kept = k;
        } else {
            adapted_free(&c);
        }
    }
    r->candidates = k;
    r->seconds = seconds;
    r->copies = copies;
    dfq_free(targets);
    dfq_free(xa);
    dfq_free(xc);
    dfq_free(ta);
}

/* ---- criteria b and d -------------------------------------------------------------------- */

typedef struct criteria {
    const char *space;
    dfq_featspace_robustness rob;
    dfq_featspace_topology top;
    double *centroids; /* [P.n][dim] */
    size_t dim;
} criteria;

/* codes [n][dim] of the robustness set (pos[n]) -> both figures. */
static void criteria_of(criteria *c, const char *space, const float *codes, size_t dim,
                        const dataset *robust)
{
    c->space = space;
    c->dim = dim;
    check(dfq_featspace_robustness_of(codes, robust->n, dim, robust->pos, P.n, P.neighbours, &c->rob),
          "robustness");
    c->centroids = xalloc(P.n * dim * sizeof *c->centroids);
    check(dfq_featspace_centroids(codes, robust->n, dim, robust->pos, P.n, c->centroids, NULL),
          "centroids");
    double *states = xalloc(P.n * 2 * sizeof *states);
    for (size_t p = 0; p < P.n; p++) {
        dfq_state s = position_state(p);
        states[2 * p] = s.x;
        states[2 * p + 1] = s.y;
    }
    check(dfq_featspace_topology_of(c->centroids, P.n, dim, states, P.neighbours, &c->top), "topology");
    dfq_free(states);
}

/* ---- pictures ---------------------------------------------------------------------------- */

static void scatter2(const char *file, const float *codes, size_t stride, const int *cls, size_t n,
                     int tiles, const char *title, const char *xl, const char *yl)
{
    double *x = xalloc(n * sizeof *x), *y = xalloc(n * sizeof *y);
    for (size_t i = 0; i < n; i++) {
        x[i] = codes[i * stride];
        y[i] = codes[i * stride + 1];
    }
    dfq_plot_opts po = {.title = title, .xlabel = xl, .ylabel = yl};
    check(dfq_plot_scatter(path_of(file), x, y, cls, n, tiles, tiles, &po), file);
    dfq_free(x);
    dfq_free(y);
}

/* The grid of the free cells' centres mapped into the feature space (Fig. 9's topology
 * plots): the centroid codes of the positions nearest to each cell centre, joined to the
 * cells left, right, above and below, over the test codes coloured by tile. */
static void topology_plot(const char *file, const float *codes, size_t n, const int *tile,
                          const double *centroids, const char *title)
{
    double *x = xalloc(n * sizeof *x), *y = xalloc(n * sizeof *y);
    for (size_t i = 0; i < n; i++) {
        x[i] = codes[2 * i];
        y[i] = codes[2 * i + 1];
    }
    dfq_plot_opts po = {.title = title, .xlabel = "feature 1", .ylabel = "feature 2"};
    dfq_plot_figure *fig = NULL;
    check(dfq_plot_draw_scatter(&fig, x, y, tile, n, TILES, TILES, &po), file);
    /* The node of cell (i, j): the position at its centre pixel. */
    double nx[TILES][TILES], ny[TILES][TILES];
    int has[TILES][TILES];
    for (int j = 0; j < TILES; j++)
        for (int i = 0; i < TILES; i++) {
            has[j][i] = 0;
            int px = i * PPM + PPM / 2, py = j * PPM + PPM / 2;
            for (size_t p = 0; p < P.n; p++)
                if (P.px[p] == px && P.py[p] == py && isfinite(centroids[2 * p])) {
                    has[j][i] = 1;
                    nx[j][i] = centroids[2 * p];
                    ny[j][i] = centroids[2 * p + 1];
                }
        }
    dfq_plot_color ink = {20, 20, 20};
    for (int j = 0; j < TILES; j++)
        for (int i = 0; i < TILES; i++) {
            if (!has[j][i])
                continue;
            if (i + 1 < TILES && has[j][i + 1])
                dfq_plot_figure_segment(fig, nx[j][i], ny[j][i], nx[j][i + 1], ny[j][i + 1], 2.0, ink);
            if (j + 1 < TILES && has[j + 1][i])
                dfq_plot_figure_segment(fig, nx[j][i], ny[j][i], nx[j + 1][i], ny[j + 1][i], 2.0, ink);
        }
    for (int j = 0; j < TILES; j++)
        for (int i = 0; i < TILES; i++)
            if (has[j][i])
                dfq_plot_figure_marker(fig, nx[j][i], ny[j][i], DFQ_PLOT_CIRCLE, 6, ink);
    check(dfq_plot_figure_write(fig, path_of(file)), file);
    dfq_plot_figure_destroy(fig);
    dfq_free(x);
    dfq_free(y);
}

/* Rows of Fig. 6 a-b: noisy test image, after pre-training, after fine-tuning, noise-free. */
static void reconstruction_picture(const char *file, const dataset *test, const ae_result *r,
                                   const dfq_net *ae)
{
    float x3[3 * NPIX];
    for (int k = 0; k < 3; k++)
        memcpy(x3 + k * NPIX, test->x + fig6_index[k] * NPIX, NPIX * sizeof(float));
    float *y3 = forward(ae, ae->n_layers, x3, 3, 1);
    int cols = r->pre_recon ? 4 : 3;
    float *grid = xalloc(3 * (size_t)cols * NPIX * sizeof *grid);
    for (int k = 0; k < 3; k++) {
        float *row = grid + (size_t)k * (size_t)cols * NPIX;
        int c = 0;
        memcpy(row + (size_t)c++ * NPIX, x3 + k * NPIX, NPIX * sizeof(float));
        if (r->pre_recon)
            memcpy(row + (size_t)c++ * NPIX, r->pre_recon + k * NPIX, NPIX * sizeof(float));
        memcpy(row + (size_t)c++ * NPIX, y3 + k * NPIX, NPIX * sizeof(float));
        memcpy(row + (size_t)c * NPIX, test->clean + fig6_index[k] * NPIX, NPIX * sizeof(float));
    }
    check(dfq_plot_image_grid(path_of(file), grid, 3 * (size_t)cols, SIDE, SIDE, (size_t)cols, 6, 6, 128),
          file);
    dfq_free(grid);
    dfq_free(y3);
}

/* ---- the report -------------------------------------------------------------------------- */

static int parse_list(const char *v, long *out, int max, long lo, long hi)
{
    if (!strcmp(v, "none"))
        return 0;
    int n = 0;
    char buf[256];
    snprintf(buf, sizeof buf, "%s", v);
    for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
        if (n == max || dfq_cli_long(tok, lo, hi, &out[n]))
            return -1;
        n++;
    }
    return n;
}

static double load_average(void)
{
    double l = NAN;
    FILE *f = fopen("/proc/loadavg", "r");
    if (f) {
        if (fscanf(f, "%lf", &l) != 1)
            l = NAN;
        fclose(f);
    }
    return l;
}

static const char *verdict(int ok)
{
    return ok ? "reached" : "**short**";
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-evaluate");
    options o = {.out = "evaluate-report", .model = NULL, .topology = "lange2010", .n_train = 3100,
                 .n_test = 3100, .seed = 1, .threads = 0, .noise = 0.1, .pretrain_epochs = 100,
                 .pretrain_local = 30, .finetune_epochs = 800, .eval_every = 50, .candidates = 3,
                 .delta0 = 0.1, .finetune_delta0 = 1e-3,
                 .delta_max = 50, .finetune_delta_max = 1e-3, .variant = DFQ_IRPROP_MINUS,
                 .snapshots = {0, 50, 200, 500, 800}, .n_snapshots = 5, .task_epochs = 3000,
                 .head_epochs = 1000, .adapt_epochs = 1500, .adapt_delta0 = 1e-3, .adapt_delta_max = 1e-2,
                 .adapt_copies = 15, .row_adapt_copies = 3, .value_adapt_epochs = 250,
                 .adapt_noise = -1, .adapt_starts = 2,
                 .rows = {1550, 775, 310}, .n_rows = 3, .row_finetune_epochs = -1, .row_candidates = 1,
                 .robust_samples = 10, .cloud_samples = 300, .noise_free_epochs = -1};
    int snapshots_given = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        if (!v || strncmp(a, "--", 2)) {
            fprintf(stderr, PROGRAM ": unknown option or missing value: %s (try --help)\n", a);
            return 2;
        }
        i++;
        long *lp = NULL;
        long lo = 0, hi = 100000000;
        double *dp = NULL;
        if (!strcmp(a, "--out"))
            o.out = v;
        else if (!strcmp(a, "--model"))
            o.model = v;
        else if (!strcmp(a, "--topology"))
            o.topology = v;
        else if (!strcmp(a, "--train"))
            lp = &o.n_train, lo = 10;
        else if (!strcmp(a, "--test"))
            lp = &o.n_test, lo = 10;
        else if (!strcmp(a, "--seed"))
            lp = &o.seed, hi = 2147483647L;
        else if (!strcmp(a, "--threads"))
            lp = &o.threads, hi = 256;
        else if (!strcmp(a, "--pretrain-epochs"))
            lp = &o.pretrain_epochs;
        else if (!strcmp(a, "--finetune-epochs"))
            lp = &o.finetune_epochs;
        else if (!strcmp(a, "--eval-every"))
            lp = &o.eval_every, lo = 1;
        else if (!strcmp(a, "--pretrain-epochs-local"))
            lp = &o.pretrain_local, lo = -1;
        else if (!strcmp(a, "--candidates"))
            lp = &o.candidates, lo = 1, hi = MAX_CANDIDATES;
        else if (!strcmp(a, "--task-epochs"))
            lp = &o.task_epochs, lo = 1;
        else if (!strcmp(a, "--head-epochs"))
            lp = &o.head_epochs;
        else if (!strcmp(a, "--adapt-epochs"))
            lp = &o.adapt_epochs;
        else if (!strcmp(a, "--adapt-starts"))
            lp = &o.adapt_starts, lo = 1, hi = MAX_CANDIDATES;
        else if (!strcmp(a, "--adapt-noise-copies"))
            lp = &o.adapt_copies, hi = 64;
        else if (!strcmp(a, "--row-candidates"))
            lp = &o.row_candidates, lo = 1, hi = MAX_CANDIDATES;
        else if (!strcmp(a, "--row-adapt-copies"))
            lp = &o.row_adapt_copies, hi = 64;
        else if (!strcmp(a, "--value-adapt-epochs"))
            lp = &o.value_adapt_epochs;
        else if (!strcmp(a, "--row-finetune-epochs"))
            lp = &o.row_finetune_epochs;
        else if (!strcmp(a, "--robust-samples"))
            lp = &o.robust_samples, lo = 2, hi = 1000;
        else if (!strcmp(a, "--cloud-samples"))
            lp = &o.cloud_samples, lo = 1, hi = 100000;
        else if (!strcmp(a, "--noise-free-epochs"))
            lp = &o.noise_free_epochs;
        else if (!strcmp(a, "--noise"))
            dp = &o.noise;
        else if (!strcmp(a, "--delta0"))
            dp = &o.delta0;
        else if (!strcmp(a, "--finetune-delta0"))
            dp = &o.finetune_delta0;
        else if (!strcmp(a, "--adapt-delta0"))
            dp = &o.adapt_delta0;
        else if (!strcmp(a, "--adapt-delta-max"))
            dp = &o.adapt_delta_max;
        else if (!strcmp(a, "--adapt-noise"))
            dp = &o.adapt_noise;
        else if (!strcmp(a, "--delta-max"))
            dp = &o.delta_max;
        else if (!strcmp(a, "--finetune-delta-max"))
            dp = &o.finetune_delta_max;
        else if (!strcmp(a, "--rprop")) {
            static const char *names[] = {"rprop+", "rprop-", "irprop+", "irprop-"};
            static const int variants[] = {DFQ_RPROP_PLUS, DFQ_RPROP_MINUS, DFQ_IRPROP_PLUS,
                                           DFQ_IRPROP_MINUS};
            int found = -1;
            for (int k = 0; k < 4; k++)
                if (!strcmp(v, names[k]))
                    found = k;
            if (found < 0)
                return dfq_cli_bad(PROGRAM, a, v);
            o.variant = variants[found];
        }
        else if (!strcmp(a, "--snapshots")) {
            if ((o.n_snapshots = parse_list(v, o.snapshots, MAX_SNAPSHOTS, 0, 100000000)) < 0)
                return dfq_cli_bad(PROGRAM, a, v);
            snapshots_given = 1;
        } else if (!strcmp(a, "--rows")) {
            if ((o.n_rows = parse_list(v, o.rows, MAX_ROWS, 10, 100000000)) < 0)
                return dfq_cli_bad(PROGRAM, a, v);
        } else {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
        if (lp && dfq_cli_long(v, lo, hi, lp))
            return dfq_cli_bad(PROGRAM, a, v);
        if (dp && dfq_cli_double(v, dp == &o.noise || dp == &o.adapt_noise ? 0.0 : 1e-9, 1000.0, dp))
            return dfq_cli_bad(PROGRAM, a, v);
    }
    if (!snapshots_given) { /* the default list ends at the last epoch */
        int n = 0;
        while (n < o.n_snapshots && o.snapshots[n] < o.finetune_epochs)
            n++;
        o.snapshots[n++] = o.finetune_epochs;
        o.n_snapshots = n;
    }
    for (int k = 1; k < o.n_snapshots; k++)
        if (o.snapshots[k] <= o.snapshots[k - 1]) {
            fprintf(stderr, PROGRAM ": --snapshots must be increasing\n");
            return 2;
        }
    if (o.delta0 > o.delta_max || o.finetune_delta0 > o.finetune_delta_max ||
        o.adapt_delta0 > o.adapt_delta_max) {
        fprintf(stderr, PROGRAM ": an initial RProp step exceeds its largest step (--delta-max)\n");
        return 2;
    }
    if (o.row_finetune_epochs < 0)
        o.row_finetune_epochs = o.finetune_epochs;
    if (o.adapt_noise < 0)
        o.adapt_noise = o.noise;
    if (o.noise_free_epochs < 0)
        o.noise_free_epochs = o.finetune_epochs;
    int threads = (int)o.threads;

    t_start = dfq_train_clock();
    double load0 = load_average();
    dfq_cli_catch_interrupts(&interrupted);
    snprintf(out_dir, sizeof out_dir, "%s", o.out);
    mkdir(out_dir, 0755);
    md = fopen(path_of("summary.md.tmp"), "w");
    if (!md) {
        fprintf(stderr, PROGRAM ": cannot write into %s\n", out_dir);
        return 1;
    }
    positions_init();
    dfq_tasknet_tile_centres(TILES, TILES, tile_centres);
    dfq_tasknet_value_levels(value_levels);

    /* ---- data ---- */
    dfq_rng base;
    dfq_rng_seed(&base, (uint64_t)o.seed);
    dfq_rng rng_train = dfq_rng_split(&base, 10), rng_test = dfq_rng_split(&base, 11);
    dfq_rng rng_robust = dfq_rng_split(&base, 12), rng_cloud = dfq_rng_split(&base, 13);
    dfq_rng rng_rows = dfq_rng_split(&base, 14);
    dataset train, test;
    dataset_perfect(&train, (size_t)o.n_train, o.noise, &rng_train);
    dataset_perfect(&test, (size_t)o.n_test, o.noise, &rng_test);
    /* Fig. 6's three test images: agent in three different parts of the maze. */
    {
        const double want[3][2] = {{0.7, 5.3}, {3.5, 0.5}, {5.3, 3.7}};
        for (int k = 0; k < 3; k++) {
            double best = INFINITY;
            for (size_t i = 0; i < test.n; i++) {
                dfq_state s = position_state((size_t)test.pos[i]);
                double d = hypot(s.x - want[k][0], s.y - want[k][1]);
                if (d < best) {
                    best = d;
                    fig6_index[k] = i;
                }
            }
        }
    }
    say("data: %zu training and %zu test images (perfect sampling over %zu positions, noise %.3g)",
        train.n, test.n, P.n, o.noise);

    mdf("# Evaluation of a learned feature space: the paper's section V\n\n");
    mdf("Written by `" PROGRAM "`");
    for (int i = 1; i < argc; i++)
        mdf(" %s", argv[i]);
    mdf(". Lange & Riedmiller (2010), section V, reproduced on the grid world of docs/world.md.\n\n");
    mdf("Data: perfect sampling, %zu training and %zu test images of %d x %d pixels, noise "
        "sigma = %g, 8-bit as on the wire; image i shows the agent at free position i mod %zu "
        "(pixel centres); the test images are new noise draws. Seed %ld.\n\n",
        train.n, test.n, SIDE, SIDE, o.noise, P.n, o.seed);

    /* ---- the autoencoder ---- */
    ae_result main_ae;
    memset(&main_ae, 0, sizeof main_ae);
    FILE *progress_csv = open_csv("finetune.csv",
                                  "stage,stage_name,epoch,train_error_per_image,test_error_per_image,elapsed_s,candidate");
    tracker tr = {.o = &o, .name = "autoencoder", .csv = progress_csv, .last_print = -1e9,
                  .best_test = INFINITY, .best_epoch = -1};
    if (o.model) {
        check(dfq_model_load_net(o.model, NULL, &main_ae.ae), o.model);
        if (main_ae.ae->n_layers < 2 || main_ae.ae->n_layers % 2 || dfq_net_inputs(main_ae.ae) != NPIX ||
            dfq_net_outputs(main_ae.ae) != NPIX || dfq_net_units(main_ae.ae, main_ae.ae->n_layers / 2) != 2) {
            fprintf(stderr, PROGRAM ": %s is not an autoencoder of 900 pixels with a 2-D code\n", o.model);
            return 1;
        }
        main_ae.re_pre_noisy = main_ae.re_pre_clean = NAN;
        main_ae.re_noisy = re_of(main_ae.ae, test.x, NULL, test.n, threads);
        main_ae.re_clean = re_of(main_ae.ae, test.x, test.clean, test.n, threads);
        main_ae.re_train = re_of(main_ae.ae, train.x, NULL, train.n, threads);
        check(dfq_autoencoder_encoder(&main_ae.encoder, main_ae.ae), "encoder");
        tr.snap_codes[0] = forward(main_ae.encoder, main_ae.encoder->n_layers, test.x, test.n, threads);
        tr.snap_epoch[0] = -1;
        tr.snap_next = 1;
        say("model %s: test error %.3f per image", o.model, main_ae.re_noisy);
    } else {
        train_ae_best(&o, "autoencoder", &train, &test, o.finetune_epochs, o.candidates, &tr, &main_ae,
                      (uint64_t)o.seed);
        check(dfq_model_save_net(main_ae.ae, path_of("autoencoder.dfq")), "model file");
    }
    fclose(progress_csv);
    dfq_net *enc = main_ae.encoder;
    int half = enc->n_layers;
    size_t weights = 0;
    for (int l = 0; l < main_ae.ae->n_layers; l++)
        weights += main_ae.ae->layers[l].n_weights;

    float *ztrain = forward(enc, half, train.x, train.n, threads);
    float *ztest = forward(enc, half, test.x, test.n, threads);
    reconstruction_picture("fig6ab_reconstructions.png", &test, &main_ae, main_ae.ae);
    {
        FILE *f = open_csv("codes_test.csv", "x,y,tile,optimal_steps,feature1,feature2");
        for (size_t i = 0; i < test.n; i++) {
            dfq_state s = position_state((size_t)test.pos[i]);
            fprintf(f, "%.2f,%.2f,%d,%d,%.6f,%.6f\n", s.x, s.y, test.tile[i], test.value[i],
                    ztest[2 * i], ztest[2 * i + 1]);
        }
        fclose(f);
    }
    char fig5_list[1024] = "";
    for (int k = 0; k < o.n_snapshots || (o.model && k < 1); k++) {
        if (!tr.snap_codes[k])
            continue;
        char file[64], title[128];
        if (tr.snap_epoch[k] < 0) {
            snprintf(file, sizeof file, "fig5_model.png");
            snprintf(title, sizeof title, "Test images in the feature space of %s", o.model);
        } else {
            snprintf(file, sizeof file, "fig5_epoch_%04ld.png", tr.snap_epoch[k]);
            snprintf(title, sizeof title, "Test images in the feature space, fine-tuning epoch %ld",
                     tr.snap_epoch[k]);
        }
        scatter2(file, tr.snap_codes[k], 2, test.tile, test.n, TILES, title, "feature 1", "feature 2");
        size_t len = strlen(fig5_list);
        snprintf(fig5_list + len, sizeof fig5_list - len, "%s![%s](%s)", len ? " " : "", file, file);
    }

    if (tr.curve_n > 1) { /* the fine-tuning curve */
        size_t n = tr.curve_n, m = 0;
        double *ex = xalloc(n * sizeof *ex), *ey = xalloc(n * sizeof *ey);
        double *tx = xalloc(n * sizeof *tx), *ty = xalloc(n * sizeof *ty);
        for (size_t i = 0; i < n; i++) {
            ex[i] = tr.curve[3 * i], ey[i] = tr.curve[3 * i + 1];
            if (isfinite(tr.curve[3 * i + 2]))
                tx[m] = tr.curve[3 * i], ty[m++] = tr.curve[3 * i + 2];
        }
        dfq_plot_series ser[2] = {
            {.x = ex, .y = ey, .n = n, .label = "training images", .color = dfq_plot_palette(0)},
            {.x = tx, .y = ty, .n = m, .label = "test images", .color = dfq_plot_palette(1), .markers = 1}};
        dfq_plot_refline ref = {PAPER_RE_FINAL, "paper: 7.3 on the test images", {120, 120, 120}};
        dfq_plot_opts po = {.title = "Reconstruction error per image during fine-tuning",
                            .xlabel = "fine-tuning epoch", .ylabel = "sum of squares per image"};
        check(dfq_plot_lines(path_of("fig_finetune.png"), ser, 2, &ref, 1, &po), "fig_finetune.png");
        dfq_free(ex), dfq_free(ey), dfq_free(tx), dfq_free(ty);
    }

    /* ---- PCA ---- */
    say("PCA (OpenCV) of the training images");
    float *ptrain = xalloc(train.n * PCA_MAX * sizeof *ptrain), *ptest = xalloc(test.n * PCA_MAX * sizeof *ptest);
    double explained[PCA_MAX];
    if (dfq_evaluate_pca(train.x, train.n, NPIX, test.x, test.n, PCA_MAX, ptrain, ptest, explained)) {
        fprintf(stderr, PROGRAM ": PCA failed\n");
        return 1;
    }
    scatter2("fig7_pca.png", ptest, PCA_MAX, test.tile, test.n, TILES,
             "Test images on the first two principal components", "PC 1", "PC 2");

    /* ---- classification on fixed features (Table I, CR fixed) ---- */
    say("task nets on fixed features");
    const int h25[2] = {25, 25}, h3[1] = {3}, h17[2] = {17, 17}, h12[1] = {12};
    double cr_fixed_train = 0;
    double cr_fixed = fixed_task(&o, &TASK_TILES, ztrain, ztest, 2, &train, &test, h25, 2, &cr_fixed_train);
    say("classification 2-25-25-2 on fixed features: %.2f %% (train %.2f %%)", 100 * cr_fixed,
        100 * cr_fixed_train);
    static const int pca_n[3] = {2, 4, 10};
    double pca_rate[3], pca_rate_train[3];
    for (int k = 0; k < 3; k++) {
        size_t d = (size_t)pca_n[k];
        float *a = xalloc(train.n * d * sizeof *a), *b = xalloc(test.n * d * sizeof *b);
        for (size_t i = 0; i < train.n; i++)
            memcpy(a + i * d, ptrain + i * PCA_MAX, d * sizeof *a);
        for (size_t i = 0; i < test.n; i++)
            memcpy(b + i * d, ptest + i * PCA_MAX, d * sizeof *b);
        pca_rate[k] = fixed_task(&o, &TASK_TILES, a, b, d, &train, &test, h25, 2, &pca_rate_train[k]);
        say("classification on %d principal components: %.2f %%", pca_n[k], 100 * pca_rate[k]);
        dfq_free(a);
        dfq_free(b);
    }
    double value_fixed_train = 0;
    double value_fixed = fixed_task(&o, &TASK_VALUE, ztrain, ztest, 2, &train, &test, h17, 2,
                                    &value_fixed_train);
    say("optimal value 2-17-17-1 on fixed features: %.2f %%", 100 * value_fixed);

    /* ---- adapted encoders (§V-E, §V-F) ---- */
    say("classification with the encoder adapted (task net 2-3-2)");
    adapted ad_cls, ad_val;
    adapt_plan cls_plan = {o.adapt_epochs, o.adapt_copies, o.adapt_starts};
    adapt_plan value_plan = {o.value_adapt_epochs, o.adapt_copies, 1};
    adapt_plan row_plan = {o.adapt_epochs, o.row_adapt_copies, 1};
    adapt_csv = open_csv("adapt.csv", "task,training_images,start,epoch,train_error,check_rate");
    adapted_task(&o, &TASK_TILES, enc, &train, &test, h3, 1, &cls_plan, &ad_cls);
    say("adapted classification: %.2f %% (task layers alone %.2f %%), %.0f s", 100 * ad_cls.rate,
        100 * ad_cls.rate_head, ad_cls.seconds);
    say("optimal value with the encoder adapted (task net 2-12-1)");
    adapted_task(&o, &TASK_VALUE, enc, &train, &test, h12, 1, &value_plan, &ad_val);
    say("adapted value: %.2f %% (task layers alone %.2f %%), %.0f s", 100 * ad_val.rate,
        100 * ad_val.rate_head, ad_val.seconds);
    float *zcls = forward(ad_cls.net, half, test.x, test.n, threads);
    float *zval = forward(ad_val.net, half, test.x, test.n, threads);
    scatter2("fig8_class_before.png", ztest, 2, test.tile, test.n, TILES,
             "Feature space before adapting (test images by tile)", "feature 1", "feature 2");
    scatter2("fig8_class_after.png", zcls, 2, test.tile, test.n, TILES,
             "Encoder adapted to the 6x6 classification (test images by tile)", "feature 1", "feature 2");
    scatter2("fig10_value_before.png", ztest, 2, test.value, test.n, 0,
             "Feature space before adapting (class k: optimal value -k)", "feature 1", "feature 2");
    scatter2("fig10_value_after.png", zval, 2, test.value, test.n, 0,
             "Encoder adapted to the optimal values (class k: value -k)", "feature 1", "feature 2");
    miss_stats cls_misses, val_misses;
    {
        /* every test image through both adapted nets: where the misses are */
        float *ycls = forward(ad_cls.net, ad_cls.net->n_layers, test.x, test.n, threads);
        float *yval = forward(ad_val.net, ad_val.net->n_layers, test.x, test.n, threads);
        int *ncls = xalloc(test.n * sizeof *ncls), *nval = xalloc(test.n * sizeof *nval);
        check(dfq_tasknet_nearest(ycls, test.n, 2, TASK_TILES.centres, TASK_TILES.n_centres, ncls),
              "nearest tile");
        check(dfq_tasknet_nearest(yval, test.n, 1, TASK_VALUE.centres, TASK_VALUE.n_centres, nval),
              "nearest value");
        FILE *f = open_csv("adapted_test.csv", "x,y,tile,optimal_steps,class_feature1,class_feature2,"
                                               "class_output1,class_output2,class_nearest,"
                                               "value_feature1,value_feature2,value_output,value_nearest");
        for (size_t i = 0; i < test.n; i++) {
            dfq_state s = position_state((size_t)test.pos[i]);
            fprintf(f, "%.2f,%.2f,%d,%d,%.6f,%.6f,%.6f,%.6f,%d,%.6f,%.6f,%.6f,%d\n", s.x, s.y,
                    test.tile[i], test.value[i], zcls[2 * i], zcls[2 * i + 1], ycls[2 * i],
                    ycls[2 * i + 1], ncls[i], zval[2 * i], zval[2 * i + 1], yval[i], nval[i]);
        }
        fclose(f);
        miss_stats_of(ncls, test.tile, test.pos, test.n, P.n, &cls_misses);
        miss_stats_of(nval, test.value, test.pos, test.n, P.n, &val_misses);
        dfq_free(ncls);
        dfq_free(nval);
        dfq_free(ycls);
        dfq_free(yval);
    }

    /* ---- noise-free encoder (Fig. 6c) and criteria b, d ---- */
    dataset robust, cloud;
    {
        size_t m = (size_t)o.robust_samples;
        int *pos = xalloc(P.n * m * sizeof *pos);
        for (size_t i = 0; i < P.n * m; i++)
            pos[i] = (int)(i % P.n);
        dataset_make(&robust, P.n * m, pos, o.noise, &rng_robust);
        dfq_free(pos);
        /* Fig. 6c: four neighbouring positions, the 2 x 2 pixels around the centre of cell (2, 3). */
        size_t c = (size_t)o.cloud_samples;
        pos = xalloc(4 * c * sizeof *pos);
        int four[4] = {-1, -1, -1, -1};
        for (size_t p = 0; p < P.n; p++)
            for (int k = 0; k < 4; k++)
                if (P.px[p] == 12 + k % 2 && P.py[p] == 17 + k / 2)
                    four[k] = (int)p;
        for (size_t i = 0; i < 4 * c; i++)
            pos[i] = four[i % 4];
        dataset_make(&cloud, 4 * c, pos, o.noise, &rng_cloud);
        for (size_t i = 0; i < cloud.n; i++)
            cloud.tile[i] = (int)(i % 4); /* the class of the picture: which of the four */
        dfq_free(pos);
    }
    ae_result nf;
    memset(&nf, 0, sizeof nf);
    int have_nf = o.noise_free_epochs > 0 && !o.model;
    if (have_nf) {
        say("autoencoder on noise-free images only (Fig. 6c)");
        dataset clean_train;
        dfq_rng unused = rng_train;
        dataset_perfect(&clean_train, P.n, 0.0, &unused);
        train_ae(&o, "noise-free autoencoder", &clean_train, &test, o.noise_free_epochs, NULL, &nf, (uint64_t)o.seed + 3);
        dataset_free(&clean_train);
    }
    float *zrob = forward(enc, half, robust.x, robust.n, threads);
    float *zcloud = forward(enc, half, cloud.x, cloud.n, threads);
    scatter2("fig6c_noisy_encoder.png", zcloud, 2, cloud.tile, cloud.n, 0,
             "Noisy images of 4 neighbouring positions, encoder trained on noisy images",
             "feature 1", "feature 2");
    criteria crit[6];
    int n_crit = 0;
    criteria_of(&crit[n_crit++], "DL (trained on noisy images)", zrob, 2, &robust);
    if (have_nf) {
        float *zc = forward(nf.encoder, half, cloud.x, cloud.n, threads);
        scatter2("fig6c_noise_free_encoder.png", zc, 2, cloud.tile, cloud.n, 0,
                 "Noisy images of 4 neighbouring positions, encoder trained on noise-free images",
                 "feature 1", "feature 2");
        dfq_free(zc);
        float *zr = forward(nf.encoder, half, robust.x, robust.n, threads);
        criteria_of(&crit[n_crit++], "DL trained on noise-free images only", zr, 2, &robust);
        dfq_free(zr);
    }
    {
        float *zr = forward(ad_cls.net, half, robust.x, robust.n, threads);
        criteria_of(&crit[n_crit++], "DL adapted to the 6x6 classification", zr, 2, &robust);
        topology_plot("fig9_topology_before.png", ztest, test.n, test.tile, crit[0].centroids,
                      "Grid of cell centres in the feature space before adapting");
        topology_plot("fig9_topology_after.png", zcls, test.n, test.tile, crit[n_crit - 1].centroids,
                      "Grid of cell centres after adapting to the classification");
        dfq_free(zr);
        zr = forward(ad_val.net, half, robust.x, robust.n, threads);
        criteria_of(&crit[n_crit++], "DL adapted to the optimal values", zr, 2, &robust);
        dfq_free(zr);
    }
    {
        float *pr = xalloc(train.n * 2 * sizeof *pr), *pq = xalloc(robust.n * 2 * sizeof *pq);
        double ex2[2];
        if (dfq_evaluate_pca(train.x, train.n, NPIX, robust.x, robust.n, 2, pr, pq, ex2)) {
            fprintf(stderr, PROGRAM ": PCA failed\n");
            return 1;
        }
        criteria_of(&crit[n_crit++], "PCA (first 2 components)", pq, 2, &robust);
        dfq_free(pr);
        dfq_free(pq);
    }
    /* ---- further rows of Table I ---- */
    typedef struct row {
        long n;
        const char *sampling;
        double re, cr_fixed, cr_adapted;
    } row;
    row rows[MAX_ROWS + 1];
    int n_rows = 0;
    rows[n_rows++] = (row){(long)train.n, "perfect", main_ae.re_noisy, cr_fixed, ad_cls.rate};
    for (int k = 0; k < o.n_rows && !interrupted; k++) {
        long n = o.rows[k];
        int perfect = n >= 1550;
        say("Table I row: %ld training images (%s sampling)", n, perfect ? "perfect" : "random");
        dataset sub;
        if (perfect)
            dataset_perfect(&sub, (size_t)n, o.noise, &rng_rows);
        else
            dataset_random(&sub, (size_t)n, o.noise, &rng_rows);
        ae_result ra;
        char name[64];
        snprintf(name, sizeof name, "autoencoder %ld", n);
        train_ae_best(&o, name, &sub, &test, o.row_finetune_epochs, o.row_candidates, NULL, &ra,
                      (uint64_t)o.seed + 100 + (uint64_t)k);
        float *za = forward(ra.encoder, half, sub.x, sub.n, threads);
        float *zb = forward(ra.encoder, half, test.x, test.n, threads);
        double crf = fixed_task(&o, &TASK_TILES, za, zb, 2, &sub, &test, h25, 2, NULL);
        adapted ar;
        adapted_task(&o, &TASK_TILES, ra.encoder, &sub, &test, h3, 1, &row_plan, &ar);
        say("row %ld: test error %.3f, fixed %.2f %%, adapted %.2f %%", n, ra.re_noisy, 100 * crf,
            100 * ar.rate);
        rows[n_rows++] = (row){n, perfect ? "perfect" : "random", ra.re_noisy, crf, ar.rate};
        adapted_free(&ar);
        dfq_free(za);
        dfq_free(zb);
        ae_result_free(&ra);
        dataset_free(&sub);
    }

    fclose(adapt_csv);
    adapt_csv = NULL;
    int have_adapt_plot = ad_cls.check_n > 0 || ad_val.check_n > 0;
    if (have_adapt_plot) { /* the check rates while adapting, the kept start of each net */
        const adapted *a[2] = {&ad_cls, &ad_val};
        const char *label[2] = {"6x6 classification, 2-3-2", "optimal value, 2-12-1"};
        dfq_plot_series ser[2];
        double *xs[2] = {NULL, NULL}, *ys[2] = {NULL, NULL};
        int n_ser = 0;
        for (int k = 0; k < 2; k++) {
            size_t n = a[k]->check_n;
            if (!n)
                continue;
            xs[k] = xalloc(n * sizeof *xs[k]);
            ys[k] = xalloc(n * sizeof *ys[k]);
            for (size_t i = 0; i < n; i++)
                xs[k][i] = a[k]->check_curve[2 * i], ys[k][i] = 100 * a[k]->check_curve[2 * i + 1];
            ser[n_ser++] = (dfq_plot_series){.x = xs[k], .y = ys[k], .n = n, .label = label[k],
                                             .color = dfq_plot_palette(k), .markers = 1};
        }
        dfq_plot_refline ref = {100 * PAPER_CR_ADAPTED, "paper: 99.46 % / 99.45 % on test images",
                                {120, 120, 120}};
        dfq_plot_opts po = {.title = "Rate on the check images while adapting the encoder",
                            .xlabel = "adapting epoch", .ylabel = "correct (%)"};
        check(dfq_plot_lines(path_of("fig_adapt.png"), ser, n_ser, &ref, 1, &po), "fig_adapt.png");
        for (int k = 0; k < 2; k++)
            dfq_free(xs[k]), dfq_free(ys[k]);
    }

    /* ---- CSV files ---- */
    {
        FILE *f = open_csv("reconstruction.csv", "stage,target,test_error_per_image,paper");
        fprintf(f, "pre-training,noisy image,%.4f,%.1f\n", main_ae.re_pre_noisy, PAPER_RE_PRETRAIN);
        fprintf(f, "pre-training,noise-free image,%.4f,\n", main_ae.re_pre_clean);
        fprintf(f, "fine-tuning,noisy image,%.4f,%.1f\n", main_ae.re_noisy, PAPER_RE_FINAL);
        fprintf(f, "fine-tuning,noise-free image,%.4f,\n", main_ae.re_clean);
        fclose(f);
        f = open_csv("table1.csv", "samples,sampling,test_error_per_image,cr_fixed,cr_adapted");
        for (int k = 0; k < n_rows; k++)
            fprintf(f, "%ld,%s,%.4f,%.4f,%.4f\n", rows[k].n, rows[k].sampling, rows[k].re,
                    rows[k].cr_fixed, rows[k].cr_adapted);
        for (int k = 0; k < 3; k++)
            fprintf(f, "PCA %d,perfect,,%.4f,\n", pca_n[k], pca_rate[k]);
        fclose(f);
        f = open_csv("pca.csv", "component,explained_variance,cumulative");
        double cum = 0;
        for (int k = 0; k < PCA_MAX; k++) {
            cum += explained[k];
            fprintf(f, "%d,%.6f,%.6f\n", k + 1, explained[k], cum);
        }
        fclose(f);
        f = open_csv("tasks.csv", "task,features,net,train_rate,test_rate,paper");
        fprintf(f, "6x6 tiles,DL fixed,2-25-25-2,%.4f,%.4f,%.4f\n", cr_fixed_train, cr_fixed, PAPER_CR_FIXED);
        for (int k = 0; k < 3; k++)
            fprintf(f, "6x6 tiles,PCA %d,%d-25-25-2,%.4f,%.4f,\n", pca_n[k], pca_n[k], pca_rate_train[k],
                    pca_rate[k]);
        fprintf(f, "6x6 tiles,DL adapted,2-3-2,%.4f,%.4f,%.4f\n", ad_cls.rate_train, ad_cls.rate,
                PAPER_CR_ADAPTED);
        fprintf(f, "optimal value,DL fixed,2-17-17-1,%.4f,%.4f,%.4f\n", value_fixed_train, value_fixed,
                PAPER_VALUE_FIXED);
        fprintf(f, "optimal value,DL adapted,2-12-1,%.4f,%.4f,%.4f\n", ad_val.rate_train, ad_val.rate,
                PAPER_VALUE_ADAPTED);
        fclose(f);
        f = open_csv("criteria.csv", "feature_space,robustness_ratio,identification_under_noise,"
                                     "mean_spread,mean_neighbour_distance,knn_preservation,"
                                     "knn_chance,rank_correlation");
        for (int k = 0; k < n_crit; k++)
            fprintf(f, "%s,%.4f,%.4f,%.6f,%.6f,%.4f,%.4f,%.4f\n", crit[k].space, crit[k].rob.ratio,
                    crit[k].rob.identification, crit[k].rob.spread, crit[k].rob.neighbour_distance,
                    crit[k].top.knn_preservation, crit[k].top.chance, crit[k].top.rank_correlation);
        fclose(f);
    }

    /* ---- summary.md ---- */
    char b1[32], b2[32], b3[32];
    double elapsed = dfq_train_clock() - t_start;
    int re_ok = main_ae.re_noisy <= PAPER_RE_FINAL, fixed_ok = cr_fixed >= PAPER_CR_FIXED;
    int adapt_ok = ad_cls.rate >= PAPER_CR_ADAPTED, vf_ok = value_fixed >= PAPER_VALUE_FIXED;
    int va_ok = ad_val.rate >= PAPER_VALUE_ADAPTED;
    int pca_ok = pca_rate[0] < cr_fixed && pca_rate[1] < cr_fixed;
    mdf("## Main table\n\n| quantity (paper section) | ours | paper | |\n| --- | --- | --- | --- |\n");
    mdf("| reconstruction error per test image after pre-training (V-A) | %.2f | %.0f | %s |\n",
        main_ae.re_pre_noisy, PAPER_RE_PRETRAIN,
        isnan(main_ae.re_pre_noisy) ? "not trained here" : verdict(main_ae.re_pre_noisy <= PAPER_RE_PRETRAIN));
    mdf("| reconstruction error per test image after fine-tuning (V-A) | %.2f | %.1f | %s |\n",
        main_ae.re_noisy, PAPER_RE_FINAL, verdict(re_ok));
    mdf("| ... the same against the noise-free images | %.2f | – | |\n", main_ae.re_clean);
    mdf("| 6x6 classification, task net 2-25-25-2 on fixed features (V-C) | %s | %s | %s |\n",
        pct(cr_fixed, b1), pct(PAPER_CR_FIXED, b2), verdict(fixed_ok));
    for (int k = 0; k < 3; k++)
        mdf("| ... the same on the first %d principal components (V-D) | %s | %s than DL | %s |\n",
            pca_n[k], pct(pca_rate[k], b1), k < 2 ? "worse" : "better",
            k < 2 ? (pca_rate[k] < cr_fixed ? "worse, as in the paper" : "**not worse**")
                  : (pca_rate[k] > cr_fixed ? "better, as in the paper" : "not better than our DL"));
    mdf("| variance explained by the first two principal components (V-D) | %s | 6 %% | |\n",
        pct(explained[0] + explained[1], b1));
    mdf("| 6x6 classification, encoder adapted, task net 2-3-2 (V-E) | %s | %s | %s |\n",
        pct(ad_cls.rate, b1), pct(PAPER_CR_ADAPTED, b2), verdict(adapt_ok));
    mdf("| optimal value, fixed encoder, task net 2-17-17-1 (V-F) | %s | %s | %s |\n",
        pct(value_fixed, b1), pct(PAPER_VALUE_FIXED, b2), verdict(vf_ok));
    mdf("| optimal value, encoder adapted, task net 2-12-1 (V-F) | %s | %s | %s |\n",
        pct(ad_val.rate, b1), pct(PAPER_VALUE_ADAPTED, b2), verdict(va_ok));
    mdf("| robustness: noise spread / neighbour distance (criterion b) | %.3f | – | below 1: narrow clusters |\n",
        crit[0].rob.ratio);
    mdf("| identification under noise: nearest to own position's centroid (b) | %s | – | |\n",
        pct(crit[0].rob.identification, b1));
    mdf("| topology: grid neighbours among nearest codes (criterion d) | %s | – | chance %s |\n",
        pct(crit[0].top.knn_preservation, b1), pct(crit[0].top.chance, b2));
    mdf("| topology: rank correlation of distances, world vs features (d) | %.3f | – | |\n\n",
        crit[0].top.rank_correlation);

    mdf("Rates are on the %zu test images; a classification is correct when the output is "
        "closer to the centre of the correct tile than to the centre of any other of the 36 tiles; "
        "a value is correct when the output is closer to the correct optimal value than to any "
        "other of 0, -1, ..., -10. Targets are scaled into [0.1, 0.9] for the sigmoid outputs "
        "(coordinate c -> 0.1 + 0.8 c / 6, value v -> 0.1 + 0.8 (-v) / 10). Inputs of task nets on "
        "fixed features (codes or principal components) are standardised with the training "
        "set's mean and standard deviation.\n\n", test.n);

    mdf("## Reconstruction (V-A)\n\n");
    mdf("Autoencoder `%s`: %d layers, %zu weights + %zu biases = %zu connections (encoder %zu); "
        "receptive fields as in dfq_layer.h (corner-aligned, clipped windows; the paper's "
        "\"more than 350 000\" counts unclipped windows).\n\n",
        o.model ? o.model : o.topology, main_ae.ae->n_layers, weights, main_ae.ae->n_params - weights,
        main_ae.ae->n_params, enc->n_params);
    if (!o.model)
        mdf("Training: %ld RProp (iRprop-) epochs per pair of receptive-field or convolution layers "
            "and %ld per dense pair, initial step %g (%.0f s), then %ld fine-tuning epochs of the "
            "whole net with initial step %g (%.0f s); full batch of %zu images. Error per image = "
            "sum of squares over the 900 pixels. Curve: finetune.csv.\n\n",
            o.pretrain_local >= 0 ? o.pretrain_local : o.pretrain_epochs, o.pretrain_epochs, o.delta0,
            main_ae.pretrain_s, main_ae.epochs_done, o.finetune_delta0, main_ae.finetune_s, train.n);
    if (!o.model && main_ae.candidates > 1) {
        mdf("%d candidates trained so, each from other initial weights; kept: candidate %d, the "
            "lowest training error (the test error is reported, not used to choose):\n\n"
            "| candidate | training error | test error |\n| --- | --- | --- |\n",
            main_ae.candidates, main_ae.kept + 1);
        for (int k = 0; k < main_ae.candidates; k++)
            mdf("| %d%s | %.3f | %.3f |\n", k + 1, k == main_ae.kept ? " (kept)" : "",
                main_ae.cand_train[k], main_ae.cand_test[k]);
        mdf("\n");
    }
    mdf("| test error per image | against the noisy image | against the noise-free image |\n"
        "| --- | --- | --- |\n| after pre-training | %.3f (paper 17) | %.3f |\n"
        "| after fine-tuning | %.3f (paper 7.3) | %.3f |\n\n",
        main_ae.re_pre_noisy, main_ae.re_pre_clean, main_ae.re_noisy, main_ae.re_clean);
    if (isfinite(tr.best_test))
        mdf("The test error was measured every %ld epochs; its lowest value was %.3f at epoch %ld.\n\n"
            "![fine-tuning curve](fig_finetune.png)\n\n", o.eval_every, tr.best_test, tr.best_epoch);
    mdf("Training-set error after fine-tuning: %.3f. The noise alone costs about 4 per image "
        "against the noisy image (clipped N(0, 0.01) on 900 pixels), so no reconstruction can "
        "score much below it.\n\n", main_ae.re_train);
    mdf("Fig. 6 a-b (rows: three test images; columns: noisy observation, %sreconstruction after "
        "fine-tuning, noise-free image):\n\n![Fig. 6 a-b](fig6ab_reconstructions.png)\n\n",
        main_ae.pre_recon ? "reconstruction after pre-training, " : "");

    mdf("## The feature space as it unfolds (V-B, Fig. 5)\n\nTest images in the 2-D feature "
        "space, marked by the tile of the 6 x 6 tiling they fall in (key beside each plot), at "
        "fine-tuning epochs");
    for (int k = 0; k < o.n_snapshots; k++)
        if (tr.snap_codes[k])
            mdf(" %ld", tr.snap_epoch[k]);
    mdf(" (0: after pre-training):\n\n%s\n\n", fig5_list);

    mdf("## Classification on fixed features and PCA (V-C, V-D, Table I)\n\n");
    mdf("| features | samples | sampling | test RE | CR fixed | CR adapted |\n"
        "| --- | --- | --- | --- | --- | --- |\n");
    for (int k = 0; k < n_rows; k++)
        mdf("| DL | %ld | %s | %.2f | %s | %s |\n", rows[k].n, rows[k].sampling, rows[k].re,
            pct(rows[k].cr_fixed, b1), pct(rows[k].cr_adapted, b2));
    for (int k = 0; k < 3; k++)
        mdf("| PCA %d | %zu | perfect | – | %s | – |\n", pca_n[k], train.n, pct(pca_rate[k], b1));
    mdf("\nThe paper's Table I: DL with 3100 samples 80.10 %% fixed, 99.46 %% adapted; its adapted "
        "column over its DL rows reads 40.86 %%, 80.87 %%, 91.59 %%, 99.46 %% (the sample counts of "
        "its smaller rows are not legible in our copy of the text, so ours are our own choice); "
        "PCA 2 and 4 worse than DL, PCA 10 better. Like the paper, rows below 1550 samples draw "
        "positions at random; each row trains an autoencoder of its own on its samples (the best "
        "of %ld candidates by training error; the main row: of %ld) and is tested on the same "
        "%zu test images.\n\n", o.row_candidates, o.candidates, test.n);
    double cum2 = explained[0] + explained[1], cum4 = cum2 + explained[2] + explained[3], cum10 = 0;
    for (int k = 0; k < PCA_MAX; k++)
        cum10 += explained[k];
    mdf("PCA (OpenCV cv::PCA on the %zu training images): the first 2 components explain %s of "
        "the variance (paper: 6 %%), the first 4 %s, the first 10 %s (pca.csv).\n\n"
        "![Fig. 7](fig7_pca.png)\n\n", train.n, pct(cum2, b1), pct(cum4, b2), pct(cum10, b3));

    mdf("## Adapted encoders (V-E, V-F, Figs. 8-10)\n\n");
    char kept_cls[128], kept_val[128], rows_text[160] = "";
    kept_text(&ad_cls, kept_cls, sizeof kept_cls);
    kept_text(&ad_val, kept_val, sizeof kept_val);
    if (o.n_rows > 0)
        snprintf(rows_text, sizeof rows_text, " Table I's further rows adapt with one start and %ld "
                 "noisy copies (--row-adapt-copies) for up to %ld epochs.",
                 o.adapt_noise > 0 ? o.row_adapt_copies : 0L, o.adapt_epochs);
    mdf("A task net with 3 hidden units attached to the encoder (2-3-2): its layers trained alone "
        "for %ld epochs (test rate %s), then the whole net for up to %ld epochs with the error "
        "back-propagated through the encoder, RProp initial step %g, largest %g: %s on the test "
        "images (%s on the training images), %.0f s. While adapting, each training image is "
        "used with %ld copies of it carrying further noise of sigma %g (noise injection: the "
        "whole encoder otherwise learns the noise of the %zu training images). Every %ld "
        "adapting epochs the combined net is rated on the check images, one more copy of the "
        "training images with noise of its own, never trained on, and the weights of the best "
        "check are kept (early stopping); of %d starts of the task layers (--adapt-starts) the "
        "one with the best check is kept (kept here: %s; adapt.csv, the picture below). The "
        "test images are never used to choose.\n\n",
        o.head_epochs, pct(ad_cls.rate_head, b1), o.adapt_epochs, o.adapt_delta0,
        o.adapt_delta_max, pct(ad_cls.rate, b2), pct(ad_cls.rate_train, b3), ad_cls.seconds,
        ad_cls.copies, o.adapt_noise, train.n, o.eval_every, ad_cls.candidates, kept_cls);
    mdf("Optimal state values: fixed encoder with a 2-17-17-1 task net %s (paper 78.65 %%); "
        "encoder adapted with a 2-12-1 task net %s (paper 99.45 %%; its layers alone: %s; up to "
        "%ld adapting epochs with %ld noisy copies, kept: %s; %.0f s).%s\n\n%s",
        pct(value_fixed, b1), pct(ad_val.rate, b2), pct(ad_val.rate_head, b3),
        o.value_adapt_epochs, ad_val.copies, kept_val, ad_val.seconds, rows_text,
        have_adapt_plot ? "The rate on the check images while adapting (the kept start of each "
                          "net):\n\n![adapting](fig_adapt.png)\n\n" : "");
    mdf("Before and after adapting to the classification (test images by tile), and the grid of "
        "the cell centres mapped into the feature space (Fig. 9):\n\n"
        "![Fig. 8 before](fig8_class_before.png) ![Fig. 8 after](fig8_class_after.png)\n\n"
        "![Fig. 9 before](fig9_topology_before.png) ![Fig. 9 after](fig9_topology_after.png)\n\n"
        "Before and after adapting to the optimal values (class k = optimal value -k; the paper's "
        "Fig. 10: the feature space contracts to a band ordered by value):\n\n"
        "![Fig. 10 before](fig10_value_before.png) ![Fig. 10 after](fig10_value_after.png)\n\n");

    mdf("## Robustness and topology (criteria b, d; Fig. 6c)\n\n");
    mdf("Robustness: %ld noisy images of every one of the %zu positions (new noise). For a "
        "position, the spread is the RMS distance of its codes from their centroid and the "
        "neighbour distance the mean distance of its centroid from those of its grid neighbours "
        "(one pixel = 0.2 m away); the figure is the median ratio over positions (below 1: the "
        "cloud under noise is narrower than the step to the next position). Identification: the "
        "fraction of codes closer to their own centroid than to every neighbour's. Topology: "
        "for each position with n grid neighbours, the fraction of its n nearest centroids in "
        "feature space that are grid neighbours (k-NN preservation; chance level beside it), and "
        "the Spearman rank correlation of world distances with feature distances over all pairs "
        "of positions.\n\n", o.robust_samples, P.n);
    mdf("| feature space | spread / neighbour distance | identification under noise | "
        "k-NN preservation (chance) | rank correlation |\n| --- | --- | --- | --- | --- |\n");
    for (int k = 0; k < n_crit; k++)
        mdf("| %s | %.3f | %s | %s (%s) | %.3f |\n", crit[k].space, crit[k].rob.ratio,
            pct(crit[k].rob.identification, b1), pct(crit[k].top.knn_preservation, b2),
            pct(crit[k].top.chance, b3), crit[k].top.rank_correlation);
    mdf("\nFig. 6c: %ld noisy images of each of four neighbouring positions (pixels (12,17), "
        "(13,17), (12,18), (13,18), around the centre of cell (2, 3)), through an encoder "
        "trained only on the %zu noise-free images (left; the paper: fraying, overlapping "
        "clusters spread over a quarter of the feature space) and through the encoder trained on "
        "noisy images (right).\n\n", o.cloud_samples, P.n);
    if (have_nf)
        mdf("Noise-free encoder: test error %.2f per image against the noisy test images.\n\n"
            "![Fig. 6c noise-free encoder](fig6c_noise_free_encoder.png) ", nf.re_noisy);
    mdf("![Fig. 6c noisy encoder](fig6c_noisy_encoder.png)\n\n");

    mdf("## Closing note\n\n");
    int all = re_ok && fixed_ok && adapt_ok && vf_ok && va_ok && pca_ok;
    if (all)
        mdf("Every number of the paper's section V in the main table is reached or beaten.\n\n");
    else {
        mdf("Short of the paper:\n\n");
        if (!re_ok && isfinite(tr.best_test) && tr.best_epoch < main_ae.epochs_done)
            mdf("- reconstruction error %.2f > 7.3. The test error was lowest, %.2f, at fine-tuning "
                "epoch %ld and rose afterwards while the training error kept falling (to %.2f): "
                "the net fits the noise of its %zu training images, and its encoder maps new "
                "noisy images of a position to other codes (robustness ratio %.2f above). "
                "Bounding the RProp step (--finetune-delta-max) slows this overfitting but does "
                "not stop it.\n", main_ae.re_noisy, tr.best_test, tr.best_epoch, main_ae.re_train,
                train.n, crit[0].rob.ratio);
        else if (!re_ok)
            mdf("- reconstruction error %.2f > 7.3 (training error %.2f): the test error was "
                "still falling after %ld fine-tuning epochs (finetune.csv); more epochs would "
                "lower it.\n", main_ae.re_noisy, main_ae.re_train, main_ae.epochs_done);
        if (!fixed_ok)
            mdf("- fixed-feature classification %.2f %% < 80.10 %%: the feature space is folded "
                "(k-NN preservation %.0f %%, rank correlation %.2f; Figs. 5, 9), so tiles overlap, "
                "and noise moves codes across tile borders (identification under noise %.0f %%).\n",
                100 * cr_fixed, 100 * crit[0].top.knn_preservation, crit[0].top.rank_correlation,
                100 * crit[0].rob.identification);
        if (!adapt_ok)
            mdf("- adapted classification %.2f %% < 99.46 %% after up to %ld adapting epochs (%.2f %% "
                "on the training images): %s.\n", 100 * ad_cls.rate, o.adapt_epochs,
                100 * ad_cls.rate_train, adapt_reason(&ad_cls, &cls_misses, train.n, "--adapt-epochs"));
        if (!vf_ok)
            mdf("- fixed-encoder value regression %.2f %% < 78.65 %%, for the same folds.\n",
                100 * value_fixed);
        if (!va_ok)
            mdf("- adapted value regression %.2f %% < 99.45 %% after up to %ld adapting epochs (%.2f %% "
                "on the training images): %s.\n", 100 * ad_val.rate, o.value_adapt_epochs,
                100 * ad_val.rate_train, adapt_reason(&ad_val, &val_misses, train.n, "--value-adapt-epochs"));
        if (!pca_ok)
            mdf("- PCA with 2 or 4 components was not worse than our 2-D features.\n");
        mdf("\nSmall settings (as in the short test) are expected to fall short; the default "
            "settings are the reproduction.\n\n");
    }
    struct rusage ru;
    double cpu = NAN;
    if (!getrusage(RUSAGE_SELF, &ru))
        cpu = (double)ru.ru_utime.tv_sec + 1e-6 * (double)ru.ru_utime.tv_usec +
              (double)ru.ru_stime.tv_sec + 1e-6 * (double)ru.ru_stime.tv_usec;
    mdf("Run time %.0f s wall clock, %.0f s CPU time (all threads), %s; load average %.2f when "
        "it started, %.2f at the end%s.\n", elapsed, cpu,
        threads ? "the given threads" : "one thread per processor", load0, load_average(),
        interrupted ? "; interrupted with Ctrl-C" : "");
    fclose(md);
    if (rename(path_of("summary.md.tmp"), path_of("summary.md"))) {
        fprintf(stderr, PROGRAM ": cannot write %s\n", path_of("summary.md"));
        return 1;
    }
    printf("report written to %s (%.0f s)\n", path_of("summary.md"), elapsed);

    tracker_free(&tr);
    for (int k = 0; k < n_crit; k++)
        dfq_free(crit[k].centroids);
    dfq_free(ztrain);
    dfq_free(ztest);
    dfq_free(zcls);
    dfq_free(zval);
    dfq_free(zrob);
    dfq_free(zcloud);
    dfq_free(ptrain);
    dfq_free(ptest);
    adapted_free(&ad_cls);
    adapted_free(&ad_val);
    ae_result_free(&main_ae);
    ae_result_free(&nf);
    dataset_free(&train);
    dataset_free(&test);
    dataset_free(&robust);
    dataset_free(&cloud);
    return 0;
}
