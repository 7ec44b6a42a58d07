/* dfq_train.c: the epoch loop of full-batch RProp training. */
#include "dfq_train.h"

#include <time.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

void dfq_train_config_default(dfq_train_config *cfg)
{
    dfq_rprop_config_default(&cfg->rprop);
    cfg->epochs = 100;
    cfg->first_trainable = 0;
    cfg->progress = NULL;
    cfg->user = NULL;
}

double dfq_train_clock(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int dfq_train_rprop(dfq_engine *engine, dfq_net *net, const dfq_train_config *cfg,
                    const float *inputs, const float *targets, size_t count,
                    const dfq_train_progress *stage, double *final_error)
{
    if (!engine || !net || !cfg || !inputs || cfg->epochs < 0 || cfg->first_trainable < 0 ||
        cfg->first_trainable >= net->n_layers)
        return DFQ_ERR_INVALID;
    if (count == 0)
        return DFQ_ERR_EMPTY;
    int rc = dfq_rprop_config_check(&cfg->rprop);
    if (rc)
        return rc;
    dfq_rprop_state state;
    if ((rc = dfq_rprop_state_init(&state, net->n_params, &cfg->rprop)))
        return rc;
    float *grad = dfq_alloc(net->n_params * sizeof *grad);
    if (!grad) {
        dfq_rprop_state_free(&state);
        return DFQ_ERR_NOMEM;
    }
    dfq_train_progress p = {.stage = 1, .stages = 1, .stage_name = "training"};
    double start = dfq_train_clock();
    if (stage) {
        p = *stage;
        start -= stage->elapsed;
    }
    p.epochs = cfg->epochs;
    size_t begin = net->param_offset[cfg->first_trainable];
    double error = 0.0;
    for (long epoch = 1; epoch <= cfg->epochs && !rc; epoch++) {
        rc = dfq_engine_gradient(engine, inputs, targets, count, cfg->first_trainable, grad, &error);
        if (!rc)
            rc = dfq_rprop_update_range(&cfg->rprop, &state, net->params, grad, error, begin,
                                        net->n_params);
        if (rc)
            break;
        dfq_rprop_finish(&state, error);
        p.epoch = epoch;
        p.error = error / (double)count;
        p.elapsed = dfq_train_clock() - start;
        if (cfg->progress && cfg->progress(cfg->user, &p))
            break;
    }
    if (!rc && final_error) {
        rc = dfq_engine_gradient(engine, inputs, targets, count, cfg->first_trainable, NULL, &error);
        *final_error = error / (double)count;
    }
    dfq_free(grad);
    dfq_rprop_state_free(&state);
    return rc;
}
