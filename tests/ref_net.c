/* ref_net.c: double-precision reference forward pass and finite-difference gradient check. */
#include "ref_net.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static int ref_centre(int o, int n_out, int n_in)
{
    if (n_out == 1)
        return (n_in - 1) / 2;
    return (int)floor((double)o * (n_in - 1) / (n_out - 1) + 0.5);
}

/* y[n_out] = sigmoid(b + W x) for one sample, connections rebuilt from the spec. */
static void ref_layer(const dfq_layer_spec *s, const float *p, const long double *x, long double *y)
{
    size_t n_in = (size_t)s->in_w * s->in_h, n_out = (size_t)s->out_w * s->out_h;
    size_t n_weights = 0;
    if (s->kind == DFQ_LAYER_DENSE) {
        n_weights = n_in * n_out;
        for (size_t o = 0; o < n_out; o++) {
            long double acc = 0;
            for (size_t i = 0; i < n_in; i++)
                acc += (long double)p[o * n_in + i] * x[i];
            y[o] = acc;
        }
    } else {
        int r = s->window / 2;
        size_t k = 0;
        for (int oy = 0; oy < s->out_h; oy++) {
            int cy = ref_centre(oy, s->out_h, s->in_h);
            for (int ox = 0; ox < s->out_w; ox++) {
                int cx = ref_centre(ox, s->out_w, s->in_w);
                long double acc = 0;
                for (int iy = cy - r; iy <= cy + r; iy++)
                    for (int ix = cx - r; ix <= cx + r; ix++) {
                        if (iy < 0 || iy >= s->in_h || ix < 0 || ix >= s->in_w)
                            continue;
                        size_t w = s->kind == DFQ_LAYER_CONV
                                       ? (size_t)((iy - cy + r) * s->window + (ix - cx + r))
                                       : k++;
                        acc += (long double)p[w] * x[iy * s->in_w + ix];
                    }
                y[oy * s->out_w + ox] = acc;
            }
        }
        n_weights = s->kind == DFQ_LAYER_CONV ? (size_t)s->window * s->window : k;
    }
    for (size_t o = 0; o < n_out; o++)
        y[o] = 1.0L / (1.0L + expl(-(y[o] + (long double)p[n_weights + o])));
}

long double ref_error_ld(const dfq_net *net, const float *inputs, const float *targets, size_t count)
{
    size_t widest = 0;
    for (int l = 0; l <= net->n_layers; l++)
        if (dfq_net_units(net, l) > widest)
            widest = dfq_net_units(net, l);
    long double *a = malloc(widest * sizeof *a), *b = malloc(widest * sizeof *b);
    size_t n_in = dfq_net_inputs(net), n_out = dfq_net_outputs(net);
    if (!targets)
        targets = inputs;
    long double error = 0;
    for (size_t s = 0; s < count; s++) {
        for (size_t i = 0; i < n_in; i++)
            a[i] = inputs[s * n_in + i];
        for (int l = 0; l < net->n_layers; l++) {
            ref_layer(&net->layers[l].spec, dfq_net_layer_params(net, l), a, b);
            long double *t = a;
            a = b;
            b = t;
        }
        for (size_t i = 0; i < n_out; i++) {
            long double d = a[i] - targets[s * n_out + i];
            error += d * d;
        }
    }
    free(a);
    free(b);
    return error;
}

double ref_net_error(const dfq_net *net, const float *inputs, const float *targets, size_t count)
{
    return (double)ref_error_ld(net, inputs, targets, count);
}

/* Central difference (E(p + h) - E(p - h)) / 2h in long double. The step is 1e-3 (relative to
 * |p| above 1), widened up to 0.25 for a parameter whose analytic gradient is so small that
 * 2 h g would drown in the rounding of E (deep in a 20-layer sigmoid net gradients reach
 * 1e-14): h is chosen so that h |g| >= 1e-13 E. */
static double numeric_derivative(dfq_net *net, size_t p, const float *inputs, const float *targets,
                                 size_t count, double g_hint, double error)
{
    float saved = net->params[p];
    double h = 1e-3 * (fabsf(saved) > 1.0f ? fabsf(saved) : 1.0f);
    if (fabs(g_hint) * h < 1e-13 * error)
        h = fmin(0.25, 1e-13 * error / fmax(fabs(g_hint), 1e-300));
    net->params[p] = saved + (float)h;
    long double up = ref_error_ld(net, inputs, targets, count);
    double dh_up = (double)net->params[p] - saved;
    net->params[p] = saved - (float)h;
    long double down = ref_error_ld(net, inputs, targets, count);
    double dh_down = saved - (double)net->params[p];
    net->params[p] = saved;
    return (double)((up - down) / (dh_up + dh_down));
}

double ref_net_gradient_check(dfq_net *net, const float *inputs, const float *targets,
                              size_t count, const float *grad, size_t n_checked,
                              double *worst_per_layer)
{
    double worst = 0, error = ref_net_error(net, inputs, targets, count);
    size_t per_layer = n_checked / (size_t)net->n_layers + 2;
    for (int l = 0; l < net->n_layers; l++) {
        size_t begin = net->param_offset[l], end = net->param_offset[l + 1];
        size_t n_weights = net->layers[l].n_weights;
        double largest = 0;
        for (size_t p = begin; p < end; p++)
            if (fabs(grad[p]) > largest)
                largest = fabs(grad[p]);
        double floor_value = 1e-3 * largest + 1e-12;
        double layer_worst = 0;
        size_t stride = (end - begin) / per_layer + 1;
        for (size_t j = 0; j < per_layer; j++) {
            size_t p = j == 0 ? begin : (j == 1 ? begin + n_weights : begin + (j * stride * 7919) % (end - begin));
            if (p >= end)
                continue;
            double n = numeric_derivative(net, p, inputs, targets, count, grad[p], error);
            double g = grad[p];
            double scale = fmax(fmax(fabs(g), fabs(n)), floor_value);
            double rel = fabs(g - n) / scale;
            if (rel > layer_worst)
                layer_worst = rel;
        }
        if (worst_per_layer)
            worst_per_layer[l] = layer_worst;
        if (layer_worst > worst)
            worst = layer_worst;
    }
    return worst;
}
