/* dfq_evaluate_report.c: dfq-evaluate's report writer: the CSV files and summary.md (every
 * number beside the paper's, each section's numbers, the pictures, the closing note), rendered
 * from the sections' results. Each file is made whole in memory and written atomically
 * (NAME.tmp, then renamed); summary.md is written last, so a report folder with a summary.md
 * holds the whole report. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_evaluate.h"
#include "dfq_model.h"

/* ---- files made in memory, written atomically ------------------------------------------- */

typedef struct text_file {
    FILE *f;
    char *buf;
    size_t len;
} text_file;

static FILE *text_open(text_file *t, const char *header)
{
    t->buf = NULL;
    t->len = 0;
    t->f = open_memstream(&t->buf, &t->len);
    if (!t->f)
        fprintf(stderr, EV_PROGRAM ": out of memory\n");
    else if (header)
        fprintf(t->f, "%s\n", header);
    return t->f;
}

/* Writes what t holds to DIR/name (through name.tmp) and frees it. */
static int text_commit(const ev_run *run, text_file *t, const char *name)
{
    char path[4096];
    int bad = ferror(t->f);
    bad |= fclose(t->f) != 0;
    int rc = 0;
    if (bad) {
        fprintf(stderr, EV_PROGRAM ": out of memory\n");
        rc = 1;
    } else {
        int err = dfq_model_write_file(ev_path(run, name, path, sizeof path),
                                       (const uint8_t *)t->buf, t->len);
        if (err) {
            fprintf(stderr, EV_PROGRAM ": cannot write %s: %s\n", path, dfq_strerror(err));
            rc = 1;
        }
    }
    free(t->buf); /* open_memstream's buffer comes from malloc */
    t->buf = NULL;
    t->f = NULL;
    return rc;
}

static const char *pct(double rate, char *buf)
{
    snprintf(buf, 32, "%.2f %%", 100.0 * rate);
    return buf;
}

static const char *verdict(int ok)
{
    return ok ? "reached" : "**short**";
}

/* ---- CSV files --------------------------------------------------------------------------- */

/* finetune.csv: every candidate's training epochs. */
static int csv_finetune(const ev_run *run, const ev_ae_section *s)
{
    text_file t;
    FILE *f = text_open(&t, "stage,stage_name,epoch,train_error_per_image,test_error_per_image,"
                            "elapsed_s,candidate");
    if (!f)
        return 1;
    for (size_t i = 0; i < s->progress_n; i++) {
        const ev_progress_row *p = &s->progress[i];
        fprintf(f, "%d,%s,%ld,%.6f,%.6f,%.3f,%d\n", p->stage, p->stage_name, p->epoch, p->error,
                p->test_error, p->elapsed, p->candidate);
    }
    return text_commit(run, &t, "finetune.csv");
}

/* codes_test.csv and adapted_test.csv: every test image. */
static int csv_test_images(const ev_run *run, const ev_results *r)
{
    const ev_dataset *test = &r->test;
    const ev_adapted_section *ad = &r->adapted;
    const float *z = r->ae.ztest;
    text_file t;
    FILE *f = text_open(&t, "x,y,tile,optimal_steps,feature1,feature2");
    if (!f)
        return 1;
    for (size_t i = 0; i < test->n; i++) {
        dfq_state s = ev_position_state(run, (size_t)test->pos[i]);
        fprintf(f, "%.2f,%.2f,%d,%d,%.6f,%.6f\n", s.x, s.y, test->tile[i], test->value[i],
                z[2 * i], z[2 * i + 1]);
    }
    if (text_commit(run, &t, "codes_test.csv"))
        return 1;
    f = text_open(&t, "x,y,tile,optimal_steps,class_feature1,class_feature2,class_output1,"
                      "class_output2,class_nearest,value_feature1,value_feature2,value_output,"
                      "value_nearest");
    if (!f)
        return 1;
    for (size_t i = 0; i < test->n; i++) {
        dfq_state s = ev_position_state(run, (size_t)test->pos[i]);
        fprintf(f, "%.2f,%.2f,%d,%d,%.6f,%.6f,%.6f,%.6f,%d,%.6f,%.6f,%.6f,%d\n", s.x, s.y,
                test->tile[i], test->value[i], ad->zcls[2 * i], ad->zcls[2 * i + 1],
                ad->ycls[2 * i], ad->ycls[2 * i + 1], ad->ncls[i], ad->zval[2 * i],
                ad->zval[2 * i + 1], ad->yval[i], ad->nval[i]);
    }
    return text_commit(run, &t, "adapted_test.csv");
}

