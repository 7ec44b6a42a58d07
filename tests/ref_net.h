/* ref_net.h: an independent extended-precision (long double) evaluation of a dfq_net's error, for gradient
 * checks. It rebuilds every layer's connections from the geometry rules of docs/world.md with
 * its own code (not the library's tables) and runs sample by sample in long double. */
#ifndef REF_NET_H
#define REF_NET_H

#include <stddef.h>

#include "dfq_net.h"

/* Sum over samples and outputs of (y - t)^2; targets NULL: the inputs. */
double ref_net_error(const dfq_net *net, const float *inputs, const float *targets, size_t count);
long double ref_error_ld(const dfq_net *net, const float *inputs, const float *targets, size_t count);

/* Central-difference check of analytic gradient `grad` at `n_checked` parameters spread over
 * every layer (always including each layer's first weight and first bias). Returns the largest
 * relative error |g - n| / max(|g|, |n|, floor) over the checked parameters, where floor is
 * 1e-3 times the layer's largest analytic gradient magnitude (tiny gradients compare
 * absolutely; steps are widened for tiny gradients, see ref_net.c). Also reports the worst per layer in worst_per_layer (may be NULL). */
double ref_net_gradient_check(dfq_net *net, const float *inputs, const float *targets,
                              size_t count, const float *grad, size_t n_checked,
                              double *worst_per_layer);

#endif
