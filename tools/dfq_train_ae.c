/* dfq_train_ae.c: dfq-train-ae, trains a deep autoencoder (lange2010 by default) on the
 * observations of an LCM log: layer-wise pre-training then fine-tuning with RProp, progress
 * on stdout, the model file written atomically, and optionally a report folder with the
 * per-epoch errors (CSV) and test images beside their reconstructions (PNG). */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_cli.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_model.h"
#include "dfq_obslog.h"
#include "dfq_png.h"

#define PROGRAM "dfq-train-ae"

static volatile sig_atomic_t interrupted;

static void usage(FILE *f)
{
    fprintf(f,
            "usage: " PROGRAM " --data LOG [options]\n"
            "Trains a deep autoencoder on the observations of an LCM log (dfq-dataset writes\n"
            "such logs): layer-wise pre-training, then fine-tuning, RProp throughout.\n\n"
            "  --data LOG            observations to train on (required)\n"
            "  --train-count N       train on the first N images of LOG (default: all); the rest\n"
            "                        are the test set unless --test is given\n"
            "  --test LOG            test observations (default: the rest of --data)\n"
            "  --topology T          'lange2010' (default) or e.g. '30x30,r9:22x22,50,2'\n"
            "  --pretrain-epochs N   epochs per shallow autoencoder (default 100; 0: none)\n"
            "  --pretrain-epochs-local N  instead, for receptive-field and convolution pairs\n"
            "                        (default 30; -1: --pretrain-epochs)\n"
            "  --finetune-epochs N   epochs of the whole net (default 800)\n"
            "  --rprop V             irprop- (default), irprop+, rprop+, rprop-\n"
            "  --delta0 D            initial RProp step in pre-training (default 0.1)\n"
            "  --finetune-delta0 D   initial RProp step in fine-tuning (default 0.001)\n"
            "  --finetune-delta-max D  largest RProp step in fine-tuning (default 0.001)\n"
            "  --threads N           worker threads (default 0: one per processor)\n"
            "  --seed S              initial weights (default 1)\n"
            "  --out FILE            model file to write (default autoencoder.dfq)\n"
            "  --report-dir DIR      also write DIR/progress.csv and DIR/reconstructions.png\n"
            "  --help                this text\n"
            "Ctrl-C stops the training early; the model trained so far is still written.\n");
}

typedef struct progress_state {
    FILE *csv;
    double last_print;
    int last_stage;
} progress_state;

static int on_progress(void *user, const dfq_train_progress *p)
{
    progress_state *s = user;
    if (s->csv)
        fprintf(s->csv, "%d,%s,%ld,%.6f,%.3f\n", p->stage, p->stage_name, p->epoch, p->error, p->elapsed);
    if (p->elapsed - s->last_print >= 1.0 || p->epoch == p->epochs || p->stage != s->last_stage ||
        interrupted) {
        static double stage_start;
        static int stage_seen = -1;
        if (stage_seen != p->stage) {
            stage_seen = p->stage;
            stage_start = p->elapsed;
        }
        double per_epoch = (p->elapsed - stage_start) / (double)p->epoch;
        printf("[%s %d/%d] epoch %ld/%ld  error %.4f  elapsed %.1f s  stage eta %.1f s\n",
               p->stage_name, p->stage, p->stages, p->epoch, p->epochs, p->error, p->elapsed,
               per_epoch * (double)(p->epochs - p->epoch));
        fflush(stdout);
        s->last_print = p->elapsed;
        s->last_stage = p->stage;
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
        rc = dfq_png_write(path, img, W, H, 1) ? DFQ_ERR_IO : DFQ_OK;
    }
    dfq_engine_destroy(engine);
    dfq_free(y);
    dfq_free(img);
    return rc;
}

