/* dfq_evaluate.h: the parts of dfq-evaluate (the paper's section V, docs/evaluate.md) and what
 * they share. The computation of each subsection fills a results structure of its own
 * (ev_ae_section for V-A and V-B, ev_fixed_section for V-C, V-D and the fixed value net,
 * ev_adapted_section for V-E and V-F, ev_criteria_section for criteria b and d and Fig. 6c,
 * ev_table1_section for Table I's further rows); the report writer (dfq_evaluate_report.c,
 * dfq_evaluate_figures.c) renders them as summary.md, CSV files and pictures.
 *
 * Errors: every function that can fail prints one line "dfq-evaluate: WHAT: REASON" on stderr
 * and returns 1 (the exit status of a failure); 0 is success. Nothing here exits. */
#ifndef DFQ_EVALUATE_H
#define DFQ_EVALUATE_H

#include <signal.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "dfq_autoencoder.h"
#include "dfq_featspace.h"
#include "dfq_net.h"
#include "dfq_options.h"
#include "dfq_tasknet.h"
#include "dfq_train.h"
#include "dfq_world.h"

#define EV_PROGRAM "dfq-evaluate"
#define EV_SIDE DFQ_WORLD_IMAGE_SIDE
#define EV_NPIX ((size_t)EV_SIDE * EV_SIDE)
#define EV_PPM DFQ_WORLD_PIXELS_PER_METRE
#define EV_TILES 6
#define EV_LIST_MAX 8 /* numbers in a list option (--snapshots, --rows) */
#define EV_MAX_ROWS EV_LIST_MAX
#define EV_MAX_SNAPSHOTS EV_LIST_MAX
#define EV_MAX_CANDIDATES 16
#define EV_PCA_MAX 10
#define EV_MAX_CRITERIA 6

/* The paper's numbers (the paper's section V; docs/world.md). */
#define PAPER_RE_PRETRAIN 17.0
#define PAPER_RE_FINAL 7.3
#define PAPER_CR_FIXED 0.8010
#define PAPER_CR_ADAPTED 0.9946
#define PAPER_VALUE_FIXED 0.7865
#define PAPER_VALUE_ADAPTED 0.9945
#define PAPER_PCA2_VARIANCE 0.06

/* ---- options (dfq_evaluate_options.c) ---------------------------------------------------- */

/* A list of numbers on the command line ("0,50,200"; "none": empty). */
typedef struct ev_list {
    long v[EV_LIST_MAX];
    int n;
} ev_list;

typedef struct ev_options {
    const char *out, *model, *topology;
    long n_train, n_test, seed, threads;
    double noise;
    dfq_autoencoder_config ae; /* epochs, RProp (its threads: from `threads` when training) */
    long eval_every, candidates;
    ev_list snapshots; /* fine-tuning epochs of Fig. 5 */
    long task_epochs, head_epochs, adapt_epochs;
    double adapt_delta0, adapt_delta_max;
    long value_adapt_epochs; /* adapt_epochs of the 2-12-1 value net */
    long adapt_copies;       /* noisy copies of each training image while adapting */
    long row_adapt_copies;   /* the same for Table I's further rows */
    long adapt_starts;       /* of the main encoder's 2-3-2 task layers */
    double adapt_noise;      /* their added noise; -1: as --noise */
    ev_list rows; /* training-set sizes of Table I's further rows */
    long row_finetune_epochs; /* -1: as main */
    long row_candidates;      /* autoencoders per further Table I row */
    long robust_samples, cloud_samples;
    long noise_free_epochs;   /* -1: as main */
} ev_options;

/* Parses argv into *o (defaults first). 0: run; -1: --help was printed (exit 0); 2: a usage
 * error was printed (exit 2). The strings a --config file gave live in *parsed:
 * dfq_opts_free(parsed) after the last use of *o, on every path. */
int ev_options_parse(ev_options *o, dfq_opts *parsed, int argc, char **argv);

/* ---- the run: what every part shares (dfq_evaluate_data.c) ------------------------------- */

/* The free agent positions: pixels (px, py), py from the bottom, whose centre lies in a free
 * cell, bottom row first, left to right (dfq-dataset's numbering). */
typedef struct ev_positions {
    size_t n;
    int px[EV_NPIX], py[EV_NPIX];
    int neighbours[EV_NPIX * 4];
} ev_positions;

/* A task of a task net: its outputs and the centres an output is rated by. */
typedef struct ev_task {
    const char *name;
    size_t out_dim; /* 2: tile centres; 1: value */
    const float *centres;
    size_t n_centres;
} ev_task;

