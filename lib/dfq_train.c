/* dfq_train.c: the epoch loop of full-batch RProp training. */
#include "dfq_train.h"

#include <math.h>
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
    cfg->stop = (dfq_train_stop){0};
}

int dfq_train_stop_check(const dfq_train_stop *stop)
{
    if (!stop || !(stop->rel >= 0.0) || !isfinite(stop->rel) || stop->min_epochs < 0 ||
        (stop->rel > 0.0 && stop->patience < 1))
        return DFQ_ERR_INVALID;
    return DFQ_OK;
}

/* The errors of the last patience + 1 epochs, for the stopping rule (dfq_train_stop). */
typedef struct error_window {
    double *e; /* e[epoch % n]; NULL: the rule is off or cannot fire */
    long n;
} error_window;

/* Allocates the window when the rule is on and can fire within `epochs`. */
static int window_init(error_window *w, const dfq_train_stop *stop, long epochs)
{
    w->e = NULL;
    w->n = 0;
    if (stop->rel == 0.0 || stop->patience >= epochs || stop->min_epochs > epochs)
        return DFQ_OK;
    w->n = stop->patience + 1;
    w->e = dfq_alloc((size_t)w->n * sizeof *w->e);
    return w->e ? DFQ_OK : DFQ_ERR_NOMEM;
}

/* Records E_epoch; 1 if the rule stops the training after this epoch. */
static int window_converged(error_window *w, const dfq_train_stop *stop, long epoch, double error)
{
    if (!w->e)
        return 0;
    w->e[epoch % w->n] = error;
    if (epoch <= stop->patience || epoch < stop->min_epochs)
        return 0;
    double before = w->e[(epoch - stop->patience) % w->n];
    return !(before - error >= stop->rel * before);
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
    return dfq_train_rprop_run(engine, net, cfg, inputs, targets, count, stage, final_error, NULL);
}

int dfq_train_rprop_run(dfq_engine *engine, dfq_net *net, const dfq_train_config *cfg,
                        const float *inputs, const float *targets, size_t count,
                        const dfq_train_progress *stage, double *final_error,
                        dfq_train_result *result)
{
    if (!engine || !net || !cfg || !inputs || cfg->epochs < 0 || cfg->first_trainable < 0 ||
        cfg->first_trainable >= net->n_layers || dfq_train_stop_check(&cfg->stop))
        return DFQ_ERR_INVALID;
    if (count == 0)
        return DFQ_ERR_EMPTY;
    int rc = dfq_rprop_config_check(&cfg->rprop);
    if (rc)
        return rc;
    dfq_rprop_state state;
    if ((rc = dfq_rprop_state_init(&state, net->n_params, &cfg->rprop)))
        return rc;
    error_window window;
    float *grad = dfq_alloc(net->n_params * sizeof *grad);
    if (!grad || window_init(&window, &cfg->stop, cfg->epochs)) {
        dfq_free(grad);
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
    dfq_train_result done = {.epochs = 0, .end = DFQ_TRAIN_END_EPOCHS};
    for (long epoch = 1; epoch <= cfg->epochs && !rc; epoch++) {
        rc = dfq_engine_gradient(engine, inputs, targets, count, cfg->first_trainable, grad, &error);
        if (!rc)
            rc = dfq_rprop_update_range(&cfg->rprop, &state, net->params, grad, error, begin,
                                        net->n_params);
        if (rc)
            break;
        dfq_rprop_finish(&state, error);
        done.epochs = epoch;
        p.epoch = epoch;
        p.error = error / (double)count;
        p.elapsed = dfq_train_clock() - start;
        if (cfg->progress && cfg->progress(cfg->user, &p)) {
            done.end = DFQ_TRAIN_END_CALLBACK;
            break;
        }
        if (window_converged(&window, &cfg->stop, epoch, p.error)) {
            done.end = DFQ_TRAIN_END_CONVERGED;
            break;
        }
    }
    if (!rc && final_error) {
        rc = dfq_engine_gradient(engine, inputs, targets, count, cfg->first_trainable, NULL, &error);
        *final_error = error / (double)count;
    }
    if (!rc && result)
        *result = done;
    dfq_free(window.e);
    dfq_free(grad);
    dfq_rprop_state_free(&state);
    return rc;
}
