/* dfq_evaluate_options.c: dfq-evaluate's command line as data (tools/common/dfq_options.h):
 * the tables of its options (the autoencoder's own from tools/common/dfq_autoencoder_options),
 * their defaults (options_default), ranges and help, and the checks across options after
 * parsing. */
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include "dfq_autoencoder_options.h"
#include "dfq_cli.h"
#include "dfq_evaluate.h"
#include "dfq_options.h"
#include "dfq_rprop.h"

#define S ev_options
#define LONG_OPT(F, NAME, LO, HI, HELP) \
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, F, NAME, LO, HI, "N", HELP)
#define STEP_OPT(F, NAME, HELP) /* an RProp step */ \
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, S, F, NAME, 1e-9, 1000.0, "D", HELP)
#define BIG 100000000

/* ---- lists: "0,50,200" or "none" --------------------------------------------------------- */

static int parse_list(const char *text, ev_list *l, long lo)
{
    ev_list out = {.n = 0};
    if (strcmp(text, "none")) {
        char buf[256];
        if (strlen(text) >= sizeof buf)
            return -1;
        snprintf(buf, sizeof buf, "%s", text);
        for (char *tok = strtok(buf, ","); tok; tok = strtok(NULL, ",")) {
            if (out.n == EV_LIST_MAX || dfq_cli_long(tok, lo, BIG, &out.v[out.n]))
                return -1;
            out.n++;
        }
    }
    *l = out;
    return 0;
}

static int parse_snapshots(const char *text, void *field)
{
    return parse_list(text, field, 0);
}

static int parse_rows(const char *text, void *field)
{
    return parse_list(text, field, 10);
}

static int format_list(const void *field, char *buf, size_t size)
{
    const ev_list *l = field;
    size_t len = 0;
    if (!l->n)
        return snprintf(buf, size, "none") < (int)size ? 0 : -1;
    buf[0] = '\0';
    for (int k = 0; k < l->n; k++) {
        int m = snprintf(buf + len, size - len, "%s%ld", k ? "," : "", l->v[k]);
        if (m < 0 || (size_t)m >= size - len)
            return -1;
        len += (size_t)m;
    }
    return 0;
}

/* ---- the tables -------------------------------------------------------------------------- */

static const dfq_opt DATA_OPTS[] = {
    DFQ_OPT_STRING_ENTRY(S, out, "out", "DIR", "report folder (refused if it holds anything)"),
    LONG_OPT(n_train, "train", 10, BIG, "training images"),
    LONG_OPT(n_test, "test", 10, BIG, "test images"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, S, noise, "noise", 0.0, 1000.0, "SIGMA", "sensor noise"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, seed, "seed", 0, 2147483647.0, "S",
                      "noise, sampling and initial weights"),
};

static const dfq_opt AE_OPTS[] = {
    DFQ_OPT_STRING_ENTRY(S, model, "model", "FILE",
                         "evaluate this trained autoencoder instead of training one"),
    DFQ_OPT_STRING_ENTRY(S, topology, "topology", "T", "lange2010 or the syntax of dfq-train-ae"),
};

/* (the autoencoder's own options between these: tools/common/dfq_autoencoder_options.c) */
static const dfq_opt AE_MORE_OPTS[] = {
    LONG_OPT(candidates, "candidates", 1, EV_MAX_CANDIDATES,
             "autoencoders from different initial weights, the one\n"
             "with the lowest training error kept"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_FLOAT, S, ae.rprop.delta_max, "delta-max", 1e-9, 1000.0, "D",
                      "RProp largest step in pre-training"),
    DFQ_OPT_CUSTOM_ENTRY(S, snapshots, "snapshots", parse_snapshots, format_list, "LIST",
                         "fine-tuning epochs at which the feature space is\n"
                         "pictured (Fig. 5; 0 is after pre-training; by default\n"
                         "the list ends at --finetune-epochs)"),
    LONG_OPT(eval_every, "eval-every", 1, BIG,
             "test error every N fine-tuning epochs, and the rate on\n"
             "the check images every N adapting epochs"),
};

