/* dfq_evaluate_ae.c: dfq-evaluate's autoencoder, the paper's §V-A and §V-B: layer-wise
 * pre-training, fine-tuning with the test error every --eval-every epochs and the Fig. 5
 * snapshots of the feature space, the best of several candidates by training error, or a
 * loaded model. Fills an ev_ae_section; prints progress; writes nothing. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_autoencoder.h"
#include "dfq_autoencoder_options.h"
#include "dfq_engine.h"
#include "dfq_error.h"
#include "dfq_evaluate.h"
#include "dfq_model.h"

/* Training progress: prints, records finetune.csv's rows, the Fig. 5 snapshots and the test
 * error. A failure inside the callback stops the training and sets `failed`. */
typedef struct tracker {
    ev_run *run;
    const char *name;        /* printed */
    int candidate;           /* 1-based, the CSV's last column */
    ev_ae_section *log;      /* finetune.csv's rows go here; NULL: none */
    const dfq_net *ae;
    const ev_dataset *test;  /* NULL: the test error and snapshots are not tracked */
    dfq_engine *engine;      /* forward passes on ae (test error, codes) */
    float *recon;            /* [test n][NPIX] scratch */
    double last_print;
    int failed;
    ev_finetune_track track;
} tracker;

static void tracker_free(tracker *t)
{
    for (int k = 0; k < EV_MAX_SNAPSHOTS; k++)
        dfq_free(t->track.snap_codes[k]);
    dfq_engine_destroy(t->engine);
    dfq_free(t->track.curve);
    dfq_free(t->recon);
    memset(&t->track, 0, sizeof t->track);
    t->engine = NULL;
    t->recon = NULL;
}

static int log_row(ev_ae_section *s, const ev_progress_row *row)
{
    if (dfq_grow((void **)&s->progress, &s->progress_cap, s->progress_n + 1, 1024,
                 sizeof *s->progress)) {
        fprintf(stderr, EV_PROGRAM ": out of memory\n");
        return 1;
    }
    s->progress[s->progress_n++] = *row;
    return 0;
}

static int tracker_test_error(tracker *t, double *out)
{
    size_t n = t->test->n;
    int rc = dfq_engine_forward(t->engine, t->test->x, n, t->ae->n_layers, t->recon);
    if (rc)
        return ev_fail(rc, "forward pass");
    double s = 0.0;
    for (size_t i = 0; i < n * EV_NPIX; i++) {
        double e = (double)t->recon[i] - (double)t->test->x[i];
        s += e * e;
    }
    *out = s / (double)n;
    return 0;
}

static int tracker_snapshot(tracker *t, int k, long epoch)
{
    t->track.snap_codes[k] = ev_alloc(t->test->n * 2 * sizeof(float));
    if (!t->track.snap_codes[k])
        return 1;
    int rc = dfq_engine_forward(t->engine, t->test->x, t->test->n, t->ae->n_layers / 2,
                                t->track.snap_codes[k]);
    if (rc)
        return ev_fail(rc, "forward pass");
    t->track.snap_epoch[k] = epoch;
    return 0;
}

/* A fine-tuning epoch: the test error every --eval-every epochs, the snapshots due. */
static int tracker_finetune_epoch(tracker *t, const dfq_train_progress *p, double *test_error)
{
    const ev_options *o = t->run->o;
    ev_finetune_track *k = &t->track;
    k->epochs_done = p->epoch;
    if (t->test && (p->epoch % o->eval_every == 0 || p->epoch == p->epochs)) {
        if (tracker_test_error(t, test_error))
            return 1;
        if (!(*test_error >= k->best_test)) {
            k->best_test = *test_error;
            k->best_epoch = p->epoch;
        }
    }
    while (t->test && k->snap_next < o->snapshots.n && o->snapshots.v[k->snap_next] <= p->epoch) {
        if ((o->snapshots.v[k->snap_next] == p->epoch || p->epoch == p->epochs) &&
            tracker_snapshot(t, k->snap_next, p->epoch))
            return 1;
        k->snap_next++;
    }
    return 0;
}

int ev_progress_print(const ev_run *run, const char *name, double *last_print,
                      const dfq_train_progress *p)
{
    double now = dfq_train_clock();
    if (now - *last_print >= 10.0 || p->epoch == p->epochs || run->interrupted) {
        ev_say(run, "%s: %s %d/%d epoch %ld/%ld, train error %.3f%s", name, p->stage_name,
               p->stage, p->stages, p->epoch, p->epochs, p->error,
               run->interrupted ? " (interrupted)" : "");
        *last_print = now;
    }
    return run->interrupted;
}

