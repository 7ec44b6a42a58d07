/* dfq_evaluate_tasks.c: dfq-evaluate's task nets, the paper's §V-C to §V-F and Table I: the
 * 6x6 classification and the optimal values on fixed features (codes and principal
 * components), the encoder adapted to each task (noise injection, early stopping on check
 * images, several starts), and Table I's further rows with autoencoders of their own. Fills
 * ev_fixed_section, ev_adapted_section and ev_table1_section; writes nothing but adapt.csv's
 * rows into the run's buffer. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_error.h"
#include "dfq_evaluate.h"
#include "dfq_evaluate_pca.h"

const int EV_PCA_COMPONENTS[3] = {2, 4, 10};
static const int H25[2] = {25, 25}, H3[1] = {3}, H17[2] = {17, 17}, H12[1] = {12};

/* ---- task nets on fixed features --------------------------------------------------------- */

/* Trains net on the standardised features a of train and rates it on a and b. */
static int fixed_train_rate(const ev_run *run, const ev_task *t, dfq_net *net, const float *a,
                            const float *b, const ev_dataset *train, const ev_dataset *test,
                            double *rate_test, double *rate_train)
{
    float *targets = ev_targets_of(run, t, train);
    if (!targets)
        return 1;
    dfq_tasknet_config cfg;
    dfq_tasknet_config_default(&cfg);
    cfg.epochs = run->o->task_epochs;
    cfg.threads = 1; /* tiny nets: one thread beats the pool's overhead */
    int rc = dfq_tasknet_train(net, 0, a, targets, train->n, &cfg, NULL);
    dfq_free(targets);
    if (rc)
        return ev_fail(rc, "task net training");
    double rtrain = 0;
    rc = dfq_tasknet_rate(net, a, ev_labels_of(t, train), train->n, t->centres, t->n_centres,
                          t->out_dim, 1, &rtrain, NULL);
    if (!rc)
        rc = dfq_tasknet_rate(net, b, ev_labels_of(t, test), test->n, t->centres, t->n_centres,
                              t->out_dim, 1, rate_test, NULL);
    if (rc)
        return ev_fail(rc, "rate");
    if (rate_train)
        *rate_train = rtrain;
    return 0;
}

int ev_fixed_task(const ev_run *run, const ev_task *t, const float *ftrain, const float *ftest,
                  size_t dim, const ev_dataset *train, const ev_dataset *test, const int *hidden,
                  int n_hidden, double *rate_test, double *rate_train)
{
    int rc = 1;
    dfq_net *net = NULL;
    float *a = ev_alloc(train->n * dim * sizeof *a), *b = ev_alloc(test->n * dim * sizeof *b);
    if (!a || !b)
        goto done;
    memcpy(a, ftrain, train->n * dim * sizeof *a);
    memcpy(b, ftest, test->n * dim * sizeof *b);
    double mean[EV_PCA_MAX + 2], sd[EV_PCA_MAX + 2];
    int err = dfq_tasknet_moments(a, train->n, dim, mean, sd);
    if (err) {
        rc = ev_fail(err, "moments");
        goto done;
    }
    dfq_tasknet_standardize(a, train->n, dim, mean, sd);
    dfq_tasknet_standardize(b, test->n, dim, mean, sd);
    err = dfq_tasknet_create(&net, NULL, dim, hidden, n_hidden, t->out_dim,
                             (uint64_t)run->o->seed + 7);
    if (err) {
        rc = ev_fail(err, "task net");
        goto done;
    }
    rc = fixed_train_rate(run, t, net, a, b, train, test, rate_test, rate_train);
done:
    dfq_net_destroy(net);
    dfq_free(a);
    dfq_free(b);
    return rc;
}

/* The classification on the first d of the EV_PCA_MAX principal components. */
static int pca_task(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                    ev_fixed_section *s, int k)
{
    size_t d = (size_t)EV_PCA_COMPONENTS[k];
    int rc = 1;
    float *a = ev_alloc(train->n * d * sizeof *a), *b = ev_alloc(test->n * d * sizeof *b);
    if (a && b) {
        for (size_t i = 0; i < train->n; i++)
            memcpy(a + i * d, s->ptrain + i * EV_PCA_MAX, d * sizeof *a);
        for (size_t i = 0; i < test->n; i++)
            memcpy(b + i * d, s->ptest + i * EV_PCA_MAX, d * sizeof *b);
        rc = ev_fixed_task(run, &run->tiles, a, b, d, train, test, H25, 2, &s->pca_rate[k],
                           &s->pca_rate_train[k]);
    }
    if (!rc)
        ev_say(run, "classification on %d principal components: %.2f %%", EV_PCA_COMPONENTS[k],
               100 * s->pca_rate[k]);
    dfq_free(a);
    dfq_free(b);
    return rc;
}