int main(int argc, char **argv)
{
    dfq_cli_version(argc, argv, "dfq-train-ae");
    const char *data = NULL, *test = NULL, *topology = "lange2010", *out = "autoencoder.dfq",
               *report = NULL;
    long train_count = -1, seed = 1, threads = 0;
    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help")) {
            usage(stdout);
            return 0;
        }
        if (!v) {
            fprintf(stderr, PROGRAM ": unknown option or missing value: %s (try --help)\n", a);
            return 2;
        }
        i++;
        if (!strcmp(a, "--data"))
            data = v;
        else if (!strcmp(a, "--test"))
            test = v;
        else if (!strcmp(a, "--topology"))
            topology = v;
        else if (!strcmp(a, "--out"))
            out = v;
        else if (!strcmp(a, "--report-dir"))
            report = v;
        else if (!strcmp(a, "--train-count")) {
            if (dfq_cli_long(v, 1, 100000000, &train_count))
                return dfq_cli_bad(PROGRAM, a, v);
        } else if (!strcmp(a, "--pretrain-epochs-local")) {
            if (dfq_cli_long(v, -1, 100000000, &cfg.pretrain_epochs_local))
                return dfq_cli_bad(PROGRAM, a, v);
        } else if (!strcmp(a, "--pretrain-epochs")) {
            if (dfq_cli_long(v, 0, 100000000, &cfg.pretrain_epochs))
                return dfq_cli_bad(PROGRAM, a, v);
        } else if (!strcmp(a, "--finetune-epochs")) {
            if (dfq_cli_long(v, 0, 100000000, &cfg.finetune_epochs))
                return dfq_cli_bad(PROGRAM, a, v);
        } else if (!strcmp(a, "--threads")) {
            if (dfq_cli_long(v, 0, 256, &threads))
                return dfq_cli_bad(PROGRAM, a, v);
        } else if (!strcmp(a, "--seed")) {
            if (dfq_cli_long(v, 0, 2147483647L, &seed))
                return dfq_cli_bad(PROGRAM, a, v);
        } else if (!strcmp(a, "--rprop")) {
            static const char *names[] = {"rprop+", "rprop-", "irprop+", "irprop-"};
            static const dfq_rprop_variant variants[] = {DFQ_RPROP_PLUS, DFQ_RPROP_MINUS,
                                                         DFQ_IRPROP_PLUS, DFQ_IRPROP_MINUS};
            int found = -1;
            for (int k = 0; k < 4; k++)
                if (!strcmp(v, names[k]))
                    found = k;
            if (found < 0)
                return dfq_cli_bad(PROGRAM, a, v);
            cfg.rprop.variant = cfg.finetune_rprop.variant = variants[found];
        } else if (!strcmp(a, "--delta0")) {
            double d;
            if (dfq_cli_double(v, 1e-9, 10, &d))
                return dfq_cli_bad(PROGRAM, a, v);
            cfg.rprop.delta0 = (float)d;
        } else if (!strcmp(a, "--finetune-delta0")) {
            double d;
            if (dfq_cli_double(v, 1e-9, 10, &d))
                return dfq_cli_bad(PROGRAM, a, v);
            cfg.finetune_rprop.delta0 = (float)d;
        } else if (!strcmp(a, "--finetune-delta-max")) {
            double d;
            if (dfq_cli_double(v, 1e-9, 1000, &d))
                return dfq_cli_bad(PROGRAM, a, v);
            cfg.finetune_rprop.delta_max = (float)d;
        } else {
            fprintf(stderr, PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
    }
    if (!data) {
        fprintf(stderr, PROGRAM ": --data LOG is required (try --help)\n");
        return 2;
    }
    cfg.threads = (int)threads;

    dfq_net *ae = NULL, *encoder = NULL;
    int rc = dfq_autoencoder_create(&ae, topology, (uint64_t)seed);
    if (rc) {
        fprintf(stderr, PROGRAM ": topology '%s': %s\n", topology, dfq_strerror(rc));
        return 2;
    }
    if ((rc = dfq_autoencoder_encoder(&encoder, ae)) != DFQ_OK) {
        fprintf(stderr, PROGRAM ": %s\n", dfq_strerror(rc));
        return 1;
    }
    size_t weights = 0;
    for (int l = 0; l < ae->n_layers; l++)
        weights += ae->layers[l].n_weights;
    printf("topology %s: %d layers, %zu weights + %zu biases = %zu connections; encoder %zu\n",
           topology, ae->n_layers, weights, ae->n_params - weights, ae->n_params, encoder->n_params);
    dfq_net_destroy(encoder);

    dfq_obslog train_log, test_log;
    memset(&test_log, 0, sizeof test_log);
    if ((rc = dfq_obslog_read(data, NULL, &train_log))) {
        fprintf(stderr, PROGRAM ": cannot read observations from %s: %s\n", data, dfq_strerror(rc));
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
    size_t n_train = train_count > 0 && (size_t)train_count < train_log.count ? (size_t)train_count
                                                                             : train_log.count;
    float *x_train = to_floats(train_log.pixels, n_train * n), *x_test = NULL;
    size_t n_test = 0;
    if (test) {
        if ((rc = dfq_obslog_read(test, NULL, &test_log)) ||
            (size_t)test_log.width * (size_t)test_log.height != n) {
            fprintf(stderr, PROGRAM ": cannot use test observations from %s: %s\n", test,
                    rc ? dfq_strerror(rc) : "another image size");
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

    progress_state ps = {.csv = NULL, .last_print = -1e9, .last_stage = -1};
    if (report) {
        mkdir(report, 0755);
        char path[4096];
        snprintf(path, sizeof path, "%s/progress.csv", report);
        ps.csv = fopen(path, "w");
        if (!ps.csv) {
            fprintf(stderr, PROGRAM ": cannot write %s\n", path);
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
    printf("%strain error per image: %.4f after pre-training (%.1f s), %.4f after fine-tuning (%.1f s",
           interrupted ? "(interrupted) " : "", r.pretrain_error, r.pretrain_seconds, r.final_error,
           r.finetune_seconds);
    if (cfg.finetune_epochs > 0)
        printf(", %.3f s per epoch", r.finetune_seconds / (double)cfg.finetune_epochs);
    printf(")\n");
    if (n_test) {
        double test_error = 0;
        if (!dfq_autoencoder_error(ae, x_test, NULL, n_test, cfg.threads, &test_error))
            printf("test error per image: %.4f on %zu images\n", test_error, n_test);
    }
    if ((rc = dfq_model_save_net(ae, out))) {
        fprintf(stderr, PROGRAM ": cannot write %s: %s\n", out, dfq_strerror(rc));
        return 1;
    }
    printf("model written to %s\n", out);
    if (report) {
        char path[4096];
        snprintf(path, sizeof path, "%s/reconstructions.png", report);
        const float *shown = x_test ? x_test : x_train;
        if (!write_reconstructions(path, ae, shown, x_test ? n_test : n_train, train_log.width,
                                   train_log.height))
            printf("report written to %s (progress.csv, reconstructions.png)\n", report);
    }
    dfq_free(x_train);
    dfq_free(x_test);
    dfq_obslog_free(&train_log);
    dfq_obslog_free(&test_log);
    dfq_net_destroy(ae);
    return 0;
}
