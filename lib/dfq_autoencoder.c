/* dfq_autoencoder.c: topology parsing, layer-wise pre-training and fine-tuning of deep
 * autoencoders (dfq_autoencoder.h). */
#include "dfq_autoencoder.h"

#include <stdlib.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

typedef struct unit_layer {
    int w, h;
    int kind, window; /* of the connection from the previous unit layer */
} unit_layer;

/* Parses one non-negative decimal integer; returns the position after it, or NULL. */
static const char *parse_int(const char *p, int *value)
{
    if (*p < '0' || *p > '9')
        return NULL;
    long v = 0;
    while (*p >= '0' && *p <= '9') {
        v = v * 10 + (*p++ - '0');
        if (v > 1 << 24)
            return NULL;
    }
    *value = (int)v;
    return p;
}

static int parse_units(const char *text, unit_layer *units, int max_units, int *n_units)
{
    if (strcmp(text, "lange2010") == 0)
        text = DFQ_TOPOLOGY_LANGE2010;
    int n = 0;
    const char *p = text;
    for (;;) {
        if (n == max_units)
            return DFQ_ERR_INVALID;
        unit_layer u = {.kind = DFQ_LAYER_DENSE, .window = 0};
        if (*p == 'r' || *p == 'c') {
            if (n == 0)
                return DFQ_ERR_INVALID;
            u.kind = *p == 'r' ? DFQ_LAYER_RECEPTIVE : DFQ_LAYER_CONV;
            if (!(p = parse_int(p + 1, &u.window)) || *p++ != ':')
                return DFQ_ERR_INVALID;
        }
        if (!(p = parse_int(p, &u.w)))
            return DFQ_ERR_INVALID;
        u.h = 1;
        int grid = 0;
        if (*p == 'x') {
            grid = 1;
            if (!(p = parse_int(p + 1, &u.h)))
                return DFQ_ERR_INVALID;
        }
        if (u.w < 1 || u.h < 1)
            return DFQ_ERR_INVALID;
        if (u.kind != DFQ_LAYER_DENSE && (!grid || units[n - 1].h < 1))
            return DFQ_ERR_INVALID;
        units[n++] = u;
        if (*p == '\0')
            break;
        if (*p++ != ',')
            return DFQ_ERR_INVALID;
    }
    if (n < 2)
        return DFQ_ERR_INVALID;
    *n_units = n;
    return DFQ_OK;
}

int dfq_topology_parse(const char *topology, dfq_layer_spec *specs, int max_layers, int *n_layers)
{
    if (!topology || !specs || !n_layers)
        return DFQ_ERR_INVALID;
    unit_layer units[DFQ_TOPOLOGY_MAX_LAYERS / 2 + 1];
    int n_units = 0;
    int rc = parse_units(topology, units, DFQ_TOPOLOGY_MAX_LAYERS / 2 + 1, &n_units);
    if (rc)
        return rc;
    int half = n_units - 1;
    if (2 * half > max_layers)
        return DFQ_ERR_INVALID;
    for (int i = 0; i < half; i++) {
        const unit_layer *a = &units[i], *b = &units[i + 1];
        dfq_layer_spec enc = {.kind = b->kind, .in_w = a->w, .in_h = a->h, .out_w = b->w,
                              .out_h = b->h, .window = b->window};
        dfq_layer_spec dec = {.kind = b->kind, .in_w = b->w, .in_h = b->h, .out_w = a->w,
                              .out_h = a->h, .window = b->window};
        if (dfq_layer_spec_check(&enc))
            return DFQ_ERR_INVALID;
        specs[i] = enc;
        specs[2 * half - 1 - i] = dec;
    }
    *n_layers = 2 * half;
    return DFQ_OK;
}

int dfq_autoencoder_create(dfq_net **out, const char *topology, uint64_t seed)
{
    *out = NULL;
    dfq_layer_spec specs[DFQ_TOPOLOGY_MAX_LAYERS];
    int n = 0;
    int rc = dfq_topology_parse(topology, specs, DFQ_TOPOLOGY_MAX_LAYERS, &n);
    if (rc)
        return rc;
    if ((rc = dfq_net_create(out, specs, n)))
        return rc;
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    dfq_net_init_random(*out, &rng);
    return DFQ_OK;
}

uint64_t dfq_autoencoder_candidate_seed(uint64_t seed, int k)
{
    if (k <= 0)
        return seed;
    dfq_rng rng;
    dfq_rng_seed(&rng, seed);
    dfq_rng stream = dfq_rng_split(&rng, 0x63616e6469646174ULL + (uint64_t)k); /* "candidat" */
    return dfq_rng_next(&stream);
}

