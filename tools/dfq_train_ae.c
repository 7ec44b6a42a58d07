/* dfq_train_ae.c: dfq-train-ae, trains a deep autoencoder (lange2010 by default) on the
 * observations of an LCM log: layer-wise pre-training then fine-tuning with RProp, progress
 * on stdout, the model file written atomically, and optionally a report folder with the
 * per-epoch errors (CSV) and test images beside their reconstructions (PNG), and optionally
 * the codes of every training and test image beside its true state (CSV). */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_autoencoder_options.h"
#include "dfq_cli.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_model.h"
#include "dfq_obslog.h"
#include "dfq_options.h"
#include "dfq_png.h"
#include "dfq_rundir.h"
#include "dfq_train_meter.h"

#define PROGRAM "dfq-train-ae"

static volatile sig_atomic_t interrupted;

typedef struct train_options {
    const char *data, *test, *topology, *out, *report, *codes;
    long train_count, seed;
    dfq_autoencoder_config ae;
} train_options;

#define S train_options
static const dfq_opt data_table[] = {
    DFQ_OPT_STRING_ENTRY(S, data, "data", "LOG", "observations to train on (required)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, train_count, "train-count", 0, 100000000, "N",
                      "train on the first N images of LOG (0: all); the rest\n"
                      "are the test set unless --test is given (N must leave one)"),
    DFQ_OPT_STRING_ENTRY(S, test, "test", "LOG", "test observations (default: the rest of --data)"),
    DFQ_OPT_STRING_ENTRY(S, topology, "topology", "T", "'lange2010' or e.g. '30x30,r9:22x22,50,2'"),
};

/* (the autoencoder's options between these: tools/common/dfq_autoencoder_options.c) */
static const dfq_opt run_table[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_INT, S, ae.threads, "threads", 0, 256, "N",
                      "worker threads (0: one per processor)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, seed, "seed", 0, 2147483647.0, "S", "initial weights"),
    DFQ_OPT_STRING_ENTRY(S, out, "out", "FILE",
                         "model file to write (checked writable before training; one\n"
                         "that holds anything is refused)"),
    DFQ_OPT_STRING_ENTRY(S, report, "report-dir", "DIR",
                         "also write DIR/progress.csv and DIR/reconstructions.png\n"
                         "(refused if DIR holds them from an earlier run)"),
    DFQ_OPT_STRING_ENTRY(S, codes, "codes", "FILE",
                         "also write the codes of every training and test image\n"
                         "with its true state (CSV: set,observation,z1,z2,x,y)"),
};
#undef S

typedef struct progress_state {
    FILE *csv;
    dfq_train_meter meter; /* a line a second, at each stage's start and end */
} progress_state;

static int on_progress(void *user, const dfq_train_progress *p)
{
    progress_state *s = user;
    if (s->csv)
        fprintf(s->csv, "%d,%s,%ld,%.6f,%.3f\n", p->stage, p->stage_name, p->epoch, p->error, p->elapsed);
    char line[256];
    if (dfq_train_meter_line(&s->meter, p, p->stage != s->meter.stage || interrupted, line, sizeof line)) {
        printf("%s\n", line);
        fflush(stdout);
    }
    return interrupted;
}

static float *to_floats(const uint8_t *pixels, size_t n)
{
    float *x = dfq_alloc(n * sizeof *x);
    if (x)
        for (size_t i = 0; i < n; i++)
            x[i] = (float)pixels[i] / 255.0f;
    return x;
}

/* Rows of [image | reconstruction] for the first `shown` images, each scaled 4x. */
static int write_reconstructions(const char *path, dfq_net *ae, const float *x, size_t count,
                                 int w, int h)
{
    size_t shown = count < 8 ? count : 8, n = (size_t)w * (size_t)h;
    const int scale = 4, gap = 4;
    int cols = 2, W = cols * w * scale + gap, H = (int)shown * (h * scale + gap);
    float *y = dfq_alloc(shown * n * sizeof *y);
    uint8_t *img = dfq_calloc((size_t)W * (size_t)H, 1);
    dfq_engine *engine = NULL;
    int rc = (!y || !img) ? DFQ_ERR_NOMEM : dfq_engine_create(&engine, ae, 1, 0);
    if (!rc)
        rc = dfq_engine_forward(engine, x, shown, ae->n_layers, y);
    if (!rc) {
        memset(img, 40, (size_t)W * (size_t)H);
        for (size_t s = 0; s < shown; s++)
            for (int c = 0; c < cols; c++) {
                const float *src = (c == 0 ? x : y) + s * n;
                for (int py = 0; py < h * scale; py++)
                    for (int px = 0; px < w * scale; px++) {
                        float v = src[(py / scale) * w + px / scale];
                        v = v < 0 ? 0 : (v > 1 ? 1 : v);
                        img[(s * (size_t)(h * scale + gap) + (size_t)py) * (size_t)W +
                            (size_t)(c * (w * scale + gap) + px)] = (uint8_t)(255.0f * v + 0.5f);
                    }
            }
        rc = dfq_png_write(path, img, W, H, 1) ? dfq_error_from_errno(errno) : DFQ_OK;
    }
    dfq_engine_destroy(engine);
    dfq_free(y);
    dfq_free(img);
    return rc;
}