/* adapt.csv: every check of every adapting run, as the run collected them. */
static int csv_adapt(ev_run *run)
{
    text_file t;
    FILE *f = text_open(&t, "task,training_images,start,epoch,train_error,check_rate");
    if (!f)
        return 1;
    fflush(run->adapt_csv);
    if (run->adapt_len)
        fwrite(run->adapt_text, 1, run->adapt_len, f);
    return text_commit(run, &t, "adapt.csv");
}

/* reconstruction.csv and table1.csv. */
static int csv_reconstruction_table1(const ev_run *run, const ev_results *r)
{
    const ev_ae_result *a = &r->ae.ae;
    const ev_table1_section *t1 = &r->table1;
    text_file t;
    FILE *f = text_open(&t, "stage,target,test_error_per_image,paper");
    if (!f)
        return 1;
    fprintf(f, "pre-training,noisy image,%.4f,%.1f\n", a->re_pre_noisy, PAPER_RE_PRETRAIN);
    fprintf(f, "pre-training,noise-free image,%.4f,\n", a->re_pre_clean);
    fprintf(f, "fine-tuning,noisy image,%.4f,%.1f\n", a->re_noisy, PAPER_RE_FINAL);
    fprintf(f, "fine-tuning,noise-free image,%.4f,\n", a->re_clean);
    if (text_commit(run, &t, "reconstruction.csv"))
        return 1;
    f = text_open(&t, "samples,sampling,test_error_per_image,cr_fixed,cr_adapted");
    if (!f)
        return 1;
    for (int k = 0; k < t1->n_rows; k++)
        fprintf(f, "%ld,%s,%.4f,%.4f,%.4f\n", t1->rows[k].n, t1->rows[k].sampling, t1->rows[k].re,
                t1->rows[k].cr_fixed, t1->rows[k].cr_adapted);
    for (int k = 0; k < 3; k++)
        fprintf(f, "PCA %d,perfect,,%.4f,\n", EV_PCA_COMPONENTS[k], r->fixed.pca_rate[k]);
    return text_commit(run, &t, "table1.csv");
}

/* pca.csv and tasks.csv. */
static int csv_pca_tasks(const ev_run *run, const ev_results *r)
{
    const ev_fixed_section *fx = &r->fixed;
    const ev_adapted_section *ad = &r->adapted;
    text_file t;
    FILE *f = text_open(&t, "component,explained_variance,cumulative");
    if (!f)
        return 1;
    double cum = 0;
    for (int k = 0; k < EV_PCA_MAX; k++) {
        cum += fx->explained[k];
        fprintf(f, "%d,%.6f,%.6f\n", k + 1, fx->explained[k], cum);
    }
    if (text_commit(run, &t, "pca.csv"))
        return 1;
    f = text_open(&t, "task,features,net,train_rate,test_rate,paper");
    if (!f)
        return 1;
    fprintf(f, "6x6 tiles,DL fixed,2-25-25-2,%.4f,%.4f,%.4f\n", fx->cr_fixed_train, fx->cr_fixed,
            PAPER_CR_FIXED);
    for (int k = 0; k < 3; k++)
        fprintf(f, "6x6 tiles,PCA %d,%d-25-25-2,%.4f,%.4f,\n", EV_PCA_COMPONENTS[k],
                EV_PCA_COMPONENTS[k], fx->pca_rate_train[k], fx->pca_rate[k]);
    fprintf(f, "6x6 tiles,DL adapted,2-3-2,%.4f,%.4f,%.4f\n", ad->cls.rate_train, ad->cls.rate,
            PAPER_CR_ADAPTED);
    fprintf(f, "optimal value,DL fixed,2-17-17-1,%.4f,%.4f,%.4f\n", fx->value_fixed_train,
            fx->value_fixed, PAPER_VALUE_FIXED);
    fprintf(f, "optimal value,DL adapted,2-12-1,%.4f,%.4f,%.4f\n", ad->val.rate_train, ad->val.rate,
            PAPER_VALUE_ADAPTED);
    return text_commit(run, &t, "tasks.csv");
}

