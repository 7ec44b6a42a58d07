/* test_train.c: the epoch loop of full-batch RProp training (dfq_train.h) and its stopping
 * rule. A training with the rule ends at the epoch that the per-epoch errors of the same
 * training without it say (recomputed here from the errors the progress callback saw), with
 * that many epochs' weights bit for bit; the autoencoder's pre-training and fine-tuning report
 * the epochs they ran and why they ended; unusable rules are refused. */
#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_check.h"
#include "dfq_error.h"
#include "dfq_rng.h"
#include "dfq_train.h"

#define TOPOLOGY "6x6,r3:4x4,8,3"
#define PIXELS 36
#define COUNT 40
#define EPOCHS 300
#define STAGES 4 /* of the autoencoder's training: 3 pairs, fine-tuning */

/* Images [COUNT][PIXELS]: a bright square at a random place on a random grey. */
static float *square_images(void)
{
    float *x = dfq_alloc(COUNT * PIXELS * sizeof *x);
    ck_assert_ptr_nonnull(x);
    dfq_rng rng;
    dfq_rng_seed(&rng, 11);
    for (size_t i = 0; i < COUNT; i++) {
        float grey = dfq_rng_uniform_float(&rng, 0.0f, 0.4f);
        int cx = (int)dfq_rng_uniform_float(&rng, 0.0f, 4.99f);
        int cy = (int)dfq_rng_uniform_float(&rng, 0.0f, 4.99f);
        for (int p = 0; p < PIXELS; p++) {
            int px = p % 6, py = p / 6;
            int in = px >= cx && px < cx + 2 && py >= cy && py < cy + 2;
            x[i * PIXELS + (size_t)p] = in ? 0.9f : grey;
        }
    }
    return x;
}

/* The errors per sample the progress callback saw, per stage (1-based) and epoch. */
typedef struct error_log {
    double e[STAGES + 1][EPOCHS + 1];
    long epochs[STAGES + 1];
    long stop_after; /* > 0: the callback stops the training after this epoch */
} error_log;

static int log_error(void *user, const dfq_train_progress *p)
{
    error_log *log = user;
    ck_assert(p->stage >= 1 && p->stage <= STAGES && p->epoch >= 1 && p->epoch <= EPOCHS);
    log->e[p->stage][p->epoch] = p->error;
    log->epochs[p->stage] = p->epoch;
    return log->stop_after > 0 && p->epoch >= log->stop_after;
}

/* The rule of dfq_train.h written out again: the first epoch k (of the n logged) with
 * k > patience, k >= min_epochs and e[k - patience] - e[k] < rel * e[k - patience]; 0: none. */
static long expected_stop(const double *e, long n, const dfq_train_stop *s)
{
    for (long k = s->patience + 1; k <= n; k++) {
        double before = e[k - s->patience];
        if (k >= s->min_epochs && before - e[k] < s->rel * before)
            return k;
    }
    return 0;
}

/* A rel with which the rule of patience p fires at epoch k of the logged errors e at the
 * latest (the errors' own relative gain there, a hair above; any small rel where the error
 * rose): the rules are set from the errors, since the kernels of each processor round
 * differently and so train along slightly different paths. */
static double rel_firing_by(const double *e, long k, long p)
{
    double before = e[k - p], gain = (before - e[k]) / before;
    return gain > 0 ? gain * (1.0 + 1e-6) : 1e-9;
}

/* Trains the autoencoder of seed 3 as one net (no pre-training) for `epochs` with `stop`;
 * the net is returned, the callback's errors in log (stage 1). */
static dfq_net *train(const float *x, long epochs, dfq_train_stop stop, error_log *log,
                      dfq_train_result *result, double *final_error)
{
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&net, TOPOLOGY, 3), DFQ_OK);
    dfq_engine *engine = NULL;
    ck_assert_int_eq(dfq_engine_create(&engine, net, 1, 0), DFQ_OK);
    dfq_train_config cfg;
    dfq_train_config_default(&cfg);
    cfg.epochs = epochs;
    cfg.stop = stop;
    cfg.progress = log_error;
    cfg.user = log;
    ck_assert_int_eq(dfq_train_rprop_run(engine, net, &cfg, x, NULL, COUNT, NULL, final_error, result),
                     DFQ_OK);
    dfq_engine_destroy(engine);
    return net;
}

