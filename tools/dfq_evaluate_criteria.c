/* dfq_evaluate_criteria.c: dfq-evaluate's criteria b (robustness) and d (topology) for every
 * feature space (the trained encoder, the one trained on noise-free images only, both adapted
 * encoders, the first two principal components), and Fig. 6c's clouds of noisy images of
 * four neighbouring positions. Fills an ev_criteria_section; writes nothing. */
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"
#include "dfq_evaluate.h"
#include "dfq_evaluate_pca.h"

/* codes [n][dim] of the robustness set -> both figures of criteria b and d. */
static int criteria_of(const ev_run *run, ev_criteria *c, const char *space, const float *codes,
                       size_t dim, const ev_dataset *robust)
{
    const ev_positions *P = &run->P;
    c->space = space;
    c->dim = dim;
    int rc = dfq_featspace_robustness_of(codes, robust->n, dim, robust->pos, P->n, P->neighbours,
                                         &c->rob);
    if (rc)
        return ev_fail(rc, "robustness");
    c->centroids = ev_alloc(P->n * dim * sizeof *c->centroids);
    if (!c->centroids)
        return 1;
    rc = dfq_featspace_centroids(codes, robust->n, dim, robust->pos, P->n, c->centroids, NULL);
    if (rc)
        return ev_fail(rc, "centroids");
    double *states = ev_alloc(P->n * 2 * sizeof *states);
    if (!states)
        return 1;
    for (size_t p = 0; p < P->n; p++) {
        dfq_state s = ev_position_state(run, p);
        states[2 * p] = s.x;
        states[2 * p + 1] = s.y;
    }
    rc = dfq_featspace_topology_of(c->centroids, P->n, dim, states, P->neighbours, &c->top);
    dfq_free(states);
    return rc ? ev_fail(rc, "topology") : 0;
}

/* The criteria of the feature space of net's first `layers` layers. */
static int criteria_of_net(const ev_run *run, ev_criteria_section *s, const char *space,
                           const dfq_net *net, int layers)
{
    float *z = NULL;
    int rc = ev_forward(net, layers, s->robust.x, s->robust.n, (int)run->o->threads, &z);
    if (!rc)
        rc = criteria_of(run, &s->crit[s->n_crit++], space, z, 2, &s->robust);
    dfq_free(z);
    return rc;
}

/* The robustness set (robust_samples noisy images of every position) and Fig. 6c's cloud. */
static int criteria_data(const ev_run *run, dfq_rng *rng_robust, dfq_rng *rng_cloud,
                         ev_criteria_section *s)
{
    const ev_options *o = run->o;
    const ev_positions *P = &run->P;
    size_t m = (size_t)o->robust_samples;
    int *pos = ev_alloc(P->n * m * sizeof *pos);
    if (!pos)
        return 1;
    for (size_t i = 0; i < P->n * m; i++)
        pos[i] = (int)(i % P->n);
    int rc = ev_dataset_make(run, &s->robust, P->n * m, pos, o->noise, rng_robust);
    dfq_free(pos);
    if (rc)
        return rc;
    /* Fig. 6c: four neighbouring positions, the 2 x 2 pixels around the centre of cell (2, 3). */
    size_t c = (size_t)o->cloud_samples;
    pos = ev_alloc(4 * c * sizeof *pos);
    if (!pos)
        return 1;
    int four[4] = {-1, -1, -1, -1};
    for (size_t p = 0; p < P->n; p++)
        for (int k = 0; k < 4; k++)
            if (P->px[p] == 12 + k % 2 && P->py[p] == 17 + k / 2)
                four[k] = (int)p;
    for (size_t i = 0; i < 4 * c; i++)
        pos[i] = four[i % 4];
    rc = ev_dataset_make(run, &s->cloud, 4 * c, pos, o->noise, rng_cloud);
    dfq_free(pos);
    for (size_t i = 0; i < s->cloud.n && !rc; i++)
        s->cloud.tile[i] = (int)(i % 4); /* the class of the picture: which of the four */
    return rc;
}

/* Fig. 6c's other encoder: an autoencoder trained on the noise-free images only. */
static int noise_free_encoder(ev_run *run, const ev_dataset *test, dfq_rng rng_train,
                              ev_criteria_section *s)
{
    const ev_options *o = run->o;
    ev_say(run, "autoencoder on noise-free images only (Fig. 6c)");
    ev_dataset clean_train;
    int rc = ev_dataset_perfect(run, &clean_train, run->P.n, 0.0, &rng_train);
    if (!rc)
        rc = ev_ae_train_one(run, "noise-free autoencoder", &clean_train, test,
                             o->noise_free_epochs, &s->nf, (uint64_t)o->seed + 3);
    ev_dataset_free(&clean_train);
    return rc;
}

/* Criterion b and d of the first two principal components of the training images. */
static int criteria_pca(const ev_run *run, const ev_dataset *train, ev_criteria_section *s)
{
    const ev_dataset *robust = &s->robust;
    int rc = 1;
    float *pr = ev_alloc(train->n * 2 * sizeof *pr), *pq = ev_alloc(robust->n * 2 * sizeof *pq);
    double ex2[2];
    if (pr && pq) {
        if (dfq_evaluate_pca(train->x, train->n, EV_NPIX, robust->x, robust->n, 2, pr, pq, ex2))
            fprintf(stderr, EV_PROGRAM ": PCA failed\n");
        else
            rc = criteria_of(run, &s->crit[s->n_crit++], "PCA (first 2 components)", pq, 2, robust);
    }
    dfq_free(pr);
    dfq_free(pq);
    return rc;
}

int ev_criteria_compute(ev_run *run, const ev_dataset *train, const ev_dataset *test,
                        const dfq_net *encoder, const ev_adapted_section *ad,
                        dfq_rng rng_train, dfq_rng *rng_robust, dfq_rng *rng_cloud,
                        ev_criteria_section *s)
{
    const ev_options *o = run->o;
    int threads = (int)o->threads, half = encoder->n_layers;
    memset(s, 0, sizeof *s);
    if (criteria_data(run, rng_robust, rng_cloud, s))
        return 1;
    s->have_nf = o->noise_free_epochs > 0 && !o->model;
    if (s->have_nf && noise_free_encoder(run, test, rng_train, s))
        return 1;
    if (ev_forward(encoder, half, s->cloud.x, s->cloud.n, threads, &s->zcloud) ||
        criteria_of_net(run, s, "DL (trained on noisy images)", encoder, half))
        return 1;
    if (s->have_nf &&
        (ev_forward(s->nf.encoder, half, s->cloud.x, s->cloud.n, threads, &s->zcloud_nf) ||
         criteria_of_net(run, s, "DL trained on noise-free images only", s->nf.encoder, half)))
        return 1;
    s->adapted_cls = s->n_crit;
    if (criteria_of_net(run, s, "DL adapted to the 6x6 classification", ad->cls.net, half) ||
        criteria_of_net(run, s, "DL adapted to the optimal values", ad->val.net, half))
        return 1;
    return criteria_pca(run, train, s);
}

void ev_criteria_section_free(ev_criteria_section *s)
{
    for (int k = 0; k < s->n_crit; k++)
        dfq_free(s->crit[k].centroids);
    ev_dataset_free(&s->robust);
    ev_dataset_free(&s->cloud);
    ev_ae_result_free(&s->nf);
    dfq_free(s->zcloud);
    dfq_free(s->zcloud_nf);
    memset(s, 0, sizeof *s);
}