static int on_progress(void *user, const dfq_train_progress *p)
{
    tracker *t = user;
    int finetune = p->stage == p->stages;
    double test_error = NAN;
    if (finetune && tracker_finetune_epoch(t, p, &test_error))
        return t->failed = 1;
    ev_progress_row row = {.stage = p->stage, .candidate = t->candidate,
                           .stage_name = p->stage_name, .epoch = p->epoch, .error = p->error,
                           .test_error = test_error, .elapsed = p->elapsed};
    if (t->log && log_row(t->log, &row))
        return t->failed = 1;
    ev_finetune_track *k = &t->track;
    if (finetune && k->curve && k->curve_n < k->curve_cap) {
        double *c = k->curve + 3 * k->curve_n++;
        c[0] = (double)p->epoch, c[1] = p->error, c[2] = test_error;
    }
    return ev_progress_print(t->run, t->name, &t->last_print, p);
}

/* After pre-training, a tracked autoencoder: the engine, the snapshot of epoch 0, the Fig. 6
 * images' reconstructions, the curve's first point. */
static int tracker_start(tracker *t, ev_ae_result *r, const ev_dataset *test, long finetune,
                         double pretrain_error, int threads)
{
    const ev_options *o = t->run->o;
    int rc = dfq_engine_create(&t->engine, r->ae, threads, 0);
    if (rc)
        return ev_fail(rc, "engine");
    t->ae = r->ae;
    t->test = test;
    t->recon = ev_alloc(test->n * EV_NPIX * sizeof(float));
    if (!t->recon)
        return 1;
    if (o->snapshots.n && o->snapshots.v[0] == 0) {
        if (tracker_snapshot(t, 0, 0))
            return 1;
        t->track.snap_next = 1;
    }
    if (ev_fig6_reconstructions(t->run, r->ae, test, &r->pre_recon))
        return 1;
    ev_progress_row row = {.stage = 0, .candidate = t->candidate, .stage_name = "pre-trained",
                           .epoch = 0, .error = pretrain_error, .test_error = r->re_pre_noisy,
                           .elapsed = r->pretrain_s};
    if (t->log && log_row(t->log, &row))
        return 1;
    t->track.curve_cap = (size_t)finetune + 1;
    t->track.curve = ev_alloc(3 * t->track.curve_cap * sizeof *t->track.curve);
    if (!t->track.curve)
        return 1;
    t->track.curve[0] = 0, t->track.curve[1] = pretrain_error, t->track.curve[2] = r->re_pre_noisy;
    t->track.curve_n = 1;
    return 0;
}

static int re_of(const dfq_net *ae, const float *x, const float *target, size_t n, int threads,
                 double *out)
{
    *out = NAN;
    int rc = dfq_autoencoder_error(ae, x, target, n, threads, out);
    return rc ? ev_fail(rc, "reconstruction error") : 0;
}

/* The reconstruction errors after training, and the encoder. */
static int ae_rate(ev_ae_result *r, const ev_dataset *train, const ev_dataset *test, int threads)
{
    if (re_of(r->ae, test->x, NULL, test->n, threads, &r->re_noisy) ||
        re_of(r->ae, test->x, test->clean, test->n, threads, &r->re_clean) ||
        re_of(r->ae, train->x, NULL, train->n, threads, &r->re_train))
        return 1;
    int rc = dfq_autoencoder_encoder(&r->encoder, r->ae);
    return rc ? ev_fail(rc, "encoder") : 0;
}

static void ae_config(const ev_options *o, dfq_autoencoder_config *cfg)
{
    *cfg = o->ae;
    cfg->finetune_epochs = 0;
    cfg->threads = (int)o->threads;
}

/* Trains an autoencoder on train (pre-training, then fine-tuning), measuring the test error
 * after each; t tracks it (its test NULL: untracked). */