START_TEST(rule_stops_at_the_epoch_the_errors_say)
{
    float *x = square_images();
    static error_log full, stopped, shorter;
    dfq_train_result r;
    double e_full;
    dfq_net *a = train(x, EPOCHS, (dfq_train_stop){0}, &full, &r, &e_full);
    ck_assert_int_eq(r.epochs, EPOCHS);
    ck_assert_int_eq(r.end, DFQ_TRAIN_END_EPOCHS);
    ck_assert_int_eq(full.epochs[1], EPOCHS);
    dfq_net_destroy(a);
    long first = 0;
    const long patience[] = {5, 10, 3, 5}, by[] = {60, 150, 30, 0};
    for (size_t i = 0; i < sizeof patience / sizeof patience[0]; i++) {
        dfq_train_stop s = {0.0, patience[i], 0};
        long latest = by[i];
        if (i == 3) {
            s.min_epochs = first + 17; /* later than the rule alone would stop */
            latest = s.min_epochs + 20;
        }
        s.rel = rel_firing_by(full.e[1], latest, s.patience);
        long want = expected_stop(full.e[1], EPOCHS, &s);
        if (i == 0)
            first = want;
        ck_assert_msg(want >= s.patience + 1 && want <= latest, "rule %zu: stop at %ld", i, want);
        ck_assert(want >= s.min_epochs);
        double e_stopped, e_shorter;
        dfq_net *b = train(x, EPOCHS, s, &stopped, &r, &e_stopped);
        ck_assert_int_eq(r.epochs, want);
        ck_assert_int_eq(r.end, DFQ_TRAIN_END_CONVERGED);
        ck_assert_int_eq(stopped.epochs[1], want);
        ck_assert_int_eq(memcmp(stopped.e[1] + 1, full.e[1] + 1, (size_t)want * sizeof(double)), 0);
        dfq_net *c = train(x, want, (dfq_train_stop){0}, &shorter, &r, &e_shorter);
        ck_assert_int_eq(r.end, DFQ_TRAIN_END_EPOCHS);
        ck_assert_int_eq(memcmp(b->params, c->params, b->n_params * sizeof(float)), 0);
        ck_assert(e_stopped == e_shorter);
        dfq_net_destroy(b);
        dfq_net_destroy(c);
    }
    ck_assert_int_gt(first, 0);
    /* a patience as long as the training, or a minimum beyond it: every epoch runs */
    dfq_net *d = train(x, 40, (dfq_train_stop){0.5, 40, 0}, &stopped, &r, NULL);
    ck_assert(r.epochs == 40 && r.end == DFQ_TRAIN_END_EPOCHS);
    dfq_net_destroy(d);
    d = train(x, 40, (dfq_train_stop){0.5, 2, 41}, &stopped, &r, NULL);
    ck_assert(r.epochs == 40 && r.end == DFQ_TRAIN_END_EPOCHS);
    dfq_net_destroy(d);
    /* the callback's stop is told apart from the rule's */
    stopped.stop_after = 7;
    d = train(x, 40, (dfq_train_stop){1e-3, 3, 0}, &stopped, &r, NULL);
    ck_assert(r.epochs == 7 && r.end == DFQ_TRAIN_END_CALLBACK);
    dfq_net_destroy(d);
    dfq_free(x);
}
END_TEST

START_TEST(unusable_rules_are_refused)
{
    const dfq_train_stop bad[] = {{-1e-3, 10, 0}, {NAN, 10, 0}, {INFINITY, 10, 0}, {1e-3, 0, 0},
                                  {1e-3, 10, -1}};
    ck_assert_int_eq(dfq_train_stop_check(&(dfq_train_stop){0}), DFQ_OK);
    ck_assert_int_eq(dfq_train_stop_check(&(dfq_train_stop){1e-3, 1, 0}), DFQ_OK);
    float *x = square_images();
    dfq_net *net = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&net, TOPOLOGY, 3), DFQ_OK);
    dfq_engine *engine = NULL;
    ck_assert_int_eq(dfq_engine_create(&engine, net, 1, 0), DFQ_OK);
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        ck_assert_int_eq(dfq_train_stop_check(&bad[i]), DFQ_ERR_INVALID);
        dfq_train_config cfg;
        dfq_train_config_default(&cfg);
        cfg.stop = bad[i];
        ck_assert_int_eq(dfq_train_rprop_run(engine, net, &cfg, x, NULL, COUNT, NULL, NULL, NULL),
                         DFQ_ERR_INVALID);
        dfq_autoencoder_config ac;
        dfq_autoencoder_config_default(&ac);
        ac.finetune_stop = bad[i];
        ck_assert_int_eq(dfq_autoencoder_train(net, x, COUNT, &ac, NULL), DFQ_ERR_INVALID);
        dfq_autoencoder_config_default(&ac);
        ac.pretrain_stop = bad[i];
        ck_assert_int_eq(dfq_autoencoder_train(net, x, COUNT, &ac, NULL), DFQ_ERR_INVALID);
    }
    dfq_engine_destroy(engine);
    dfq_net_destroy(net);
    dfq_free(x);
}
END_TEST