static int csv_criteria(const ev_run *run, const ev_criteria_section *cr)
{
    text_file t;
    FILE *f = text_open(&t, "feature_space,robustness_ratio,identification_under_noise,"
                            "mean_spread,mean_neighbour_distance,knn_preservation,"
                            "knn_chance,rank_correlation");
    if (!f)
        return 1;
    for (int k = 0; k < cr->n_crit; k++) {
        const ev_criteria *c = &cr->crit[k];
        fprintf(f, "%s,%.4f,%.4f,%.6f,%.6f,%.4f,%.4f,%.4f\n", c->space, c->rob.ratio,
                c->rob.identification, c->rob.spread, c->rob.neighbour_distance,
                c->top.knn_preservation, c->top.chance, c->top.rank_correlation);
    }
    return text_commit(run, &t, "criteria.csv");
}

/* ---- summary.md -------------------------------------------------------------------------- */

/* What the closing note and the main table judge. */
typedef struct verdicts {
    int re_ok, fixed_ok, adapt_ok, vf_ok, va_ok, pca_ok;
} verdicts;

static verdicts verdicts_of(const ev_results *r)
{
    const ev_fixed_section *fx = &r->fixed;
    verdicts v = {.re_ok = r->ae.ae.re_noisy <= PAPER_RE_FINAL,
                  .fixed_ok = fx->cr_fixed >= PAPER_CR_FIXED,
                  .adapt_ok = r->adapted.cls.rate >= PAPER_CR_ADAPTED,
                  .vf_ok = fx->value_fixed >= PAPER_VALUE_FIXED,
                  .va_ok = r->adapted.val.rate >= PAPER_VALUE_ADAPTED,
                  .pca_ok = fx->pca_rate[0] < fx->cr_fixed && fx->pca_rate[1] < fx->cr_fixed};
    return v;
}

static void md_intro(FILE *md, const ev_run *run, int argc, char **argv, const ev_results *r)
{
    fprintf(md, "# Evaluation of a learned feature space: the paper's section V\n\n");
    fprintf(md, "Written by `" EV_PROGRAM "`");
    for (int i = 1; i < argc; i++)
        fprintf(md, " %s", argv[i]);
    fprintf(md, ". Lange & Riedmiller (2010), section V, reproduced on the grid world of "
            "docs/world.md.\n\n");
    fprintf(md, "Data: perfect sampling, %zu training and %zu test images of %d x %d pixels, noise "
            "sigma = %g, 8-bit as on the wire; image i shows the agent at free position i mod %zu "
            "(pixel centres); the test images are new noise draws. Seed %ld.\n\n",
            r->train.n, r->test.n, EV_SIDE, EV_SIDE, run->o->noise, run->P.n, run->o->seed);
}