static const dfq_opt TASK_OPTS[] = {
    LONG_OPT(task_epochs, "task-epochs", 1, BIG, "task nets on fixed features"),
    LONG_OPT(head_epochs, "head-epochs", 0, BIG, "task layers alone before adapting the encoder"),
    LONG_OPT(adapt_epochs, "adapt-epochs", 0, BIG,
             "whole net, error back-propagated into the encoder,\n"
             "for the 2-3-2 classification and Table I's rows; the\n"
             "weights of the epoch with the best rate on the check\n"
             "images are kept"),
    LONG_OPT(value_adapt_epochs, "value-adapt-epochs", 0, BIG, "the same for the 2-12-1 value net"),
    STEP_OPT(adapt_delta0, "adapt-delta0", "RProp initial step while adapting"),
    STEP_OPT(adapt_delta_max, "adapt-delta-max", "RProp largest step while adapting"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, adapt_copies, "adapt-noise-copies", 0, 64, "K",
                      "while adapting, each training image also in K copies\n"
                      "with more noise added (0: the training images alone,\n"
                      "whose own noise the whole encoder then learns; none\n"
                      "when the added noise is 0)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, S, adapt_noise, "adapt-noise", 0.0, 1000.0, "SIGMA",
                      "the noise added to those copies (-1, the default:\n"
                      "as --noise)"),
    LONG_OPT(adapt_starts, "adapt-starts", 1, EV_MAX_CANDIDATES,
             "initial weights of the 2-3-2 task layers on the main\n"
             "encoder, the best kept by its rate on the check\n"
             "images, the training images with new noise (the\n"
             "2-12-1 value net and Table I's further rows: one)"),
    DFQ_OPT_CUSTOM_ENTRY(S, rows, "rows", parse_rows, format_list, "LIST",
                         "further Table I rows: training-set sizes with an\n"
                         "autoencoder of their own ('none' for none; below 1550\n"
                         "the positions are drawn at random, as in the paper)"),
    LONG_OPT(row_finetune_epochs, "row-finetune-epochs", 0, BIG,
             "fine-tuning epochs of those autoencoders (-1, the\n"
             "default: as the main one)"),
    LONG_OPT(row_candidates, "row-candidates", 1, EV_MAX_CANDIDATES, "--candidates for those rows"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, row_adapt_copies, "row-adapt-copies", 0, 64, "K",
                      "--adapt-noise-copies for those rows"),
};

static const dfq_opt CRITERIA_OPTS[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, robust_samples, "robust-samples", 2, 1000, "M",
                      "noisy images per position for robustness"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, S, cloud_samples, "cloud-samples", 1, 100000, "M",
                      "noisy images of each of Fig. 6c's four positions"),
    LONG_OPT(noise_free_epochs, "noise-free-epochs", 0, BIG,
             "fine-tuning epochs of the encoder trained only on\n"
             "noise-free images (-1, the default: as the main one;\n"
             "0 skips Fig. 6c's encoder)"),
    LONG_OPT(threads, "threads", 0, 256, "worker threads (0: one per processor)"),
};

/* The defaults: the paper's section V (set here, whatever the library's defaults). */
static void options_default(ev_options *o)
{
    *o = (ev_options){.out = "evaluate-report", .model = NULL, .topology = "lange2010",
                      .n_train = 3100, .n_test = 3100, .seed = 1, .threads = 0, .noise = 0.1,
                      .eval_every = 50, .candidates = 3,
                      .snapshots = {{0, 50, 200, 500, 800}, 5}, .task_epochs = 3000,
                      .head_epochs = 1000, .adapt_epochs = 1500, .adapt_delta0 = 1e-3,
                      .adapt_delta_max = 1e-2, .adapt_copies = 15, .row_adapt_copies = 3,
                      .value_adapt_epochs = 400, .adapt_noise = -1, .adapt_starts = 2,
                      .rows = {{1550, 775, 310}, 3}, .row_finetune_epochs = -1,
                      .row_candidates = 1, .robust_samples = 10, .cloud_samples = 300,
                      .noise_free_epochs = -1};
    dfq_autoencoder_config *ae = &o->ae;
    dfq_autoencoder_config_default(ae);
    ae->pretrain_epochs = 100;
    ae->pretrain_epochs_local = 30;
    ae->finetune_epochs = 800;
    ae->rprop.variant = ae->finetune_rprop.variant = DFQ_IRPROP_MINUS;
    ae->rprop.delta0 = 0.1f;
    ae->rprop.delta_max = 50;
    ae->finetune_rprop.delta0 = 1e-3f;
    ae->finetune_rprop.delta_max = 1e-3f;
}