/* The codes of the training images x_train[n_train] and the test images x_test[n_test] (each the
 * net's inputs; true states states_train[n_train][2], states_test[n_test][2]) written to path as
 * CSV rows set,observation,z1,z2,x,y: 0, or 1 with the reason on stderr. */
static int write_codes(const char *path, const dfq_net *ae, const float *x_train, size_t n_train,
                       const double *states_train, const float *x_test, size_t n_test,
                       const double *states_test)
{
    static const char *const set_names[2] = {"train", "test"};
    const float *const x[2] = {x_train, x_test};
    const size_t count[2] = {n_train, n_test};
    const double *const states[2] = {states_train, states_test};
    dfq_net *encoder = NULL;
    dfq_engine *engine = NULL;
    float *z = NULL;
    FILE *f = NULL;
    int rc = dfq_autoencoder_encoder(&encoder, ae);
    if (!rc)
        rc = dfq_engine_create(&engine, encoder, 1, 0);
    if (!rc && !(f = fopen(path, "w")))
        rc = dfq_error_from_errno(errno);
    if (!rc && fprintf(f, "set,observation,z1,z2,x,y\n") < 0)
        rc = DFQ_ERR_IO;
    for (int set = 0; set < 2 && !rc; set++) {
        if (!count[set])
            continue;
        if (!(z = dfq_alloc(2 * count[set] * sizeof *z)))
            rc = DFQ_ERR_NOMEM;
        if (!rc)
            rc = dfq_engine_forward(engine, x[set], count[set], encoder->n_layers, z);
        for (size_t i = 0; i < count[set] && !rc; i++)
            if (fprintf(f, "%s,%zu,%.7g,%.7g,%.9g,%.9g\n", set_names[set], i, (double)z[2 * i],
                        (double)z[2 * i + 1], states[set][2 * i], states[set][2 * i + 1]) < 0)
                rc = DFQ_ERR_IO;
        dfq_free(z);
        z = NULL;
    }
    if (f && fclose(f) && !rc)
        rc = dfq_error_from_errno(errno);
    dfq_engine_destroy(engine);
    dfq_net_destroy(encoder);
    if (rc)
        return dfq_rundir_fail(PROGRAM, "cannot write", path, rc);
    printf("codes written to %s\n", path);
    return 0;
}

/* A new autoencoder of the topology from seed, its size printed: 0, 2 for a bad topology, 1. */
static int create_autoencoder(const char *topology, long seed, dfq_net **out)
{
    dfq_net *ae = NULL, *encoder = NULL;
    int rc = dfq_autoencoder_create(&ae, topology, (uint64_t)seed);
    if (rc) {
        fprintf(stderr, PROGRAM ": bad --topology '%s': %s\n", topology, dfq_strerror(rc));
        return 2;
    }
    if ((rc = dfq_autoencoder_encoder(&encoder, ae)) != DFQ_OK) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        dfq_net_destroy(ae);
        return 1;
    }
    size_t weights = 0;
    for (int l = 0; l < ae->n_layers; l++)
        weights += ae->layers[l].n_weights;
    printf("topology %s: %d layers, %zu weights + %zu biases = %zu connections; encoder %zu\n",
           topology, ae->n_layers, weights, ae->n_params - weights, ae->n_params, encoder->n_params);
    dfq_net_destroy(encoder);
    *out = ae;
    return 0;
}