int dfq_autoencoder_encoder(dfq_net **out, const dfq_net *ae)
{
    if (!ae || ae->n_layers < 2 || ae->n_layers % 2) {
        *out = NULL;
        return DFQ_ERR_INVALID;
    }
    return dfq_net_slice(out, ae, 0, ae->n_layers / 2);
}

void dfq_autoencoder_config_default(dfq_autoencoder_config *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->pretrain_epochs = 100;
    cfg->pretrain_epochs_local = 30;
    cfg->finetune_epochs = 800;
    dfq_rprop_config_default(&cfg->rprop);
    cfg->finetune_rprop = cfg->rprop;
    cfg->finetune_rprop.delta0 = 1e-3f;
    cfg->finetune_rprop.delta_max = 1e-3f;
    cfg->pretrain_stop = cfg->finetune_stop = (dfq_train_stop){.rel = 0.0, .patience = 10};
}

/* Copies the parameters of layer `from` of src into layer `to` of dst (same spec). */
static void copy_layer(dfq_net *dst, int to, const dfq_net *src, int from)
{
    memcpy(dfq_net_layer_params(dst, to), dfq_net_layer_params(src, from),
           dfq_layer_n_params(&src->layers[from]) * sizeof(float));
}

/* Trains the shallow autoencoder of pair i on codes [count][units(i)] and writes its two
 * layers back into the deep net. */
static int pretrain_pair(dfq_net *ae, int i, const float *codes, size_t count,
                         const dfq_autoencoder_config *cfg, dfq_train_progress *stage,
                         dfq_train_result *done)
{
    int mirror = ae->n_layers - 1 - i;
    dfq_layer_spec specs[2] = {ae->layers[i].spec, ae->layers[mirror].spec};
    dfq_net *shallow = NULL;
    dfq_engine *engine = NULL;
    int rc = dfq_net_create(&shallow, specs, 2);
    if (!rc) {
        copy_layer(shallow, 0, ae, i);
        copy_layer(shallow, 1, ae, mirror);
        rc = dfq_engine_create(&engine, shallow, cfg->threads, cfg->chunk);
    }
    if (!rc) {
        long epochs = cfg->pretrain_epochs;
        if (ae->layers[i].spec.kind != DFQ_LAYER_DENSE && cfg->pretrain_epochs_local >= 0)
            epochs = cfg->pretrain_epochs_local;
        dfq_train_config tc = {.rprop = cfg->rprop, .epochs = epochs, .progress = cfg->progress,
                               .user = cfg->user, .stop = cfg->pretrain_stop};
        rc = dfq_train_rprop_run(engine, shallow, &tc, codes, NULL, count, stage, NULL, done);
    }
    if (!rc) {
        copy_layer(ae, i, shallow, 0);
        copy_layer(ae, mirror, shallow, 1);
    }
    dfq_engine_destroy(engine);
    dfq_net_destroy(shallow);
    return rc;
}

/* Layer-wise pre-training: pairs 0 .. half-1, the codes of pair i computed by the encoder
 * layers below it (already pre-trained). */
static int pretrain(dfq_net *ae, const float *images, size_t count, const dfq_autoencoder_config *cfg,
                    double start, dfq_autoencoder_report *r)
{
    int half = ae->n_layers / 2;
    dfq_engine *engine = NULL;
    int rc = dfq_engine_create(&engine, ae, cfg->threads, cfg->chunk);
    if (rc)
        return rc;
    float *codes = NULL;
    for (int i = 0; i < half && !rc; i++) {
        const float *input = images;
        if (i > 0) {
            dfq_free(codes);
            codes = dfq_alloc(count * dfq_net_units(ae, i) * sizeof *codes);
            if (!codes) {
                rc = DFQ_ERR_NOMEM;
                break;
            }
            rc = dfq_engine_forward(engine, images, count, i, codes);
            input = codes;
        }
        dfq_train_progress stage = {.stage = i + 1, .stages = half + 1, .stage_name = "pre-training",
                                    .elapsed = dfq_train_clock() - start};
        dfq_train_result done;
        if (!rc && !(rc = pretrain_pair(ae, i, input, count, cfg, &stage, &done))) {
            r->pretrain_epochs_run += done.epochs;
            r->pretrain_converged += done.end == DFQ_TRAIN_END_CONVERGED;
        }
    }
    dfq_free(codes);
    dfq_engine_destroy(engine);
    return rc;
}

