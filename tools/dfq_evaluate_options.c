/* dfq_evaluate_options.c: dfq-evaluate's command line: the options, their defaults and
 * ranges, and the --help text. */
#include <stdio.h>
#include <string.h>

#include "dfq_cli.h"
#include "dfq_evaluate.h"
#include "dfq_rprop.h"

static void usage(FILE *f)
{
    fprintf(f,
        "usage: " EV_PROGRAM " [options]\n"
        "Reproduces the paper's section V and writes a report folder: summary.md (every number\n"
        "beside the paper's), CSV data and PNG pictures. Prints the report's path at the end.\n\n"
        "Data (perfect sampling, image i shows free agent position i mod 775):\n"
        "  --out DIR              report folder (default evaluate-report; refused if it\n"
        "                         holds anything)\n"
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
        "  -h, --help             this text\n"
        "Ctrl-C stops the current training early; the report is still written.\n");
}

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

int ev_options_parse(ev_options *o, int argc, char **argv)
{
    *o = (ev_options){.out = "evaluate-report", .model = NULL, .topology = "lange2010", .n_train = 3100,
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
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) {
            usage(stdout);
            return -1;
        }
        if (!v || strncmp(a, "--", 2)) {
            fprintf(stderr, EV_PROGRAM ": unknown option or missing value: %s (try --help)\n", a);
            return 2;
        }
        i++;
        long *lp = NULL;
        long lo = 0, hi = 100000000;
        double *dp = NULL;
        if (!strcmp(a, "--out"))
            o->out = v;
        else if (!strcmp(a, "--model"))
            o->model = v;
        else if (!strcmp(a, "--topology"))
            o->topology = v;
        else if (!strcmp(a, "--train"))
            lp = &o->n_train, lo = 10;
        else if (!strcmp(a, "--test"))
            lp = &o->n_test, lo = 10;
        else if (!strcmp(a, "--seed"))
            lp = &o->seed, hi = 2147483647L;
        else if (!strcmp(a, "--threads"))
            lp = &o->threads, hi = 256;
        else if (!strcmp(a, "--pretrain-epochs"))
            lp = &o->pretrain_epochs;
        else if (!strcmp(a, "--finetune-epochs"))
            lp = &o->finetune_epochs;
        else if (!strcmp(a, "--eval-every"))
            lp = &o->eval_every, lo = 1;
        else if (!strcmp(a, "--pretrain-epochs-local"))
            lp = &o->pretrain_local, lo = -1;
        else if (!strcmp(a, "--candidates"))
            lp = &o->candidates, lo = 1, hi = EV_MAX_CANDIDATES;
        else if (!strcmp(a, "--task-epochs"))
            lp = &o->task_epochs, lo = 1;
        else if (!strcmp(a, "--head-epochs"))
            lp = &o->head_epochs;
        else if (!strcmp(a, "--adapt-epochs"))
            lp = &o->adapt_epochs;
        else if (!strcmp(a, "--adapt-starts"))
            lp = &o->adapt_starts, lo = 1, hi = EV_MAX_CANDIDATES;
        else if (!strcmp(a, "--adapt-noise-copies"))
            lp = &o->adapt_copies, hi = 64;
        else if (!strcmp(a, "--row-candidates"))
            lp = &o->row_candidates, lo = 1, hi = EV_MAX_CANDIDATES;
        else if (!strcmp(a, "--row-adapt-copies"))
            lp = &o->row_adapt_copies, hi = 64;
        else if (!strcmp(a, "--value-adapt-epochs"))
            lp = &o->value_adapt_epochs;
        else if (!strcmp(a, "--row-finetune-epochs"))
            lp = &o->row_finetune_epochs;
        else if (!strcmp(a, "--robust-samples"))
            lp = &o->robust_samples, lo = 2, hi = 1000;
        else if (!strcmp(a, "--cloud-samples"))
            lp = &o->cloud_samples, lo = 1, hi = 100000;
        else if (!strcmp(a, "--noise-free-epochs"))
            lp = &o->noise_free_epochs;
        else if (!strcmp(a, "--noise"))
            dp = &o->noise;
        else if (!strcmp(a, "--delta0"))
            dp = &o->delta0;
        else if (!strcmp(a, "--finetune-delta0"))
            dp = &o->finetune_delta0;
        else if (!strcmp(a, "--adapt-delta0"))
            dp = &o->adapt_delta0;
        else if (!strcmp(a, "--adapt-delta-max"))
            dp = &o->adapt_delta_max;
        else if (!strcmp(a, "--adapt-noise"))
            dp = &o->adapt_noise;
        else if (!strcmp(a, "--delta-max"))
            dp = &o->delta_max;
        else if (!strcmp(a, "--finetune-delta-max"))
            dp = &o->finetune_delta_max;
        else if (!strcmp(a, "--rprop")) {
            static const char *names[] = {"rprop+", "rprop-", "irprop+", "irprop-"};
            static const int variants[] = {DFQ_RPROP_PLUS, DFQ_RPROP_MINUS, DFQ_IRPROP_PLUS,
                                           DFQ_IRPROP_MINUS};
            int found = -1;
            for (int k = 0; k < 4; k++)
                if (!strcmp(v, names[k]))
                    found = k;
            if (found < 0)
                return dfq_cli_bad(EV_PROGRAM, a, v);
            o->variant = variants[found];
        }
        else if (!strcmp(a, "--snapshots")) {
            if ((o->n_snapshots = parse_list(v, o->snapshots, EV_MAX_SNAPSHOTS, 0, 100000000)) < 0)
                return dfq_cli_bad(EV_PROGRAM, a, v);
            snapshots_given = 1;
        } else if (!strcmp(a, "--rows")) {
            if ((o->n_rows = parse_list(v, o->rows, EV_MAX_ROWS, 10, 100000000)) < 0)
                return dfq_cli_bad(EV_PROGRAM, a, v);
        } else {
            fprintf(stderr, EV_PROGRAM ": unknown option %s (try --help)\n", a);
            return 2;
        }
        if (lp && dfq_cli_long(v, lo, hi, lp))
            return dfq_cli_bad(EV_PROGRAM, a, v);
        if (dp && dfq_cli_double(v, dp == &o->noise || dp == &o->adapt_noise ? 0.0 : 1e-9, 1000.0, dp))
            return dfq_cli_bad(EV_PROGRAM, a, v);
    }
    if (!snapshots_given) { /* the default list ends at the last epoch */
        int n = 0;
        while (n < o->n_snapshots && o->snapshots[n] < o->finetune_epochs)
            n++;
        o->snapshots[n++] = o->finetune_epochs;
        o->n_snapshots = n;
    }
    for (int k = 1; k < o->n_snapshots; k++)
        if (o->snapshots[k] <= o->snapshots[k - 1]) {
            fprintf(stderr, EV_PROGRAM ": --snapshots must be increasing\n");
            return 2;
        }
    if (o->delta0 > o->delta_max || o->finetune_delta0 > o->finetune_delta_max ||
        o->adapt_delta0 > o->adapt_delta_max) {
        fprintf(stderr, EV_PROGRAM ": an initial RProp step exceeds its largest step (--delta-max)\n");
        return 2;
    }
    if (o->row_finetune_epochs < 0)
        o->row_finetune_epochs = o->finetune_epochs;
    if (o->adapt_noise < 0)
        o->adapt_noise = o->noise;
    if (o->noise_free_epochs < 0)
        o->noise_free_epochs = o->finetune_epochs;
    return 0;
}