/* The train errors, seconds and (with a stopping rule) the epochs run of a training. */
static void print_training(const dfq_autoencoder_report *r, const dfq_autoencoder_config *cfg)
{
    printf("%strain error per image: %.4f after pre-training (%.1f s), %.4f after fine-tuning (%.1f s",
           interrupted ? "(interrupted) " : "", r->pretrain_error, r->pretrain_seconds, r->final_error,
           r->finetune_seconds);
    if (r->finetune_epochs_run > 0)
        printf(", %.3f s per epoch", r->finetune_seconds / (double)r->finetune_epochs_run);
    printf(")\n");
    if (cfg->pretrain_stop.rel > 0 || cfg->finetune_stop.rel > 0)
        printf("epochs: %ld of pre-training (%d pairs converged), %ld of %ld of fine-tuning (%s)\n",
               r->pretrain_epochs_run, r->pretrain_converged, r->finetune_epochs_run, cfg->finetune_epochs,
               r->finetune_end == DFQ_TRAIN_END_CONVERGED ? "converged"
               : r->finetune_end == DFQ_TRAIN_END_CALLBACK ? "interrupted"
                                                            : "all ran");
}

/* Trains the autoencoder of o on its logs and writes the model (and report): 0, or 1 or 2
 * with the reason on stderr. */