static void md_main_table(FILE *md, const ev_run *run, const ev_results *r, const verdicts *v)
{
    const ev_ae_result *a = &r->ae.ae;
    const ev_fixed_section *fx = &r->fixed;
    const ev_adapted_section *ad = &r->adapted;
    const ev_criteria_section *cr = &r->criteria;
    char b1[32], b2[32];
    int re_ok = v->re_ok, fixed_ok = v->fixed_ok, adapt_ok = v->adapt_ok, vf_ok = v->vf_ok;
    int va_ok = v->va_ok;
    fprintf(md, "## Main table\n\n"
                "| quantity (paper section) | ours | paper | |\n| --- | --- | --- | --- |\n");
    fprintf(md, "| reconstruction error per test image after pre-training (V-A) "
                "| %.2f | %.0f | %s |\n", a->re_pre_noisy, PAPER_RE_PRETRAIN,
            isnan(a->re_pre_noisy) ? "not trained here"
                                   : verdict(a->re_pre_noisy <= PAPER_RE_PRETRAIN));
    fprintf(md, "| reconstruction error per test image after fine-tuning (V-A) "
                "| %.2f | %.1f | %s |\n", a->re_noisy, PAPER_RE_FINAL, verdict(re_ok));
    fprintf(md, "| ... the same against the noise-free images | %.2f | – | |\n", a->re_clean);
    fprintf(md, "| 6x6 classification, task net 2-25-25-2 on fixed features (V-C) "
                "| %s | %s | %s |\n", pct(fx->cr_fixed, b1), pct(PAPER_CR_FIXED, b2),
            verdict(fixed_ok));
    for (int k = 0; k < 3; k++) {
        const char *as_paper =
            k < 2 ? (fx->pca_rate[k] < fx->cr_fixed ? "worse, as in the paper" : "**not worse**")
                  : (fx->pca_rate[k] > fx->cr_fixed ? "better, as in the paper"
                                                    : "not better than our DL");
        fprintf(md, "| ... the same on the first %d principal components (V-D) "
                    "| %s | %s than DL | %s |\n", EV_PCA_COMPONENTS[k], pct(fx->pca_rate[k], b1),
                k < 2 ? "worse" : "better", as_paper);
    }
    fprintf(md, "| variance explained by the first two principal components (V-D) "
                "| %s | 6 %% | |\n", pct(fx->explained[0] + fx->explained[1], b1));
    fprintf(md, "| 6x6 classification, encoder adapted, task net 2-3-2 (V-E) | %s | %s | %s |\n",
            pct(ad->cls.rate, b1), pct(PAPER_CR_ADAPTED, b2), verdict(adapt_ok));
    fprintf(md, "| optimal value, fixed encoder, task net 2-17-17-1 (V-F) | %s | %s | %s |\n",
            pct(fx->value_fixed, b1), pct(PAPER_VALUE_FIXED, b2), verdict(vf_ok));
    fprintf(md, "| optimal value, encoder adapted, task net 2-12-1 (V-F) | %s | %s | %s |\n",
            pct(ad->val.rate, b1), pct(PAPER_VALUE_ADAPTED, b2), verdict(va_ok));
    fprintf(md, "| robustness: noise spread / neighbour distance (criterion b) "
                "| %.3f | – | below 1: narrow clusters |\n", cr->crit[0].rob.ratio);
    fprintf(md, "| identification under noise: nearest to own position's centroid (b) "
                "| %s | – | |\n", pct(cr->crit[0].rob.identification, b1));
    fprintf(md, "| topology: grid neighbours among nearest codes (criterion d) "
                "| %s | – | chance %s |\n", pct(cr->crit[0].top.knn_preservation, b1),
            pct(cr->crit[0].top.chance, b2));
    fprintf(md, "| topology: rank correlation of distances, world vs features (d) "
                "| %.3f | – | |\n\n", cr->crit[0].top.rank_correlation);

    fprintf(md, "Rates are on the %zu test images; a classification is correct when the output is "
        "closer to the centre of the correct tile than to the centre of any other of the 36 tiles; "
        "a value is correct when the output is closer to the correct optimal value than to any "
        "other of 0, -1, ..., -10. Targets are scaled into [0.1, 0.9] for the sigmoid outputs "
        "(coordinate c -> 0.1 + 0.8 c / 6, value v -> 0.1 + 0.8 (-v) / 10). Inputs of task nets on "
        "fixed features (codes or principal components) are standardised with the training "
        "set's mean and standard deviation.\n\n", r->test.n);
}