static int train_ae(ev_run *run, const ev_dataset *train, const ev_dataset *test, long finetune,
                    tracker *t, ev_ae_result *r, uint64_t seed)
{
    memset(r, 0, sizeof *r);
    int rc = dfq_autoencoder_create(&r->ae, run->o->topology, seed);
    if (rc)
        return ev_fail(rc, "autoencoder");
    dfq_autoencoder_config cfg;
    ae_config(run->o, &cfg);
    cfg.progress = on_progress;
    cfg.user = t;
    int tracked = t->test != NULL;
    t->test = NULL; /* set by tracker_start after pre-training */
    dfq_autoencoder_report rep;
    double t0 = dfq_train_clock();
    rc = dfq_autoencoder_train(r->ae, train->x, train->n, &cfg, &rep);
    if (rc || t->failed)
        return rc ? ev_fail(rc, "pre-training") : 1;
    r->pretrain_s = dfq_train_clock() - t0;
    if (re_of(r->ae, test->x, NULL, test->n, cfg.threads, &r->re_pre_noisy) ||
        re_of(r->ae, test->x, test->clean, test->n, cfg.threads, &r->re_pre_clean))
        return 1;
    if (tracked && tracker_start(t, r, test, finetune, rep.pretrain_error, cfg.threads))
        return 1;
    ev_say(run, "%s: after pre-training (%.0f s): test error %.3f per image (noise-free target "
        "%.3f)", t->name, r->pretrain_s, r->re_pre_noisy, r->re_pre_clean);
    if (finetune > 0 && !run->interrupted) {
        cfg.pretrain_epochs = 0;
        cfg.finetune_epochs = finetune;
        t0 = dfq_train_clock();
        rc = dfq_autoencoder_train(r->ae, train->x, train->n, &cfg, &rep);
        if (rc || t->failed)
            return rc ? ev_fail(rc, "fine-tuning") : 1;
        r->finetune_s = dfq_train_clock() - t0;
        r->epochs_done = t->track.epochs_done;
    }
    if (ae_rate(r, train, test, cfg.threads))
        return 1;
    ev_say(run, "%s: after %ld fine-tuning epochs (%.0f s): test error %.3f per image (noise-free "
           "target %.3f), train error %.3f", t->name, r->epochs_done, r->finetune_s, r->re_noisy,
           r->re_clean, r->re_train);
    return 0;
}

void ev_ae_result_free(ev_ae_result *r)
{
    dfq_net_destroy(r->ae);
    dfq_net_destroy(r->encoder);
    dfq_free(r->pre_recon);
    memset(r, 0, sizeof *r);
}

int ev_ae_train_one(ev_run *run, const char *name, const ev_dataset *train,
                    const ev_dataset *test, long finetune, ev_ae_result *r, uint64_t seed)
{
    tracker quiet = {.run = run, .name = name, .last_print = -1e9};
    int rc = train_ae(run, train, test, finetune, &quiet, r, seed);
    tracker_free(&quiet);
    return rc;
}

/* Trains `candidates` autoencoders on train, candidate k from the initial weights of
 * dfq_autoencoder_candidate_seed(seed, k), and keeps the one with the lowest training error:
 * whether fine-tuning unfolds the feature space depends on the initial weights (one seed in
 * three fails, docs/evaluate.md), and the training error tells the outcomes apart without
 * looking at the test images. tmpl is the template of every candidate's tracker (tracked when
 * its test is set); it ends as the kept candidate's (its curve and snapshots). */
static int train_best(ev_run *run, const char *name, const ev_dataset *train,
                      const ev_dataset *test, long finetune, long candidates, tracker *tmpl,
                      ev_ae_result *r, uint64_t seed)
{
    int n = (int)candidates, rc = 0, done = 0;
    double cand_train[EV_MAX_CANDIDATES], cand_test[EV_MAX_CANDIDATES];
    tracker kept = *tmpl;
    memset(r, 0, sizeof *r);
    for (int k = 0; k < n && !(k > 0 && run->interrupted) && !rc; k++) {
        char cname[128];
        snprintf(cname, sizeof cname, n > 1 ? "%s %d/%d" : "%s", tmpl->name, k + 1, n);
        tracker t = *tmpl;
        t.name = cname;
        t.candidate = k + 1;
        ev_ae_result c;
        rc = train_ae(run, train, test, finetune, &t, &c, dfq_autoencoder_candidate_seed(seed, k));
        cand_train[k] = c.re_train;
        cand_test[k] = c.re_noisy;
        done = k + 1;
        if (!rc && (k == 0 || c.re_train < r->re_train)) { /* trackers first: engines use nets */
            tracker_free(&kept);
            ev_ae_result_free(r);
            *r = c;
            r->kept = k;
            kept = t;
            kept.name = tmpl->name;
        } else {
            tracker_free(&t);
            ev_ae_result_free(&c);
        }
    }
    r->candidates = done;
    memcpy(r->cand_train, cand_train, (size_t)done * sizeof *cand_train);
    memcpy(r->cand_test, cand_test, (size_t)done * sizeof *cand_test);
    if (!rc && n > 1)
        ev_say(run, "%s: kept candidate %d of %d (training error %.3f, test error %.3f)", name,
               r->kept + 1, r->candidates, r->re_train, r->re_noisy);
    *tmpl = kept;
    return rc;
}