static int train(train_options *o)
{
    const char *data = o->data, *test = o->test, *topology = o->topology, *out = o->out,
               *report = o->report;
    const long train_count = o->train_count, seed = o->seed;
    dfq_autoencoder_config cfg = o->ae;
    static const char *const report_files[] = {"progress.csv", "reconstructions.png", NULL};
    int rc = dfq_rundir_refuse_existing(PROGRAM, out, "choose another --out or remove it");
    if (rc)
        return rc;
    if (dfq_rundir_check_writable(PROGRAM, out))
        return 1;
    if (o->codes && dfq_rundir_check_writable(PROGRAM, o->codes))
        return 1;
    dfq_net *ae = NULL;
    rc = create_autoencoder(topology, seed, &ae);
    if (!rc && o->codes && dfq_net_units(ae, ae->n_layers / 2) != 2) {
        fprintf(stderr, PROGRAM ": --codes writes 2-D codes (z1, z2); %s has %zu\n", topology,
                dfq_net_units(ae, ae->n_layers / 2));
        rc = 2;
    }
    /* the report folder last: a usage error above leaves nothing made */
    if (!rc && report)
        rc = dfq_rundir_create(PROGRAM, report, report_files);
    if (rc) {
        dfq_net_destroy(ae);
        return rc;
    }

    dfq_obslog train_log, test_log;
    memset(&test_log, 0, sizeof test_log);
    if (dfq_obslog_read_whole(PROGRAM, data, NULL, &train_log)) {
        dfq_net_destroy(ae);
        return 1;
    }
    size_t n = (size_t)train_log.width * (size_t)train_log.height;
    if (n != dfq_net_inputs(ae)) {
        fprintf(stderr, PROGRAM ": %s holds %dx%d images; the topology needs %zu inputs\n", data,
                train_log.width, train_log.height, dfq_net_inputs(ae));
        dfq_obslog_free(&train_log);
        dfq_net_destroy(ae);
        return 1;
    }
    if (train_count > 0 && ((size_t)train_count > train_log.count ||
                            ((size_t)train_count == train_log.count && !test))) {
        fprintf(stderr, PROGRAM ": --train-count %ld but %s holds %zu observations: %s\n", train_count,
                data, train_log.count,
                (size_t)train_count > train_log.count ? "not that many to train on"
                                                      : "none is left to test on (give --test LOG)");
        dfq_obslog_free(&train_log);
        dfq_net_destroy(ae);
        return 1;
    }
    size_t n_train = train_count > 0 ? (size_t)train_count : train_log.count;
    float *x_train = to_floats(train_log.pixels, n_train * n), *x_test = NULL;
    size_t n_test = 0;
    if (test) {
        if (dfq_obslog_read_whole(PROGRAM, test, NULL, &test_log))
            return 1;
        if ((size_t)test_log.width * (size_t)test_log.height != n) {
            fprintf(stderr, PROGRAM ": %s holds %dx%d images, %s %dx%d\n", test, test_log.width,
                    test_log.height, data, train_log.width, train_log.height);
            return 1;
        }
        n_test = test_log.count;
        x_test = to_floats(test_log.pixels, n_test * n);
    } else if (n_train < train_log.count) {
        n_test = train_log.count - n_train;
        x_test = to_floats(train_log.pixels + n_train * n, n_test * n);
    }
    if (!x_train || (n_test && !x_test)) {
        fprintf(stderr, PROGRAM ": out of memory\n");
        return 1;
    }
    printf("training on %zu images of %dx%d from %s (%zu malformed events skipped), testing on %zu\n",
           n_train, train_log.width, train_log.height, data, train_log.malformed, n_test);

    progress_state ps = {.csv = NULL};
    dfq_train_meter_init(&ps.meter, 1.0, 1);
    if (report) {
        char path[4096];
        snprintf(path, sizeof path, "%s/progress.csv", report);
        ps.csv = fopen(path, "w");
        if (!ps.csv) {
            fprintf(stderr, PROGRAM ": cannot write %s: %s\n", path, strerror(errno));
            return 1;
        }
        fprintf(ps.csv, "stage,stage_name,epoch,error_per_image,elapsed_s\n");
    }
    cfg.progress = on_progress;
    cfg.user = &ps;
    dfq_cli_catch_interrupts(&interrupted);

    dfq_autoencoder_report r;
    rc = dfq_autoencoder_train(ae, x_train, n_train, &cfg, &r);
    if (ps.csv)
        fclose(ps.csv);
    if (rc) {
        fprintf(stderr, PROGRAM ": training failed: %s\n", dfq_strerror(rc));
        return 1;
    }
    print_training(&r, &cfg);
    if (n_test) {
        double test_error = 0;
        if (!dfq_autoencoder_error(ae, x_test, NULL, n_test, cfg.threads, &test_error))
            printf("test error per image: %.4f on %zu images\n", test_error, n_test);
    }
    int status = 0;
    if ((rc = dfq_model_save_net(ae, out)))
        status = dfq_rundir_fail(PROGRAM, "cannot write", out, rc);
    else
        printf("model written to %s\n", out);
    if (o->codes && !status)
        status = write_codes(o->codes, ae, x_train, n_train, train_log.states, x_test, n_test,
                             test ? test_log.states : train_log.states + 2 * n_train);
    if (report && !status) {
        char path[4096];
        snprintf(path, sizeof path, "%s/reconstructions.png", report);
        const float *shown = x_test ? x_test : x_train;
        if ((rc = write_reconstructions(path, ae, shown, x_test ? n_test : n_train, train_log.width,
                                        train_log.height)))
            status = dfq_rundir_fail(PROGRAM, "cannot write", path, rc);
        else
            printf("report written to %s (progress.csv, reconstructions.png)\n", report);
    }
    dfq_free(x_train);
    dfq_free(x_test);
    dfq_obslog_free(&train_log);
    dfq_obslog_free(&test_log);
    dfq_net_destroy(ae);
    return status;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-train-ae");
    train_options o = {.topology = "lange2010", .out = "autoencoder.dfq", .seed = 1};
    dfq_autoencoder_config_default(&o.ae);
    const dfq_opt_group groups[] = {{NULL, data_table, DFQ_OPT_COUNT(data_table), &o},
                                    dfq_autoencoder_options_group(NULL, &o.ae),
                                    dfq_autoencoder_rprop_group(NULL, &o.ae),
                                    {NULL, run_table, DFQ_OPT_COUNT(run_table), &o}};
    dfq_opts p = {.program = PROGRAM,
                  .usage = "--data LOG [options]",
                  .about = "Trains a deep autoencoder on the observations of an LCM log "
                           "(dfq-dataset writes\nsuch logs): layer-wise pre-training, then "
                           "fine-tuning, RProp throughout.",
                  .epilog = "A log with a truncated or corrupt part is refused (the damaged bytes "
                            "are named).\nCtrl-C stops the training early; the model trained so "
                            "far is still written.",
                  .groups = groups,
                  .ngroups = DFQ_OPT_COUNT(groups)};
    int rc = dfq_opts_parse(&p, argc, argv, NULL);
    if (rc) {
        rc = dfq_opts_exit_status(rc);
    } else if (!o.data) {
        fprintf(stderr, PROGRAM ": --data LOG is required (try --help)\n");
        rc = 2;
    } else if (!(rc = dfq_autoencoder_options_check(PROGRAM, &o.ae))) {
        rc = train(&o);
    }
    dfq_opts_free(&p); /* after the last use of o: config-file values live in p */
    return rc;
}