static void md_reconstruction(FILE *md, const ev_run *run, const ev_results *r)
{
    const ev_options *o = run->o;
    const ev_ae_result *a = &r->ae.ae;
    fprintf(md, "## Reconstruction (V-A)\n\n");
    fprintf(md, "Autoencoder `%s`: %d layers, %zu weights + %zu biases = %zu connections (encoder "
        "%zu); receptive fields as in dfq_layer.h (corner-aligned, clipped windows; the paper's "
        "\"more than 350 000\" counts unclipped windows).\n\n", o->model ? o->model : o->topology,
        a->ae->n_layers, r->ae.weights, a->ae->n_params - r->ae.weights, a->ae->n_params,
        a->encoder->n_params);
    if (!o->model)
        fprintf(md, "Training: %ld RProp (iRprop-) epochs per pair of receptive-field or "
            "convolution layers and %ld per dense pair, initial step %g (%.0f s), then %ld "
            "fine-tuning epochs of the whole net with initial step %g (%.0f s); full batch of %zu "
            "images. Error per image = sum of squares over the 900 pixels. Curve: finetune.csv.\n"
            "\n", o->ae.pretrain_epochs_local >= 0 ? o->ae.pretrain_epochs_local
                                                    : o->ae.pretrain_epochs,
            o->ae.pretrain_epochs, (double)o->ae.rprop.delta0, a->pretrain_s, a->epochs_done,
            (double)o->ae.finetune_rprop.delta0,
            a->finetune_s, r->train.n);
    if (!o->model && a->candidates > 1) {
        fprintf(md, "%d candidates trained so, each from other initial weights; kept: candidate "
            "%d, the lowest training error (the test error is reported, not used to choose):\n\n| "
            "candidate | training error | test error |\n| --- | --- | --- |\n", a->candidates,
            a->kept + 1);
        for (int k = 0; k < a->candidates; k++)
            fprintf(md, "| %d%s | %.3f | %.3f |\n", k + 1, k == a->kept ? " (kept)" : "",
                a->cand_train[k], a->cand_test[k]);
        fprintf(md, "\n");
    }
    fprintf(md, "| test error per image | against the noisy image | against the noise-free image "
        "|\n| --- | --- | --- |\n| after pre-training | %.3f (paper 17) | %.3f |\n| after "
        "fine-tuning | %.3f (paper 7.3) | %.3f |\n\n", a->re_pre_noisy, a->re_pre_clean,
        a->re_noisy, a->re_clean);
    if (isfinite(r->ae.track.best_test))
        fprintf(md, "The test error was measured every %ld epochs; its lowest value was %.3f at "
            "epoch %ld.\n\n![fine-tuning curve](fig_finetune.png)\n\n", o->eval_every,
            r->ae.track.best_test, r->ae.track.best_epoch);
    fprintf(md, "Training-set error after fine-tuning: %.3f. The noise alone costs about 4 per "
        "image against the noisy image (clipped N(0, 0.01) on 900 pixels), so no reconstruction "
        "can score much below it.\n\n", a->re_train);
    fprintf(md, "Fig. 6 a-b (rows: three test images; columns: noisy observation, "
        "%sreconstruction after fine-tuning, noise-free image):\n\n![Fig. 6 "
        "a-b](fig6ab_reconstructions.png)\n\n",
        a->pre_recon ? "reconstruction after pre-training, " : "");
}

static void md_fig5(FILE *md, const ev_run *run, const ev_results *r)
{
    const ev_options *o = run->o;
    char fig5_list[1024] = "";
    for (int k = 0; k < ev_fig5_count(run); k++) {
        char file[64], title[128];
        if (!ev_fig5_name(run, &r->ae, k, file, sizeof file, title, sizeof title))
            continue;
        size_t len = strlen(fig5_list);
        snprintf(fig5_list + len, sizeof fig5_list - len, "%s![%s](%s)", len ? " " : "", file,
            file);
    }
    fprintf(md, "## The feature space as it unfolds (V-B, Fig. 5)\n\nTest images in the 2-D "
        "feature space, marked by the tile of the 6 x 6 tiling they fall in (key beside each "
        "plot), at fine-tuning epochs");
    for (int k = 0; k < o->snapshots.n; k++)
        if (r->ae.track.snap_codes[k])
            fprintf(md, " %ld", r->ae.track.snap_epoch[k]);
    fprintf(md, " (0: after pre-training):\n\n%s\n\n", fig5_list);
}

static void md_table1(FILE *md, const ev_run *run, const ev_results *r)
{
    const ev_options *o = run->o;
    const ev_fixed_section *fx = &r->fixed;
    const ev_table1_section *t1 = &r->table1;
    char b1[32], b2[32], b3[32];
    fprintf(md, "## Classification on fixed features and PCA (V-C, V-D, Table I)\n\n");
    fprintf(md, "| features | samples | sampling | test RE | CR fixed | CR adapted |\n"
        "| --- | --- | --- | --- | --- | --- |\n");
    for (int k = 0; k < t1->n_rows; k++)
        fprintf(md, "| DL | %ld | %s | %.2f | %s | %s |\n", t1->rows[k].n, t1->rows[k].sampling,
            t1->rows[k].re, pct(t1->rows[k].cr_fixed, b1), pct(t1->rows[k].cr_adapted, b2));
    for (int k = 0; k < 3; k++)
        fprintf(md, "| PCA %d | %zu | perfect | – | %s | – |\n", EV_PCA_COMPONENTS[k], r->train.n,
            pct(fx->pca_rate[k], b1));
    fprintf(md, "\nThe paper's Table I: DL with 3100 samples 80.10 %% fixed, 99.46 %% adapted; "
        "its adapted column over its DL rows reads 40.86 %%, 80.87 %%, 91.59 %%, 99.46 %% (the "
        "sample counts of its smaller rows are not legible in our copy of the text, so ours are "
        "our own choice); PCA 2 and 4 worse than DL, PCA 10 better. Like the paper, rows below "
        "1550 samples draw positions at random; each row trains an autoencoder of its own on its "
        "samples (the best of %ld candidates by training error; the main row: of %ld) and is "
        "tested on the same %zu test images.\n\n", o->row_candidates, o->candidates, r->test.n);
    double cum2 = fx->explained[0] + fx->explained[1];
    double cum4 = cum2 + fx->explained[2] + fx->explained[3], cum10 = 0;
    for (int k = 0; k < EV_PCA_MAX; k++)
        cum10 += fx->explained[k];
    fprintf(md, "PCA (OpenCV cv::PCA on the %zu training images): the first 2 components explain "
        "%s of the variance (paper: 6 %%), the first 4 %s, the first 10 %s (pca.csv).\n\n![Fig. "
        "7](fig7_pca.png)\n\n", r->train.n, pct(cum2, b1), pct(cum4, b2), pct(cum10, b3));
}