typedef struct ev_run {
    const ev_options *o;
    ev_positions P;
    float tile_centres[EV_TILES * EV_TILES * 2];
    float value_levels[DFQ_TASKNET_VALUE_LEVELS];
    ev_task tiles, value; /* "6x6 tiles", "optimal value" */
    size_t fig6_index[3]; /* the test images of Fig. 6 a-b */
    double t_start;       /* dfq_train_clock() at the start */
    volatile sig_atomic_t interrupted; /* SIGINT/SIGTERM: stop training, still report */
    FILE *adapt_csv;      /* adapt.csv's rows, in memory (open_memstream) */
    char *adapt_text;
    size_t adapt_len;
} ev_run;

/* Positions, centres and tasks, the adapt.csv buffer. 0 or 1 (message printed). */
int ev_run_init(ev_run *run, const ev_options *o);
void ev_run_free(ev_run *run);

/* Progress on stdout: "[   12.3 s] TEXT". */
void ev_say(const ev_run *run, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Prints "dfq-evaluate: WHAT: dfq_strerror(rc)" and returns 1. */
int ev_fail(int rc, const char *what);
/* dfq_alloc of bytes (at least 1); NULL after printing "out of memory". */
void *ev_alloc(size_t bytes);
dfq_state ev_position_state(const ev_run *run, size_t p);

/* ---- data (dfq_evaluate_data.c) ---------------------------------------------------------- */

typedef struct ev_dataset {
    size_t n;
    float *x;     /* [n][NPIX] noisy (8-bit quantised, as on the wire) */
    float *clean; /* [n][NPIX] noise-free */
    int *pos;     /* [n] position index */
    int *tile;    /* [n] class of the 6 x 6 tiling */
    int *value;   /* [n] optimal steps of the cell (0 .. 10) */
} ev_dataset;

/* Images of the positions pos[0 .. n-1] with noise sigma from rng. */
int ev_dataset_make(const ev_run *run, ev_dataset *d, size_t n, const int *pos, double sigma,
                    dfq_rng *rng);
/* Image i of position i mod P.n; positions drawn at random. */
int ev_dataset_perfect(const ev_run *run, ev_dataset *d, size_t n, double sigma, dfq_rng *rng);
int ev_dataset_random(const ev_run *run, ev_dataset *d, size_t n, double sigma, dfq_rng *rng);
void ev_dataset_free(ev_dataset *d);
/* x [NPIX] as the wire carries it: noise sigma added (sigma > 0), clipped, 8-bit quantised. */
void ev_wire_image(float *x, double sigma, dfq_rng *rng);
/* total images [total][NPIX]: image k is training image k mod n, with noise sigma as on the
 * wire when k >= n_plain, from stream `stream` of the seed. NULL on failure (printed). */
float *ev_noisy_training_images(const ev_run *run, const ev_dataset *train, double sigma,
                                size_t total, size_t n_plain, uint64_t stream);
/* The labels of a task on a data set, and its targets [n][out_dim] (new; NULL on failure). */
const int *ev_labels_of(const ev_task *t, const ev_dataset *d);
float *ev_targets_of(const ev_run *run, const ev_task *t, const ev_dataset *d);
/* codes [n][outputs of the first `layers` layers of net] of images x [n][inputs]: *out new. */
int ev_forward(const dfq_net *net, int layers, const float *x, size_t n, int threads, float **out);

/* ---- the autoencoder, V-A and V-B (dfq_evaluate_ae.c) ------------------------------------ */

/* One row of finetune.csv (every candidate's pre-training and fine-tuning epochs). */
typedef struct ev_progress_row {
    int stage, candidate;
    const char *stage_name; /* a literal of lib/ */
    long epoch;
    double error, test_error, elapsed;
} ev_progress_row;

/* Fine-tuning as it went: the curve, the Fig. 5 snapshots, the lowest test error. */
typedef struct ev_finetune_track {
    float *snap_codes[EV_MAX_SNAPSHOTS]; /* [test n][2] at snap_epoch[k] (-1: a loaded model) */
    long snap_epoch[EV_MAX_SNAPSHOTS];
    int snap_next;
    long epochs_done;
    double *curve; /* [capacity][3]: epoch, train error, test error (NaN: not measured) */
    size_t curve_n, curve_cap;
    double best_test; /* lowest test error seen during fine-tuning, and its epoch */
    long best_epoch;
} ev_finetune_track;

typedef struct ev_ae_result {
    dfq_net *ae, *encoder;
    double re_pre_noisy, re_pre_clean, re_noisy, re_clean, re_train;
    double pretrain_s, finetune_s;
    long epochs_done;
    float *pre_recon; /* [3][NPIX] reconstructions of the Fig. 6 images after pre-training */
    int candidates, kept; /* autoencoders trained from different initial weights; 0-based kept */
    double cand_train[EV_MAX_CANDIDATES], cand_test[EV_MAX_CANDIDATES]; /* their final errors */
} ev_ae_result;

/* V-A and V-B: the main autoencoder, trained or loaded, and its codes. */
typedef struct ev_ae_section {
    ev_ae_result ae;
    ev_finetune_track track;
    ev_progress_row *progress; /* finetune.csv */
    size_t progress_n, progress_cap;
    size_t weights;      /* weights of the autoencoder (without biases) */
    float *ztrain, *ztest; /* codes [n][2] of the training and test images */
    float *recon;        /* [3][NPIX] the Fig. 6 images after fine-tuning */
} ev_ae_section;

/* Before the report folder is made: with --model reads the model into s->ae.ae and checks it
 * is an autoencoder of 900 pixels with a 2-D code (1 if not, printed), else checks --topology
 * (dfq_autoencoder_topology_check: 2 if bad). 0 on success; s is new either way. */
int ev_ae_open(ev_run *run, ev_ae_section *s);
/* Trains (or with --model rates the one ev_ae_open read) the main autoencoder on train, rated
 * on test. */
int ev_ae_main(ev_run *run, const ev_dataset *train, const ev_dataset *test, ev_ae_section *s);
/* Trains `candidates` autoencoders, keeping the lowest training error, without tracking. */
int ev_ae_train_best(ev_run *run, const char *name, const ev_dataset *train,
                     const ev_dataset *test, long finetune, long candidates, ev_ae_result *r,
                     uint64_t seed);
/* One autoencoder, untracked (the noise-free encoder of Fig. 6c). */
int ev_ae_train_one(ev_run *run, const char *name, const ev_dataset *train,
                    const ev_dataset *test, long finetune, ev_ae_result *r, uint64_t seed);
void ev_ae_result_free(ev_ae_result *r);
/* The reconstructions [3][NPIX] of Fig. 6's three test images through ae: *out new. */
int ev_fig6_reconstructions(const ev_run *run, const dfq_net *ae, const ev_dataset *test,
                            float **out);
/* A progress line at most every 10 s, after the last epoch and when interrupted; returns
 * whether the training is to stop (interrupted). */
int ev_progress_print(const ev_run *run, const char *name, double *last_print,
                      const dfq_train_progress *p);
void ev_ae_section_free(ev_ae_section *s);

/* ---- task nets, V-C to V-F (dfq_evaluate_tasks.c) ---------------------------------------- */

/* A task net on fixed features ftrain [n_train][dim], ftest [n_test][dim] (standardised with
 * the training set's moments): *rate_test, and *rate_train when not NULL. */
int ev_fixed_task(const ev_run *run, const ev_task *t, const float *ftrain, const float *ftest,
                  size_t dim, const ev_dataset *train, const ev_dataset *test, const int *hidden,
                  int n_hidden, double *rate_test, double *rate_train);

typedef struct ev_adapted {
    double rate_head, rate, rate_train; /* test rate before adapting (head only), after; train */
    double rate_check;                  /* on the check images */
    long best_epoch;                    /* the adapting epoch whose weights were kept; 0: none */
    long stopped_epoch;                 /* where a perfect check ended adapting; 0: at the cap */
    long copies;                        /* noisy copies of each training image while adapting */
    dfq_net *net;                       /* the combined net after adapting */
    double *check_curve;                /* [check_n][2]: adapting epoch, rate on the check images */
    size_t check_n;
    double seconds;                     /* all starts */
    int candidates, kept;               /* task layers from different initial weights; 0-based */
    int starts_planned;                 /* candidates <= it: a perfect check ends the starts */
} ev_adapted;

/* How one encoder is adapted to one task: adapting epochs, noisy copies of each training image
 * in the adapting set, starts of the task layers. */
typedef struct ev_adapt_plan {
    long epochs, copies, starts;
} ev_adapt_plan;

int ev_adapted_task(ev_run *run, const ev_task *t, const dfq_net *encoder,
                    const ev_dataset *train, const ev_dataset *test, const int *hidden,
                    int n_hidden, const ev_adapt_plan *plan, ev_adapted *r);
void ev_adapted_free(ev_adapted *a);

/* The test images an adapted net misses: all of them, and those of positions with two or more
 * test images, every one of them missed (a misplaced position rather than noise). */
typedef struct ev_miss_stats {
    size_t misses, positions, position_images;
} ev_miss_stats;

/* V-C, V-D and the fixed value net: task nets on fixed features, the principal components. */
typedef struct ev_fixed_section {
    double explained[EV_PCA_MAX]; /* variance explained by each principal component */
    float *ptrain, *ptest;        /* [n][PCA_MAX] principal components */
    double cr_fixed, cr_fixed_train;
    double pca_rate[3], pca_rate_train[3]; /* on EV_PCA_COMPONENTS[k] components */
    double value_fixed, value_fixed_train;
} ev_fixed_section;

extern const int EV_PCA_COMPONENTS[3]; /* 2, 4, 10 */

int ev_fixed_compute(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                     const ev_ae_section *ae, ev_fixed_section *s);
void ev_fixed_section_free(ev_fixed_section *s);

/* V-E, V-F: the encoder adapted to the classification and to the values. */
typedef struct ev_adapted_section {
    ev_adapted cls, val;
    float *zcls, *zval; /* test codes [n][2] of the adapted encoders */
    float *ycls, *yval; /* test outputs [n][2], [n][1] */
    int *ncls, *nval;   /* nearest class of each test output */
    ev_miss_stats cls_misses, val_misses;
    int enc_layers;     /* the encoder's layers in the combined nets */
} ev_adapted_section;

int ev_adapted_compute(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                       const dfq_net *encoder, ev_adapted_section *s);
void ev_adapted_section_free(ev_adapted_section *s);

/* Why an adapted encoder falls short, for the closing note (static text). */
const char *ev_adapt_reason(const ev_adapted *a, const ev_miss_stats *m, size_t n_train,
                            const char *epochs_option);

/* ---- criteria b and d, Fig. 6c (dfq_evaluate_criteria.c) --------------------------------- */

typedef struct ev_criteria {
    const char *space;
    dfq_featspace_robustness rob;
    dfq_featspace_topology top;
    double *centroids; /* [P.n][dim] */
    size_t dim;
} ev_criteria;

typedef struct ev_criteria_section {
    ev_dataset robust, cloud;
    ev_ae_result nf; /* the encoder trained on noise-free images only (have_nf) */
    int have_nf;
    float *zcloud, *zcloud_nf; /* cloud codes [n][2] through both encoders */
    ev_criteria crit[EV_MAX_CRITERIA];
    int n_crit;
    int adapted_cls; /* index in crit of the encoder adapted to the classification */
} ev_criteria_section;

/* rng_train: the training set's stream (the noise-free images use a copy of it). */
int ev_criteria_compute(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                        const dfq_net *encoder, const ev_adapted_section *ad,
                        dfq_rng rng_train, dfq_rng *rng_robust, dfq_rng *rng_cloud,
                        ev_criteria_section *s);
void ev_criteria_section_free(ev_criteria_section *s);

/* ---- Table I (dfq_evaluate_tasks.c) ------------------------------------------------------- */

typedef struct ev_table_row {
    long n;
    const char *sampling;
    double re, cr_fixed, cr_adapted;
} ev_table_row;

typedef struct ev_table1_section {
    ev_table_row rows[EV_MAX_ROWS + 1];
    int n_rows;
} ev_table1_section;

/* The main row from the sections, then every further row of --rows. */
int ev_table1_compute(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                      const ev_ae_section *ae,
                      const ev_fixed_section *fx, const ev_adapted_section *ad,
                      dfq_rng *rng_rows, ev_table1_section *s);

/* ---- the report (dfq_evaluate_report.c, dfq_evaluate_figures.c) -------------------------- */

typedef struct ev_results {
    ev_dataset train, test;
    ev_ae_section ae;
    ev_fixed_section fixed;
    ev_adapted_section adapted;
    ev_criteria_section criteria;
    ev_table1_section table1;
    double elapsed, cpu, load0, load1; /* seconds, seconds, load averages */
} ev_results;

/* "DIR/NAME" in buf. */
const char *ev_path(const ev_run *run, const char *name, char *buf, size_t size);
/* Fig. 5's snapshot k: 1 and its file name and title, or 0 when there is none. */
int ev_fig5_name(const ev_run *run, const ev_ae_section *s, int k, char *file, size_t fsize,
                 char *title, size_t tsize);
/* How many snapshots to look at (the snapshots asked for; a loaded model's one). */
int ev_fig5_count(const ev_run *run);
/* Every picture of the report. */
int ev_figures_write(const ev_run *run, const ev_results *r);
/* Every CSV file, then summary.md (each written whole to NAME.tmp and renamed). */
int ev_report_write(ev_run *run, int argc, char **argv, const ev_results *r);

#endif
