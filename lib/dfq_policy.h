/* dfq_policy.h: the agent's side of DFQ: an encoder and a Q-function, loaded from a model file
 * (dfq_loop_model), turned into actions: z = ENC(o), then greedy or epsilon-greedy on Q(z, .)
 * (the paper's step B). Without a Q-function the policy is the initial random strategy. */
#ifndef DFQ_POLICY_H
#define DFQ_POLICY_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_approx.h"
#include "dfq_net.h"
#include "dfq_rng.h"

typedef struct dfq_policy dfq_policy;

/* A policy from an encoder (copied) and a Q-function (cloned; NULL: random policy) for
 * `actions` actions (the Q-function's, if given). Images are encoded one at a time with
 * dfq_encoder_encode, as the DFQ loop encodes its observations, so the agent and the trainer
 * compute bit-identical codes for the same image. `threads` is reserved (pass 0 or 1). */
int dfq_policy_create(dfq_policy **out, const dfq_net *encoder, const dfq_approx *q,
                      size_t actions, int threads);
/* A policy from a model file in memory (sections DFQ_MODEL_NET and, optionally,
 * DFQ_MODEL_QFUNCTION). *generation (may be NULL) gets the META section's generation, or -1.
 * Errors are dfq_model's and dfq_approx_deserialize's. */
int dfq_policy_from_model(dfq_policy **out, const uint8_t *buf, size_t len, size_t actions,
                          int threads, int *generation);
void dfq_policy_destroy(dfq_policy *p);

size_t dfq_policy_inputs(const dfq_policy *p);
size_t dfq_policy_actions(const dfq_policy *p);
size_t dfq_policy_code_size(const dfq_policy *p);
const dfq_net *dfq_policy_encoder(const dfq_policy *p);
const dfq_approx *dfq_policy_qfunction(const dfq_policy *p); /* NULL: random policy */

/* Codes of n images: images [n][inputs] 8-bit, codes [n][code size]. */
int dfq_policy_encode(dfq_policy *p, const uint8_t *images, size_t n, float *codes);
/* Actions for n images: epsilon-greedy with draws from rng (epsilon 0: greedy; a random
 * policy draws uniformly). actions [n]; codes [n][code size] and values [n] (V(z), 0 for a
 * random policy) may be NULL. Returns 0 or an error. */
int dfq_policy_act(dfq_policy *p, const uint8_t *images, size_t n, double epsilon, dfq_rng *rng,
                   int *actions, float *codes, double *values);
/* 1 if the policy acts on velocity features (z_t, z_t - z_{t-1}) (dfq_loop_config.velocity:
 * its Q-function has twice the code's dimensions). */
int dfq_policy_velocity(const dfq_policy *p);
/* dfq_policy_act for policies with velocity features: prev_codes [n][code size] are the codes
 * of each image's predecessor in its episode (for an episode's first image pass its own code,
 * or NULL for all n: a zero change). Policies without velocity features ignore it. */
int dfq_policy_act_after(dfq_policy *p, const uint8_t *images, const float *prev_codes, size_t n,
                         double epsilon, dfq_rng *rng, int *actions, float *codes, double *values);

#endif