/* "start 2 of 2, epoch 1450, 99.58 % on the check images", with why adapting or the starts
 * ended early, or that nothing adapted. */
static void kept_text(const ev_adapted *a, char *text, size_t size)
{
    if (a->best_epoch <= 0) {
        snprintf(text, size, "no adapting epoch, %.2f %% on the check images", 100 * a->rate_check);
        return;
    }
    int skipped = a->candidates < a->starts_planned, perfect = a->rate_check >= 1.0;
    snprintf(text, size, "start %d of %d, epoch %ld, %.2f %% on the check images%s%s", a->kept + 1,
             a->starts_planned, a->best_epoch, 100 * a->rate_check,
             perfect && a->stopped_epoch > 0 ? ": right on every one, so adapting stopped there"
             : perfect                      ? ": right on every one"
                                            : "",
             skipped && perfect ? " and the other starts were not run"
             : skipped          ? " (interrupted before the other starts)"
                                : "");
}

static void md_adapted(FILE *md, const ev_run *run, const ev_results *r)
{
    const ev_options *o = run->o;
    const ev_fixed_section *fx = &r->fixed;
    const ev_adapted_section *ad = &r->adapted;
    char b1[32], b2[32], b3[32];
    int have_adapt_plot = ad->cls.check_n > 0 || ad->val.check_n > 0;
    fprintf(md, "## Adapted encoders (V-E, V-F, Figs. 8-10)\n\n");
    char kept_cls[192], kept_val[192], rows_text[160] = "";
    kept_text(&ad->cls, kept_cls, sizeof kept_cls);
    kept_text(&ad->val, kept_val, sizeof kept_val);
    if (o->rows.n > 0)
        snprintf(rows_text, sizeof rows_text, " Table I's further rows adapt with one start and "
            "%ld noisy copies (--row-adapt-copies) for up to %ld epochs.",
            o->adapt_noise > 0 ? o->row_adapt_copies : 0L, o->adapt_epochs);
    fprintf(md, "A task net with 3 hidden units attached to the encoder (2-3-2): its layers "
        "trained alone for %ld epochs (test rate %s), then the whole net for up to %ld epochs "
        "with the error back-propagated through the encoder, RProp initial step %g, largest %g: "
        "%s on the test images (%s on the training images), %.0f s. While adapting, each training "
        "image is used with %ld copies of it carrying further noise of sigma %g (noise injection: "
        "the whole encoder otherwise learns the noise of the %zu training images). Every %ld "
        "adapting epochs the combined net is rated on the check images, one more copy of the "
        "training images with noise of its own, never trained on, and the weights of the best "
        "check are kept (early stopping); of %d starts of the task layers (--adapt-starts) the "
        "one with the best check is kept (kept here: %s; adapt.csv, the picture below). The test "
        "images are never used to choose.\n\n", o->head_epochs, pct(ad->cls.rate_head, b1),
        o->adapt_epochs, o->adapt_delta0, o->adapt_delta_max, pct(ad->cls.rate, b2),
        pct(ad->cls.rate_train, b3), ad->cls.seconds, ad->cls.copies, o->adapt_noise, r->train.n,
        o->eval_every, ad->cls.starts_planned, kept_cls);
    fprintf(md, "Optimal state values: fixed encoder with a 2-17-17-1 task net %s (paper 78.65 "
        "%%); encoder adapted with a 2-12-1 task net %s (paper 99.45 %%; its layers alone: %s; up "
        "to %ld adapting epochs with %ld noisy copies, kept: %s; %.0f s).%s\n\n%s",
        pct(fx->value_fixed, b1), pct(ad->val.rate, b2), pct(ad->val.rate_head, b3),
        o->value_adapt_epochs, ad->val.copies, kept_val, ad->val.seconds, rows_text,
        have_adapt_plot ? "The rate on the check images while adapting (the kept start of each "
                          "net):\n\n![adapting](fig_adapt.png)\n\n" : "");
    fprintf(md, "Before and after adapting to the classification (test images by tile), and the "
        "grid of the cell centres mapped into the feature space (Fig. 9):\n\n![Fig. 8 "
        "before](fig8_class_before.png) ![Fig. 8 after](fig8_class_after.png)\n\n![Fig. 9 "
        "before](fig9_topology_before.png) ![Fig. 9 after](fig9_topology_after.png)\n\nBefore and "
        "after adapting to the optimal values (class k = optimal value -k; the paper's Fig. 10: "
        "the feature space contracts to a band ordered by value):\n\n![Fig. 10 "
        "before](fig10_value_before.png) ![Fig. 10 after](fig10_value_after.png)\n\n");
}

