/* dfq_autoencoder_options.c: the autoencoder-training options (dfq_autoencoder_options.h).
 * Steps are at least RProp's smallest step (1e-6, dfq_rprop.h). */
#include "dfq_autoencoder_options.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_cli.h"
#include "dfq_error.h"

#define STEP_MIN 1e-6
#define STEP_MAX 1000
#define EPOCHS_MAX 100000000
#define PATIENCE_MAX 100000 /* the stopping rule keeps patience + 1 errors */

/* --finetune-delta-max: field is the fine-tuning's dfq_rprop_config. */
static int parse_delta_max(const char *text, void *field)
{
    double d;
    if (dfq_cli_double(text, STEP_MIN, STEP_MAX, &d))
        return -1;
    dfq_rprop_config_bound(field, (float)d);
    return 0;
}

static int format_delta_max(const void *field, char *buf, size_t size)
{
    const dfq_rprop_config *r = field;
    char text[32];
    int digits = 6; /* the shortest text that reads back exactly: %.9g always does */
    while (digits < 9 && (snprintf(text, sizeof text, "%.*g", digits, (double)r->delta_max),
                          (float)strtod(text, NULL) != r->delta_max))
        digits++;
    int n = snprintf(buf, size, "%.*g", digits, (double)r->delta_max);
    return n < 0 || (size_t)n >= size ? -1 : 0;
}

static const char *const rprop_names[] = {"rprop+", "rprop-", "irprop+", "irprop-"};
static const dfq_rprop_variant rprop_variants[] = {DFQ_RPROP_PLUS, DFQ_RPROP_MINUS,
                                                   DFQ_IRPROP_PLUS, DFQ_IRPROP_MINUS};

/* --rprop: the variant of both phases. field: the dfq_autoencoder_config. */
static int parse_rprop(const char *text, void *field)
{
    dfq_autoencoder_config *cfg = field;
    for (int k = 0; k < 4; k++)
        if (!strcmp(text, rprop_names[k])) {
            cfg->rprop.variant = cfg->finetune_rprop.variant = rprop_variants[k];
            return 0;
        }
    return -1;
}

static int format_rprop(const void *field, char *buf, size_t size)
{
    const dfq_autoencoder_config *cfg = field;
    for (int k = 0; k < 4; k++)
        if (cfg->rprop.variant == rprop_variants[k])
            return snprintf(buf, size, "%s", rprop_names[k]) < (int)size ? 0 : -1;
    return -1;
}

#define C dfq_autoencoder_config
static const dfq_opt training_options[] = {
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, C, pretrain_epochs, "pretrain-epochs", 0, EPOCHS_MAX, "N",
                      "pre-training epochs per layer pair (0: none)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, C, pretrain_epochs_local, "pretrain-epochs-local", -1,
                      EPOCHS_MAX, "N",
                      "instead, for the receptive-field and convolution pairs\n"
                      "(-1: --pretrain-epochs)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, C, finetune_epochs, "finetune-epochs", 0, EPOCHS_MAX, "N",
                      "fine-tuning epochs of the whole net"),
    DFQ_OPT_CUSTOM_ENTRY(C, finetune_rprop, "finetune-delta-max", parse_delta_max,
                         format_delta_max, "D",
                         "largest RProp step in fine-tuning (its initial step\n"
                         "is lowered to it if larger)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, finetune_stop.rel, "finetune-stop", 0, 1, "REL",
                      "end fine-tuning when its training error fell by less\n"
                      "than REL (relative) over --finetune-patience epochs\n"
                      "(0: off, every epoch runs, the paper's rule; not yet\n"
                      "measured against the learning figures)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, C, finetune_stop.patience, "finetune-patience", 1,
                      PATIENCE_MAX, "N", "epochs --finetune-stop compares over"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, C, finetune_stop.min_epochs, "finetune-min-epochs", 0,
                      EPOCHS_MAX, "N", "--finetune-stop lets at least N epochs run"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_DOUBLE, C, pretrain_stop.rel, "pretrain-stop", 0, 1, "REL",
                      "the same rule for each pair's pre-training (0: off)"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_LONG, C, pretrain_stop.patience, "pretrain-patience", 1,
                      PATIENCE_MAX, "N", "epochs --pretrain-stop compares over"),
};

static const dfq_opt rprop_options[] = {
    /* offset 0: the field is the whole structure */
    {"rprop", DFQ_OPT_CUSTOM, 0, 0, 0, 0, NULL, parse_rprop, format_rprop, "V",
     "irprop-, irprop+, rprop+ or rprop-, both phases"},
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_FLOAT, C, rprop.delta0, "delta0", STEP_MIN, STEP_MAX, "D",
                      "initial RProp step in pre-training"),
    DFQ_OPT_NUM_ENTRY(DFQ_OPT_FLOAT, C, finetune_rprop.delta0, "finetune-delta0", STEP_MIN,
                      STEP_MAX, "D", "initial RProp step in fine-tuning"),
};
#undef C

dfq_opt_group dfq_autoencoder_options_group(const char *title, dfq_autoencoder_config *cfg)
{
    return (dfq_opt_group){title, training_options, DFQ_OPT_COUNT(training_options), cfg};
}

dfq_opt_group dfq_autoencoder_rprop_group(const char *title, dfq_autoencoder_config *cfg)
{
    return (dfq_opt_group){title, rprop_options, DFQ_OPT_COUNT(rprop_options), cfg};
}

int dfq_autoencoder_options_check(const char *program, const dfq_autoencoder_config *cfg)
{
    const dfq_rprop_config *pre = &cfg->rprop, *fine = &cfg->finetune_rprop;
    if (pre->delta0 > pre->delta_max) {
        fprintf(stderr, "%s: --delta0 %g exceeds the largest RProp step of pre-training "
                        "(%g)\n", program, (double)pre->delta0, (double)pre->delta_max);
        return 2;
    }
    if (fine->delta0 > fine->delta_max) {
        fprintf(stderr, "%s: --finetune-delta0 %g exceeds --finetune-delta-max %g\n", program,
                (double)fine->delta0, (double)fine->delta_max);
        return 2;
    }
    return 0;
}

int dfq_autoencoder_topology_check(const char *program, const char *topology, size_t *inputs)
{
    dfq_net *ae = NULL;
    int rc = dfq_autoencoder_create(&ae, topology, 1);
    if (!rc && inputs)
        *inputs = dfq_net_inputs(ae);
    dfq_net_destroy(ae);
    if (rc == DFQ_ERR_NOMEM)
        fprintf(stderr, "%s: --topology '%s': %s\n", program, topology, dfq_strerror(rc));
    else if (rc)
        fprintf(stderr, "%s: bad --topology '%s': %s\n", program, topology, dfq_strerror(rc));
    return rc == DFQ_ERR_NOMEM ? 1 : rc ? 2 : 0;
}