int ev_ae_train_best(ev_run *run, const char *name, const ev_dataset *train,
                     const ev_dataset *test, long finetune, long candidates, ev_ae_result *r,
                     uint64_t seed)
{
    tracker quiet = {.run = run, .name = name, .last_print = -1e9};
    int rc = train_best(run, name, train, test, finetune, candidates, &quiet, r, seed);
    tracker_free(&quiet);
    return rc;
}

int ev_fig6_reconstructions(const ev_run *run, const dfq_net *ae, const ev_dataset *test,
                            float **out)
{
    float x3[3 * EV_NPIX];
    for (int k = 0; k < 3; k++)
        memcpy(x3 + k * EV_NPIX, test->x + run->fig6_index[k] * EV_NPIX, EV_NPIX * sizeof(float));
    return ev_forward(ae, ae->n_layers, x3, 3, 1, out);
}

int ev_ae_open(ev_run *run, ev_ae_section *s)
{
    const ev_options *o = run->o;
    ev_ae_result *r = &s->ae;
    memset(s, 0, sizeof *s);
    s->track.best_test = INFINITY;
    s->track.best_epoch = -1;
    if (!o->model)
        return dfq_autoencoder_topology_check(EV_PROGRAM, o->topology, NULL);
    int rc = dfq_model_load_net(o->model, NULL, &r->ae);
    if (rc)
        return ev_fail(rc, o->model);
    if (r->ae->n_layers < 2 || r->ae->n_layers % 2 || dfq_net_inputs(r->ae) != EV_NPIX ||
        dfq_net_outputs(r->ae) != EV_NPIX || dfq_net_units(r->ae, r->ae->n_layers / 2) != 2) {
        fprintf(stderr, EV_PROGRAM ": %s is not an autoencoder of 900 pixels with a 2-D code\n",
                o->model);
        return 1;
    }
    return 0;
}

/* --model: the autoencoder ev_ae_open read, its codes as the one snapshot. */
static int load_model(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                      ev_ae_section *s)
{
    const ev_options *o = run->o;
    ev_ae_result *r = &s->ae;
    int threads = (int)o->threads;
    r->re_pre_noisy = r->re_pre_clean = NAN;
    if (ae_rate(r, train, test, threads))
        return 1;
    if (ev_forward(r->encoder, r->encoder->n_layers, test->x, test->n, threads,
                   &s->track.snap_codes[0]))
        return 1;
    s->track.snap_epoch[0] = -1;
    s->track.snap_next = 1;
    ev_say(run, "model %s: test error %.3f per image", o->model, r->re_noisy);
    return 0;
}

/* The codes of the training and test images, and the Fig. 6 images after fine-tuning. */
static int ae_codes(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                    ev_ae_section *s)
{
    int threads = (int)run->o->threads;
    const dfq_net *enc = s->ae.encoder, *ae = s->ae.ae;
    for (int l = 0; l < ae->n_layers; l++)
        s->weights += ae->layers[l].n_weights;
    if (ev_forward(enc, enc->n_layers, train->x, train->n, threads, &s->ztrain) ||
        ev_forward(enc, enc->n_layers, test->x, test->n, threads, &s->ztest))
        return 1;
    return ev_fig6_reconstructions(run, ae, test, &s->recon);
}

int ev_ae_main(ev_run *run, const ev_dataset *train, const ev_dataset *test, ev_ae_section *s)
{
    const ev_options *o = run->o;
    if (o->model) {
        if (load_model(run, train, test, s))
            return 1;
    } else {
        tracker tr = {.run = run, .name = "autoencoder", .log = s, .test = test,
                      .last_print = -1e9, .track = s->track};
        int rc = train_best(run, "autoencoder", train, test, o->ae.finetune_epochs, o->candidates,
                            &tr, &s->ae, (uint64_t)o->seed);
        dfq_engine_destroy(tr.engine);
        dfq_free(tr.recon);
        s->track = tr.track; /* the kept candidate's curve and snapshots */
        if (rc)
            return rc;
    }
    return ae_codes(run, train, test, s);
}

void ev_ae_section_free(ev_ae_section *s)
{
    for (int k = 0; k < EV_MAX_SNAPSHOTS; k++)
        dfq_free(s->track.snap_codes[k]);
    dfq_free(s->track.curve);
    dfq_free(s->progress);
    dfq_free(s->ztrain);
    dfq_free(s->ztest);
    dfq_free(s->recon);
    ev_ae_result_free(&s->ae);
    memset(s, 0, sizeof *s);
}