/* Pre-training and fine-tuning with rules: each stage ran the epochs its own errors say, the
 * report counts them, and the fine-tuned net is that of the fixed-epoch run of as many. */
START_TEST(autoencoder_reports_the_epochs_run)
{
    float *x = square_images();
    dfq_autoencoder_config cfg;
    dfq_autoencoder_config_default(&cfg);
    cfg.pretrain_epochs = cfg.pretrain_epochs_local = 150;
    cfg.finetune_epochs = EPOCHS;
    cfg.threads = 1;
    cfg.progress = log_error;
    dfq_autoencoder_report off, on, fixed;
    static error_log log_off, log_on, log_fixed;
    dfq_net *a = NULL, *b = NULL, *c = NULL;
    ck_assert_int_eq(dfq_autoencoder_create(&a, TOPOLOGY, 3), DFQ_OK);
    cfg.user = &log_off;
    ck_assert_int_eq(dfq_autoencoder_train(a, x, COUNT, &cfg, &off), DFQ_OK);
    ck_assert(off.pretrain_epochs_run == 3 * 150 && off.pretrain_converged == 0);
    ck_assert(off.finetune_epochs_run == EPOCHS && off.finetune_end == DFQ_TRAIN_END_EPOCHS);

    cfg.pretrain_stop = (dfq_train_stop){1e-2, 5, 0};
    cfg.finetune_stop = (dfq_train_stop){1e-2, 5, 20};
    ck_assert_int_eq(dfq_autoencoder_create(&b, TOPOLOGY, 3), DFQ_OK);
    cfg.user = &log_on;
    ck_assert_int_eq(dfq_autoencoder_train(b, x, COUNT, &cfg, &on), DFQ_OK);
    long pre = 0;
    int converged = 0;
    for (int stage = 1; stage < STAGES; stage++) {
        long want = expected_stop(log_on.e[stage], 150, &cfg.pretrain_stop);
        ck_assert_int_eq(log_on.epochs[stage], (want ? want : 150));
        pre += log_on.epochs[stage];
        converged += want > 0;
    }
    ck_assert_int_gt(converged, 0);
    ck_assert(on.pretrain_epochs_run == pre && on.pretrain_converged == converged);
    long fine = expected_stop(log_on.e[STAGES], EPOCHS, &cfg.finetune_stop);
    ck_assert(fine >= 20 && fine < EPOCHS);
    ck_assert(on.finetune_epochs_run == fine && on.finetune_end == DFQ_TRAIN_END_CONVERGED);

    /* the same pre-training rule, fine-tuning for a fixed `fine` epochs: the same net */
    cfg.finetune_stop = (dfq_train_stop){0};
    cfg.finetune_epochs = fine;
    cfg.user = &log_fixed;
    ck_assert_int_eq(dfq_autoencoder_create(&c, TOPOLOGY, 3), DFQ_OK);
    ck_assert_int_eq(dfq_autoencoder_train(c, x, COUNT, &cfg, &fixed), DFQ_OK);
    ck_assert(fixed.pretrain_epochs_run == pre && fixed.finetune_epochs_run == fine);
    ck_assert_int_eq(fixed.finetune_end, DFQ_TRAIN_END_EPOCHS);
    ck_assert_int_eq(memcmp(b->params, c->params, b->n_params * sizeof(float)), 0);
    ck_assert(on.final_error == fixed.final_error && on.pretrain_error == fixed.pretrain_error);
    ck_assert(on.final_error != off.final_error); /* the rule changed something */
    dfq_net_destroy(a);
    dfq_net_destroy(b);
    dfq_net_destroy(c);
    dfq_free(x);
}
END_TEST

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("train");
    TCase *tc = tcase_create("core");
    tcase_add_test(tc, rule_stops_at_the_epoch_the_errors_say);
    tcase_add_test(tc, unusable_rules_are_refused);
    tcase_add_test(tc, autoencoder_reports_the_epochs_run);
    suite_add_tcase(s, tc);
    return s;
}