static void md_criteria(FILE *md, const ev_run *run, const ev_results *r)
{
    const ev_options *o = run->o;
    const ev_criteria_section *cr = &r->criteria;
    char b1[32], b2[32], b3[32];
    fprintf(md, "## Robustness and topology (criteria b, d; Fig. 6c)\n\n");
    fprintf(md, "Robustness: %ld noisy images of every one of the %zu positions (new noise). For a "
        "position, the spread is the RMS distance of its codes from their centroid and the "
        "neighbour distance the mean distance of its centroid from those of its grid neighbours "
        "(one pixel = 0.2 m away); the figure is the median ratio over positions (below 1: the "
        "cloud under noise is narrower than the step to the next position). Identification: the "
        "fraction of codes closer to their own centroid than to every neighbour's. Topology: "
        "for each position with n grid neighbours, the fraction of its n nearest centroids in "
        "feature space that are grid neighbours (k-NN preservation; chance level beside it), and "
        "the Spearman rank correlation of world distances with feature distances over all pairs "
        "of positions.\n\n", o->robust_samples, run->P.n);
    fprintf(md, "| feature space | spread / neighbour distance | identification under noise | "
        "k-NN preservation (chance) | rank correlation |\n| --- | --- | --- | --- | --- |\n");
    for (int k = 0; k < cr->n_crit; k++)
        fprintf(md, "| %s | %.3f | %s | %s (%s) | %.3f |\n", cr->crit[k].space,
            cr->crit[k].rob.ratio, pct(cr->crit[k].rob.identification, b1),
            pct(cr->crit[k].top.knn_preservation, b2), pct(cr->crit[k].top.chance, b3),
            cr->crit[k].top.rank_correlation);
    fprintf(md, "\nFig. 6c: %ld noisy images of each of four neighbouring positions (pixels "
        "(12,17), (13,17), (12,18), (13,18), around the centre of cell (2, 3)), through an "
        "encoder trained only on the %zu noise-free images (left; the paper: fraying, overlapping "
        "clusters spread over a quarter of the feature space) and through the encoder trained on "
        "noisy images (right).\n\n", o->cloud_samples, run->P.n);
    if (cr->have_nf)
        fprintf(md, "Noise-free encoder: test error %.2f per image against the noisy test "
            "images.\n\n![Fig. 6c noise-free encoder](fig6c_noise_free_encoder.png) ",
            cr->nf.re_noisy);
    fprintf(md, "![Fig. 6c noisy encoder](fig6c_noisy_encoder.png)\n\n");
}