/* The checks across options and the defaults that follow others. 0 or 2 (printed). */
static int options_finish(ev_options *o, int snapshots_given)
{
    if (!snapshots_given) { /* the default list ends at the last epoch */
        int n = 0;
        while (n < o->snapshots.n && o->snapshots.v[n] < o->ae.finetune_epochs)
            n++;
        o->snapshots.v[n++] = o->ae.finetune_epochs;
        o->snapshots.n = n;
    }
    for (int k = 1; k < o->snapshots.n; k++)
        if (o->snapshots.v[k] <= o->snapshots.v[k - 1]) {
            fprintf(stderr, EV_PROGRAM ": --snapshots must be increasing\n");
            return 2;
        }
    if (dfq_autoencoder_options_check(EV_PROGRAM, &o->ae))
        return 2;
    if (o->adapt_delta0 > o->adapt_delta_max) {
        fprintf(stderr, EV_PROGRAM ": --adapt-delta0 %g exceeds --adapt-delta-max %g\n",
                o->adapt_delta0, o->adapt_delta_max);
        return 2;
    }
    if (o->row_finetune_epochs < 0)
        o->row_finetune_epochs = o->ae.finetune_epochs;
    if (o->adapt_noise < 0)
        o->adapt_noise = o->noise;
    if (o->noise_free_epochs < 0)
        o->noise_free_epochs = o->ae.finetune_epochs;
    return 0;
}

int ev_options_parse(ev_options *o, dfq_opts *parsed, int argc, char **argv)
{
    static const char AE_TITLE[] = "Autoencoder (paper §V-A)";
    options_default(o);
    const dfq_opt_group groups[] = {
        {"Data (perfect sampling, image i shows free agent position i mod 775)", DATA_OPTS,
         DFQ_OPT_COUNT(DATA_OPTS), o},
        {AE_TITLE, AE_OPTS, DFQ_OPT_COUNT(AE_OPTS), o},
        dfq_autoencoder_options_group(AE_TITLE, &o->ae),
        dfq_autoencoder_rprop_group(AE_TITLE, &o->ae),
        {AE_TITLE, AE_MORE_OPTS, DFQ_OPT_COUNT(AE_MORE_OPTS), o},
        {"Task nets (paper §V-C, E, F)", TASK_OPTS, DFQ_OPT_COUNT(TASK_OPTS), o},
        {"Criteria b and d, Fig. 6c", CRITERIA_OPTS, DFQ_OPT_COUNT(CRITERIA_OPTS), o},
    };
    dfq_opts p = {.program = EV_PROGRAM,
                  .about = "Reproduces the paper's section V and writes a report folder: "
                           "summary.md (every number\nbeside the paper's), CSV data and PNG "
                           "pictures. Prints the report's path at the end.",
                  .epilog = "Short pre-training of the receptive-field pairs matters on noisy images: "
                            "longer, they pass the\nnoise on and fine-tuning no longer unfolds the "
                            "feature space. Bounded fine-tuning steps\noverfit the noise of the "
                            "training images less.\n"
                            "Ctrl-C stops the current training early; the report is still written.",
                  .groups = groups, .ngroups = DFQ_OPT_COUNT(groups)};
    int rc = dfq_opts_parse(&p, argc, argv, NULL);
    int snapshots_given = dfq_opts_given(&p, "snapshots");
    p.groups = NULL; /* (the groups live only here) */
    p.ngroups = 0;
    *parsed = p;
    if (rc == DFQ_OPTS_HELP)
        return -1;
    if (rc)
        return dfq_opts_exit_status(rc);
    return options_finish(o, snapshots_given);
}