int ev_fixed_compute(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                     const ev_ae_section *ae, ev_fixed_section *s)
{
    memset(s, 0, sizeof *s);
    ev_say(run, "PCA (OpenCV) of the training images");
    s->ptrain = ev_alloc(train->n * EV_PCA_MAX * sizeof *s->ptrain);
    s->ptest = ev_alloc(test->n * EV_PCA_MAX * sizeof *s->ptest);
    if (!s->ptrain || !s->ptest)
        return 1;
    if (dfq_evaluate_pca(train->x, train->n, EV_NPIX, test->x, test->n, EV_PCA_MAX, s->ptrain,
                         s->ptest, s->explained)) {
        fprintf(stderr, EV_PROGRAM ": PCA failed\n");
        return 1;
    }
    ev_say(run, "task nets on fixed features");
    if (ev_fixed_task(run, &run->tiles, ae->ztrain, ae->ztest, 2, train, test, H25, 2,
                      &s->cr_fixed, &s->cr_fixed_train))
        return 1;
    ev_say(run, "classification 2-25-25-2 on fixed features: %.2f %% (train %.2f %%)",
           100 * s->cr_fixed, 100 * s->cr_fixed_train);
    for (int k = 0; k < 3; k++)
        if (pca_task(run, train, test, s, k))
            return 1;
    if (ev_fixed_task(run, &run->value, ae->ztrain, ae->ztest, 2, train, test, H17, 2,
                      &s->value_fixed, &s->value_fixed_train))
        return 1;
    ev_say(run, "optimal value 2-17-17-1 on fixed features: %.2f %%", 100 * s->value_fixed);
    return 0;
}

void ev_fixed_section_free(ev_fixed_section *s)
{
    dfq_free(s->ptrain);
    dfq_free(s->ptest);
    memset(s, 0, sizeof *s);
}

/* ---- adapted encoders -------------------------------------------------------------------- */

void ev_adapted_free(ev_adapted *a)
{
    dfq_net_destroy(a->net);
    dfq_free(a->check_curve);
    memset(a, 0, sizeof *a);
}

/* Watches an adapting run: every o->eval_every epochs (and after the last) the rate on the
 * check images, and the weights with the highest rate so far (early stopping on images never
 * trained on). A check with every image right ends the run: only a strictly higher rate replaces
 * the kept weights, so no later epoch could be kept, and the result is that of the full run. */
typedef struct adapt_watch {
    ev_run *run;
    double last_print;
    const ev_task *t;
    dfq_net *net;
    const float *xc;    /* [n][NPIX] check images */
    const int *labels;  /* [n] */
    size_t n;
    int start;          /* 1-based, for the CSV */
    int failed;
    float *best_params; /* [net->n_params] */
    double best_rate;
    long best_epoch;
    double *curve;      /* [epochs / eval_every + 2][2]: epoch, check rate */
    size_t curve_n;
    long stopped;       /* the epoch a perfect check ended the run at; 0: it ran to its end */
} adapt_watch;

/* The adapting run's progress callback (user: its adapt_watch): prints, checks, keeps the
 * best weights; stops when interrupted or on a failure. */
static int on_adapt_progress(void *user, const dfq_train_progress *p)
{
    adapt_watch *w = user;
    const ev_options *o = w->run->o;
    int stop = ev_progress_print(w->run, w->t->name, &w->last_print, p);
    if (p->epoch % o->eval_every && p->epoch != p->epochs && !stop)
        return stop;
    double rate = 0.0;
    int rc = dfq_tasknet_rate(w->net, w->xc, w->labels, w->n, w->t->centres, w->t->n_centres,
                              w->t->out_dim, (int)o->threads, &rate, NULL);
    if (rc) {
        ev_fail(rc, "rate");
        return w->failed = 1;
    }
    fprintf(w->run->adapt_csv, "%s,%zu,%d,%ld,%.6f,%.6f\n", w->t->name, w->n, w->start, p->epoch,
            p->error, rate);
    w->curve[2 * w->curve_n] = (double)p->epoch;
    w->curve[2 * w->curve_n++ + 1] = rate;
    if (rate > w->best_rate) {
        w->best_rate = rate;
        w->best_epoch = p->epoch;
        memcpy(w->best_params, w->net->params, w->net->n_params * sizeof *w->best_params);
    }
    if (rate >= 1.0 && p->epoch < p->epochs) {
        ev_say(w->run, "%s: every check image right at adapting epoch %ld of %ld: stopped, as no "
               "later epoch could be kept", w->t->name, p->epoch, p->epochs);
        w->stopped = p->epoch;
        return 1;
    }
    return stop;
}