static void md_closing(FILE *md, const ev_run *run, const ev_results *r, const verdicts *v)
{
    const ev_options *o = run->o;
    const ev_ae_result *a = &r->ae.ae;
    const ev_fixed_section *fx = &r->fixed;
    const ev_adapted_section *ad = &r->adapted;
    const ev_criteria_section *cr = &r->criteria;
    int re_ok = v->re_ok, fixed_ok = v->fixed_ok, adapt_ok = v->adapt_ok, vf_ok = v->vf_ok;
    int va_ok = v->va_ok, pca_ok = v->pca_ok;
    fprintf(md, "## Closing note\n\n");
    int all = re_ok && fixed_ok && adapt_ok && vf_ok && va_ok && pca_ok;
    if (all)
        fprintf(md, "Every number of the paper's section V in the main table is reached or "
            "beaten.\n\n");
    else {
        fprintf(md, "Short of the paper:\n\n");
        if (!re_ok && isfinite(r->ae.track.best_test) && r->ae.track.best_epoch < a->epochs_done)
            fprintf(md, "- reconstruction error %.2f > 7.3. The test error was lowest, %.2f, at "
                "fine-tuning epoch %ld and rose afterwards while the training error kept falling "
                "(to %.2f): the net fits the noise of its %zu training images, and its encoder "
                "maps new noisy images of a position to other codes (robustness ratio %.2f "
                "above). Bounding the RProp step (--finetune-delta-max) slows this overfitting "
                "but does not stop it.\n", a->re_noisy, r->ae.track.best_test,
                r->ae.track.best_epoch, a->re_train, r->train.n, cr->crit[0].rob.ratio);
        else if (!re_ok)
            fprintf(md, "- reconstruction error %.2f > 7.3 (training error %.2f): the test error "
                "was still falling after %ld fine-tuning epochs (finetune.csv); more epochs would "
                "lower it.\n", a->re_noisy, a->re_train, a->epochs_done);
        if (!fixed_ok)
            fprintf(md, "- fixed-feature classification %.2f %% < 80.10 %%: the feature space is "
                "folded (k-NN preservation %.0f %%, rank correlation %.2f; Figs. 5, 9), so tiles "
                "overlap, and noise moves codes across tile borders (identification under noise "
                "%.0f %%).\n", 100 * fx->cr_fixed, 100 * cr->crit[0].top.knn_preservation,
                cr->crit[0].top.rank_correlation, 100 * cr->crit[0].rob.identification);
        if (!adapt_ok)
            fprintf(md, "- adapted classification %.2f %% < 99.46 %% after up to %ld adapting "
                "epochs (%.2f %% on the training images): %s.\n", 100 * ad->cls.rate,
                o->adapt_epochs, 100 * ad->cls.rate_train,
                ev_adapt_reason(&ad->cls, &ad->cls_misses, r->train.n, "--adapt-epochs"));
        if (!vf_ok)
            fprintf(md, "- fixed-encoder value regression %.2f %% < 78.65 %%, for the same "
                "folds.\n", 100 * fx->value_fixed);
        if (!va_ok)
            fprintf(md, "- adapted value regression %.2f %% < 99.45 %% after up to %ld adapting "
                "epochs (%.2f %% on the training images): %s.\n", 100 * ad->val.rate,
                o->value_adapt_epochs, 100 * ad->val.rate_train,
                ev_adapt_reason(&ad->val, &ad->val_misses, r->train.n, "--value-adapt-epochs"));
        if (!pca_ok)
            fprintf(md, "- PCA with 2 or 4 components was not worse than our 2-D features.\n");
        fprintf(md, "\nSmall settings (as in the short test) are expected to fall short; the "
            "default settings are the reproduction.\n\n");
    }
    fprintf(md, "Run time %.0f s wall clock, %.0f s CPU time (all threads), %s; load average %.2f "
            "when it started, %.2f at the end%s.\n", r->elapsed, r->cpu,
            o->threads ? "the given threads" : "one thread per processor", r->load0, r->load1,
            run->interrupted ? "; interrupted with Ctrl-C" : "");
}

/* summary.md: the main table first, then each section, the closing note, the run time. */
static int write_summary(const ev_run *run, int argc, char **argv, const ev_results *r)
{
    text_file t;
    FILE *md = text_open(&t, NULL);
    if (!md)
        return 1;
    verdicts v = verdicts_of(r);
    md_intro(md, run, argc, argv, r);
    md_main_table(md, run, r, &v);
    md_reconstruction(md, run, r);
    md_fig5(md, run, r);
    md_table1(md, run, r);
    md_adapted(md, run, r);
    md_criteria(md, run, r);
    md_closing(md, run, r, &v);
    return text_commit(run, &t, "summary.md");
}

int ev_report_write(ev_run *run, int argc, char **argv, const ev_results *r)
{
    if (csv_finetune(run, &r->ae) || csv_test_images(run, r) || csv_adapt(run) ||
        csv_reconstruction_table1(run, r) || csv_pca_tasks(run, r) ||
        csv_criteria(run, &r->criteria) || ev_figures_write(run, r))
        return 1;
    return write_summary(run, argc, argv, r);
}