int dfq_autoencoder_train(dfq_net *ae, const float *images, size_t count,
                          const dfq_autoencoder_config *cfg, dfq_autoencoder_report *report)
{
    if (!ae || !images || !cfg || ae->n_layers < 2 || ae->n_layers % 2 ||
        dfq_net_inputs(ae) != dfq_net_outputs(ae) || cfg->pretrain_epochs < 0 ||
        cfg->pretrain_epochs_local < -1 || cfg->finetune_epochs < 0 ||
        dfq_train_stop_check(&cfg->pretrain_stop) || dfq_train_stop_check(&cfg->finetune_stop))
        return DFQ_ERR_INVALID;
    if (count == 0)
        return DFQ_ERR_EMPTY;
    int rc = dfq_rprop_config_check(&cfg->rprop);
    if (!rc)
        rc = dfq_rprop_config_check(&cfg->finetune_rprop);
    if (rc)
        return rc;
    dfq_autoencoder_report r = {0};
    double start = dfq_train_clock();
    if (cfg->pretrain_epochs > 0 && (rc = pretrain(ae, images, count, cfg, start, &r)))
        return rc;
    r.pretrain_seconds = dfq_train_clock() - start;
    dfq_engine *engine = NULL;
    if ((rc = dfq_engine_create(&engine, ae, cfg->threads, cfg->chunk)))
        return rc;
    double error = 0.0;
    rc = dfq_engine_gradient(engine, images, NULL, count, 0, NULL, &error);
    r.pretrain_error = r.final_error = error / (double)count;
    if (!rc && cfg->finetune_epochs > 0) {
        int half = ae->n_layers / 2;
        dfq_train_config tc = {.rprop = cfg->finetune_rprop, .epochs = cfg->finetune_epochs,
                               .progress = cfg->progress, .user = cfg->user,
                               .stop = cfg->finetune_stop};
        dfq_train_progress stage = {.stage = half + 1, .stages = half + 1, .stage_name = "fine-tuning",
                                    .elapsed = dfq_train_clock() - start};
        double t0 = dfq_train_clock();
        dfq_train_result done = {0};
        rc = dfq_train_rprop_run(engine, ae, &tc, images, NULL, count, &stage, &r.final_error, &done);
        r.finetune_seconds = dfq_train_clock() - t0;
        r.finetune_epochs_run = done.epochs;
        r.finetune_end = done.end;
    }
    dfq_engine_destroy(engine);
    if (!rc && report)
        *report = r;
    return rc;
}

int dfq_autoencoder_train_best(dfq_net **out, const char *topology, uint64_t seed, int candidates,
                               const float *images, size_t count, const dfq_autoencoder_config *cfg,
                               dfq_autoencoder_report *report, int *kept)
{
    if (!out)
        return DFQ_ERR_INVALID;
    *out = NULL;
    if (!topology || candidates < 1)
        return DFQ_ERR_INVALID;
    dfq_net *best = NULL;
    dfq_autoencoder_report best_r = {0};
    double pretrain_s = 0.0, finetune_s = 0.0;
    int best_k = 0;
    for (int k = 0; k < candidates; k++) {
        dfq_net *ae = NULL;
        dfq_autoencoder_report r;
        int rc = dfq_autoencoder_create(&ae, topology, dfq_autoencoder_candidate_seed(seed, k));
        if (!rc)
            rc = dfq_autoencoder_train(ae, images, count, cfg, &r);
        if (rc) {
            dfq_net_destroy(ae);
            dfq_net_destroy(best);
            return rc;
        }
        pretrain_s += r.pretrain_seconds;
        finetune_s += r.finetune_seconds;
        if (!best || r.final_error < best_r.final_error) {
            dfq_net_destroy(best);
            best = ae;
            best_r = r;
            best_k = k;
        } else {
            dfq_net_destroy(ae);
        }
    }
    best_r.pretrain_seconds = pretrain_s;
    best_r.finetune_seconds = finetune_s;
    *out = best;
    if (report)
        *report = best_r;
    if (kept)
        *kept = best_k;
    return DFQ_OK;
}

int dfq_autoencoder_error(const dfq_net *ae, const float *images, const float *targets,
                          size_t count, int threads, double *error_per_image)
{
    if (!ae || !images || !error_per_image)
        return DFQ_ERR_INVALID;
    if (count == 0)
        return DFQ_ERR_EMPTY;
    dfq_engine *engine = NULL;
    int rc = dfq_engine_create(&engine, ae, threads, 0);
    if (rc)
        return rc;
    double error = 0.0;
    rc = dfq_engine_gradient(engine, images, targets, count, 0, NULL, &error);
    dfq_engine_destroy(engine);
    if (!rc)
        *error_per_image = error / (double)count;
    return rc;
}