/* The adapting set, its targets and the check images of adapted_task_once. */
typedef struct adapt_data {
    const float *xa, *ta, *xc;
    size_t na;
} adapt_data;

/* The whole net adapted for `epochs` epochs on the adapting set, the weights of the best check
 * kept. */
static int adapt_whole(ev_run *run, const ev_task *t, const dfq_net *encoder,
                       const ev_dataset *train, const adapt_data *d, long epochs, int start,
                       dfq_tasknet_config *cfg, ev_adapted *r)
{
    const ev_options *o = run->o;
    cfg->adapt = 1;
    cfg->epochs = epochs;
    cfg->rprop.delta0 = (float)o->adapt_delta0;
    cfg->rprop.delta_max = (float)o->adapt_delta_max;
    adapt_watch w = {.run = run, .last_print = -1e9, .t = t, .net = r->net, .xc = d->xc,
                     .labels = ev_labels_of(t, train), .n = train->n, .start = start,
                     .best_rate = -1.0};
    w.best_params = ev_alloc(r->net->n_params * sizeof *w.best_params);
    w.curve = ev_alloc(2 * ((size_t)(epochs / o->eval_every) + 2) * sizeof *w.curve);
    int rc = 1;
    if (w.best_params && w.curve) {
        cfg->progress = on_adapt_progress;
        cfg->user = &w;
        int err = dfq_tasknet_train(r->net, encoder->n_layers, d->xa, d->ta, d->na, cfg, NULL);
        rc = err ? ev_fail(err, "adapting the encoder") : w.failed;
    }
    if (!rc && w.best_rate >= 0.0)
        memcpy(r->net->params, w.best_params, r->net->n_params * sizeof *w.best_params);
    r->best_epoch = w.best_epoch;
    r->stopped_epoch = w.stopped;
    r->check_curve = w.curve;
    r->check_n = w.curve_n;
    dfq_free(w.best_params);
    return rc;
}

/* r's rate on n images x with labels. */
static int rate_on(const ev_task *t, const ev_adapted *r, const float *x, const int *labels,
                   size_t n, int threads, double *rate)
{
    int rc = dfq_tasknet_rate(r->net, x, labels, n, t->centres, t->n_centres, t->out_dim, threads,
                              rate, NULL);
    return rc ? ev_fail(rc, "rate") : 0;
}

/* Encoder + task layers: the task layers trained alone on the training images (head_epochs),
 * then the whole net (epochs, the error back-propagated through the encoder) on the adapting
 * set, whose first train->n rows are the training images and their targets, keeping the
 * weights of the epoch with the highest rate on the check images (the training images with
 * noise of their own); rated on the test images, the training images and the check images. */
static int adapted_task_once(ev_run *run, const ev_task *t, const dfq_net *encoder,
                             const ev_dataset *train, const ev_dataset *test, const adapt_data *d,
                             const int *hidden, int n_hidden, long epochs, int start,
                             uint64_t seed, ev_adapted *r)
{
    const ev_options *o = run->o;
    double t0 = dfq_train_clock();
    memset(r, 0, sizeof *r);
    int rc = dfq_tasknet_create(&r->net, encoder, 0, hidden, n_hidden, t->out_dim, seed);
    if (rc)
        return ev_fail(rc, "combined net");
    dfq_tasknet_config cfg;
    dfq_tasknet_config_default(&cfg);
    cfg.threads = (int)o->threads;
    cfg.epochs = o->head_epochs;
    rc = dfq_tasknet_train(r->net, encoder->n_layers, train->x, d->ta, train->n, &cfg, NULL);
    if (rc)
        return ev_fail(rc, "task layers");
    if (rate_on(t, r, test->x, ev_labels_of(t, test), test->n, cfg.threads, &r->rate_head))
        return 1;
    if (epochs > 0 && !run->interrupted &&
        adapt_whole(run, t, encoder, train, d, epochs, start, &cfg, r))
        return 1;
    if (rate_on(t, r, test->x, ev_labels_of(t, test), test->n, cfg.threads, &r->rate) ||
        rate_on(t, r, train->x, ev_labels_of(t, train), train->n, cfg.threads, &r->rate_train) ||
        rate_on(t, r, d->xc, ev_labels_of(t, train), train->n, cfg.threads, &r->rate_check))
        return 1;
    r->seconds = dfq_train_clock() - t0;
    return 0;
}

/* The starts of adapted_task, the best check kept in r. */
static int adapted_starts(ev_run *run, const ev_task *t, const dfq_net *encoder,
                          const ev_dataset *train, const ev_dataset *test, const adapt_data *d,
                          const int *hidden, int n_hidden, const ev_adapt_plan *plan,
                          ev_adapted *r)
{
    const ev_options *o = run->o;
    double seconds = 0.0;
    int k = 0;
    /* a start right on every check image cannot be beaten (a later one replaces it only when
     * strictly better), so the further starts are not run */
    for (; k < plan->starts && !(k > 0 && (run->interrupted || r->rate_check >= 1.0)); k++) {
        ev_adapted c;
        int rc = adapted_task_once(run, t, encoder, train, test, d, hidden, n_hidden,
                                   plan->epochs, k + 1,
                                   dfq_autoencoder_candidate_seed((uint64_t)o->seed + 11, (int)k),
                                   &c);
        if (rc) {
            ev_adapted_free(&c);
            return rc;
        }
        seconds += c.seconds;
        ev_say(run, "%s: start %d of %ld: %.2f %% on the check images at adapting epoch %ld "
               "(training %.2f %%, test %.2f %%)", t->name, k + 1, plan->starts,
               100 * c.rate_check, c.best_epoch, 100 * c.rate_train, 100 * c.rate);
        if (k == 0 || c.rate_check > r->rate_check) {
            ev_adapted_free(r);
            *r = c;
            r->kept = k;
        } else {
            ev_adapted_free(&c);
        }
    }
    if (k + 1 == plan->starts && !run->interrupted)
        ev_say(run, "%s: start %d not run: start %d is right on every check image", t->name,
               k + 1, r->kept + 1);
    else if (k < plan->starts && !run->interrupted)
        ev_say(run, "%s: starts %d to %ld not run: start %d is right on every check image",
               t->name, k + 1, plan->starts, r->kept + 1);
    r->candidates = k;
    r->starts_planned = (int)plan->starts;
    r->seconds = seconds;
    return 0;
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
int ev_adapted_task(ev_run *run, const ev_task *t, const dfq_net *encoder,
                    const ev_dataset *train, const ev_dataset *test, const int *hidden,
                    int n_hidden, const ev_adapt_plan *plan, ev_adapted *r)
{
    const ev_options *o = run->o;
    int rc = 1;
    memset(r, 0, sizeof *r);
    /* copies of nothing but the same images would only cost time */
    long copies = o->adapt_noise > 0 && plan->epochs > 0 ? plan->copies : 0;
    size_t n = train->n, dim = t->out_dim, na = n * (size_t)(copies + 1);
    float *xa = ev_noisy_training_images(run, train, o->adapt_noise, na, n, 15);
    /* check images carry noise even when the copies do not: they are never the training images */
    float *xc = ev_noisy_training_images(run, train, o->adapt_noise > 0 ? o->adapt_noise : o->noise,
                                         n, 0, 16);
    float *targets = ev_targets_of(run, t, train), *ta = ev_alloc(na * dim * sizeof *ta);
    if (xa && xc && targets && ta) {
        for (size_t i = 0; i < na; i++)
            memcpy(ta + i * dim, targets + (i % n) * dim, dim * sizeof *ta);
        adapt_data d = {.xa = xa, .ta = ta, .xc = xc, .na = na};
        rc = adapted_starts(run, t, encoder, train, test, &d, hidden, n_hidden, plan, r);
    }
    r->copies = copies;
    dfq_free(targets);
    dfq_free(xa);
    dfq_free(xc);
    dfq_free(ta);
    return rc;
}

/* nearest[n], labels[n], pos[n] (positions 0 .. n_pos-1) -> *m. */
static int miss_stats_of(const int *nearest, const int *labels, const int *pos, size_t n,
                         size_t n_pos, ev_miss_stats *m)
{
    size_t *seen = dfq_calloc(n_pos ? n_pos : 1, sizeof *seen);
    size_t *missed = dfq_calloc(n_pos ? n_pos : 1, sizeof *missed);
    memset(m, 0, sizeof *m);
    int rc = !seen || !missed;
    if (rc)
        fprintf(stderr, EV_PROGRAM ": out of memory\n");
    for (size_t i = 0; i < n && !rc; i++) {
        seen[pos[i]]++;
        if (nearest[i] != labels[i])
            missed[pos[i]]++, m->misses++;
    }
    for (size_t p = 0; p < n_pos && !rc; p++)
        if (seen[p] >= 2 && missed[p] == seen[p])
            m->positions++, m->position_images += missed[p];
    dfq_free(seen);
    dfq_free(missed);
    return rc;
}

const char *ev_adapt_reason(const ev_adapted *a, const ev_miss_stats *m, size_t n_train,
                            const char *epochs_option)
{
    static char text[400];
    if (m->position_images * 2 >= m->misses && m->positions > 0)
        snprintf(text, sizeof text, "%zu of its %zu misses are all the test images of %zu "
                 "positions, which it places in another class whatever the noise "
                 "(adapted_test.csv): the arrangement the adapting found leaves them on the wrong "
                 "side of a border; the rest is noise. %s", m->position_images, m->misses,
                 m->positions,
                 a->rate_check >= 1.0
                     ? "Every check image is right, so the check cannot tell it from a better "
                       "arrangement; larger steps (--adapt-delta-max) may find another"
                     : "Another start of the task layers (--adapt-starts, the 2-3-2 net only) "
                       "or larger steps (--adapt-delta-max) may find another arrangement");
    else if (a->rate_train > a->rate + 0.02)
        snprintf(text, sizeof text, "the whole encoder, adapted to %zu training images (and %ld "
                 "noisier copies of each), fits them better than new noisy images", n_train,
                 a->copies);
    else
        snprintf(text, sizeof text, "the training images are not fitted either: more %s or "
                 "larger steps (--adapt-delta-max)", epochs_option);
    return text;
}

/* Every test image through both adapted nets: codes, outputs, nearest classes, misses. */
static int adapted_outputs(ev_run *run, const ev_dataset *test, ev_adapted_section *s)
{
    int threads = (int)run->o->threads, enc_layers = s->enc_layers, rc;
    if (ev_forward(s->cls.net, enc_layers, test->x, test->n, threads, &s->zcls) ||
        ev_forward(s->val.net, enc_layers, test->x, test->n, threads, &s->zval) ||
        ev_forward(s->cls.net, s->cls.net->n_layers, test->x, test->n, threads, &s->ycls) ||
        ev_forward(s->val.net, s->val.net->n_layers, test->x, test->n, threads, &s->yval))
        return 1;
    s->ncls = ev_alloc(test->n * sizeof *s->ncls);
    s->nval = ev_alloc(test->n * sizeof *s->nval);
    if (!s->ncls || !s->nval)
        return 1;
    const ev_task *tl = &run->tiles, *vl = &run->value;
    rc = dfq_tasknet_nearest(s->ycls, test->n, 2, tl->centres, tl->n_centres, s->ncls);
    if (rc)
        return ev_fail(rc, "nearest tile");
    rc = dfq_tasknet_nearest(s->yval, test->n, 1, vl->centres, vl->n_centres, s->nval);
    if (rc)
        return ev_fail(rc, "nearest value");
    if (miss_stats_of(s->ncls, test->tile, test->pos, test->n, run->P.n, &s->cls_misses) ||
        miss_stats_of(s->nval, test->value, test->pos, test->n, run->P.n, &s->val_misses))
        return 1;
    return 0;
}

int ev_adapted_compute(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                       const dfq_net *encoder, ev_adapted_section *s)
{
    const ev_options *o = run->o;
    memset(s, 0, sizeof *s);
    s->enc_layers = encoder->n_layers;
    ev_adapt_plan cls_plan = {o->adapt_epochs, o->adapt_copies, o->adapt_starts};
    ev_adapt_plan value_plan = {o->value_adapt_epochs, o->adapt_copies, 1};
    ev_say(run, "classification with the encoder adapted (task net 2-3-2)");
    if (ev_adapted_task(run, &run->tiles, encoder, train, test, H3, 1, &cls_plan, &s->cls))
        return 1;
    ev_say(run, "adapted classification: %.2f %% (task layers alone %.2f %%), %.0f s",
           100 * s->cls.rate, 100 * s->cls.rate_head, s->cls.seconds);
    ev_say(run, "optimal value with the encoder adapted (task net 2-12-1)");
    if (ev_adapted_task(run, &run->value, encoder, train, test, H12, 1, &value_plan, &s->val))
        return 1;
    ev_say(run, "adapted value: %.2f %% (task layers alone %.2f %%), %.0f s", 100 * s->val.rate,
           100 * s->val.rate_head, s->val.seconds);
    return adapted_outputs(run, test, s);
}

void ev_adapted_section_free(ev_adapted_section *s)
{
    ev_adapted_free(&s->cls);
    ev_adapted_free(&s->val);
    dfq_free(s->zcls);
    dfq_free(s->zval);
    dfq_free(s->ycls);
    dfq_free(s->yval);
    dfq_free(s->ncls);
    dfq_free(s->nval);
    memset(s, 0, sizeof *s);
}

/* ---- further rows of Table I ------------------------------------------------------------- */

/* Row k: an autoencoder of its own on n training images, the classification on its fixed and
 * its adapted features. */
static int table1_row(ev_run *run, const ev_dataset *test, const ev_dataset *sub, int k,
                      ev_table_row *row)
{
    const ev_options *o = run->o;
    int threads = (int)o->threads, rc = 1;
    ev_adapt_plan row_plan = {o->adapt_epochs, o->row_adapt_copies, 1};
    ev_ae_result ra;
    ev_adapted ar;
    memset(&ar, 0, sizeof ar);
    float *za = NULL, *zb = NULL;
    char name[64];
    snprintf(name, sizeof name, "autoencoder %ld", row->n);
    if (ev_ae_train_best(run, name, sub, test, o->row_finetune_epochs, o->row_candidates, &ra,
                         (uint64_t)o->seed + 100 + (uint64_t)k))
        goto done;
    int half = ra.encoder->n_layers;
    if (ev_forward(ra.encoder, half, sub->x, sub->n, threads, &za) ||
        ev_forward(ra.encoder, half, test->x, test->n, threads, &zb) ||
        ev_fixed_task(run, &run->tiles, za, zb, 2, sub, test, H25, 2, &row->cr_fixed, NULL) ||
        ev_adapted_task(run, &run->tiles, ra.encoder, sub, test, H3, 1, &row_plan, &ar))
        goto done;
    row->re = ra.re_noisy;
    row->cr_adapted = ar.rate;
    ev_say(run, "row %ld: test error %.3f, fixed %.2f %%, adapted %.2f %%", row->n, ra.re_noisy,
           100 * row->cr_fixed, 100 * ar.rate);
    rc = 0;
done:
    ev_adapted_free(&ar);
    dfq_free(za);
    dfq_free(zb);
    ev_ae_result_free(&ra);
    return rc;
}

int ev_table1_compute(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                      const ev_ae_section *ae,
                      const ev_fixed_section *fx, const ev_adapted_section *ad,
                      dfq_rng *rng_rows, ev_table1_section *s)
{
    const ev_options *o = run->o;
    memset(s, 0, sizeof *s);
    s->rows[s->n_rows++] = (ev_table_row){(long)train->n, "perfect", ae->ae.re_noisy,
                                          fx->cr_fixed, ad->cls.rate};
    for (int k = 0; k < o->rows.n && !run->interrupted; k++) {
        long n = o->rows.v[k];
        int perfect = n >= 1550;
        ev_say(run, "Table I row: %ld training images (%s sampling)", n,
               perfect ? "perfect" : "random");
        ev_dataset sub;
        int rc = perfect ? ev_dataset_perfect(run, &sub, (size_t)n, o->noise, rng_rows)
                         : ev_dataset_random(run, &sub, (size_t)n, o->noise, rng_rows);
        ev_table_row row = {n, perfect ? "perfect" : "random", NAN, NAN, NAN};
        if (!rc)
            rc = table1_row(run, test, &sub, k, &row);
        ev_dataset_free(&sub);
        if (rc)
            return rc;
        s->rows[s->n_rows++] = row;
    }
    return 0;
}
