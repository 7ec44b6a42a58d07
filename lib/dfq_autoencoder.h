/* dfq_autoencoder.h: deep autoencoders, layer-wise pre-trained and fine-tuned (paper §III-B).
 *
 * A topology describes the encoder half as a list of unit layers separated by commas; each
 * layer after the first may be prefixed by the kind of its connection from the layer before:
 * "rK:" a K x K receptive field, "cK:" a shared-weight K x K convolution, nothing: dense.
 * A layer is "WxH" (a grid) or "N" (a flat layer). The decoder mirrors the encoder: the
 * encoder's connection u_i -> u_{i+1} appears in the decoder as u_{i+1} -> u_i, same kind.
 * So a topology of n unit layers makes an autoencoder of 2 (n - 1) connection layers whose
 * first n - 1 layers are the encoder.
 *
 * "lange2010" names the paper's 21-layer net (docs/world.md):
 *   900-900-484-225-121-113-57-29-15-8-2-8-...-900, 9x9 receptive fields between the five
 *   outermost layers on each side. With the corner-aligned, clipped windows of dfq_layer.h it
 *   has 324 406 weights + 4 806 biases = 329 212 connections; its encoder 141 205.
 *
 * Training (§III-B): layer-wise pre-training with shallow autoencoders, innermost last: the
 * shallow net of pair i is [encoder layer i, decoder layer mirrored to it], trained with RProp
 * to reconstruct the codes that the already pre-trained layers below produce; then the whole
 * net is fine-tuned on reconstructing the images.
 */
#ifndef DFQ_AUTOENCODER_H
#define DFQ_AUTOENCODER_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_net.h"
#include "dfq_train.h"

#define DFQ_TOPOLOGY_LANGE2010 "30x30,r9:30x30,r9:22x22,r9:15x15,r9:11x11,113,57,29,15,8,2"
#define DFQ_TOPOLOGY_MAX_LAYERS 64 /* connection layers of an autoencoder */

/* Parses a topology ("lange2010" or the syntax above) into the specs of the whole
 * autoencoder: specs[max_layers], *n_layers = 2 (unit layers - 1). DFQ_ERR_INVALID. */
int dfq_topology_parse(const char *topology, dfq_layer_spec *specs, int max_layers, int *n_layers);

/* A new autoencoder of the topology with random initial weights from seed. */
int dfq_autoencoder_create(dfq_net **out, const char *topology, uint64_t seed);
/* The seed of candidate k (0-based) when several autoencoders are trained from different
 * initial weights and the best kept: k = 0 gives seed itself (one candidate is the plain
 * dfq_autoencoder_create(seed)), k > 0 an independent seed derived from both. */
uint64_t dfq_autoencoder_candidate_seed(uint64_t seed, int k);
/* The encoder half of an autoencoder (its first n_layers / 2 layers), as a network of its own. */
int dfq_autoencoder_encoder(dfq_net **out, const dfq_net *autoencoder);

typedef struct dfq_autoencoder_config {
    long pretrain_epochs;        /* per shallow autoencoder; 0 skips pre-training */
    long pretrain_epochs_local;  /* ... instead, for the pairs of local layers (receptive
                                    fields, convolutions); -1: pretrain_epochs */
    long finetune_epochs;        /* of the whole net; 0 skips fine-tuning */
    dfq_rprop_config rprop;      /* pre-training */
    dfq_rprop_config finetune_rprop; /* fine-tuning: a small initial step keeps what
                                        pre-training learned (the first update moves every
                                        weight by delta0) */
    dfq_train_stop pretrain_stop; /* stopping rules (dfq_train.h) of each pair's pre-training */
    dfq_train_stop finetune_stop; /* and of fine-tuning; rel 0: off (the paper's fixed epochs) */
    int threads;                 /* 0: one per processor */
    size_t chunk;                /* samples per cache block; 0: the engine's default */
    dfq_train_callback progress; /* may be NULL */
    void *user;
} dfq_autoencoder_config;

/* Pre-training: 30 epochs for the pairs of local layers, 100 for the dense ones; then 800
 * fine-tuning epochs; iRprop- with its defaults for pre-training and steps bounded to
 * delta0 = delta_max = 1e-3 for fine-tuning; all processors.
 * Short pre-training of the local pairs matters on noisy images: after 100 epochs the
 * outermost shallow autoencoder has learnt to pass each pixel on, its noise included (its
 * error falls below the noise's own), and fine-tuning from there no longer unfolds the
 * feature space; after 30 it passes on a smoothed image. The dense inner pairs need their
 * 100 epochs: pre-trained as briefly, the 2-D code carries almost nothing at first and
 * fine-tuning often stays on the plateau of the mean image. Bounded fine-tuning steps keep
 * the net near the pre-trained weights and fit the images' noise less. Measured on the
 * noisy DFQ experiment and the feature-space evaluation: docs/evaluate.md, docs/daemons.md.
 * Both stopping rules off (rel 0), with a patience of 10 epochs should one be turned on. */
void dfq_autoencoder_config_default(dfq_autoencoder_config *cfg);

typedef struct dfq_autoencoder_report {
    double pretrain_error; /* reconstruction error per image after pre-training (sum of squares) */
    double final_error;    /* ... after fine-tuning (= pretrain_error if not fine-tuned) */
    double pretrain_seconds, finetune_seconds;
    long pretrain_epochs_run;  /* summed over the pairs */
    int pretrain_converged;    /* pairs that their stopping rule ended */
    long finetune_epochs_run;
    dfq_train_end finetune_end; /* why fine-tuning ended (DFQ_TRAIN_END_EPOCHS if none ran) */
} dfq_autoencoder_report;

/* Pre-trains and fine-tunes `autoencoder` in place on images [count][n_in] in [0, 1].
 * report may be NULL. DFQ_ERR_INVALID also for an unusable stopping rule. */
int dfq_autoencoder_train(dfq_net *autoencoder, const float *images, size_t count,
                          const dfq_autoencoder_config *cfg, dfq_autoencoder_report *report);

/* Trains `candidates` (>= 1) autoencoders of `topology` on the same images, candidate k from
 * the initial weights of dfq_autoencoder_create(topology, dfq_autoencoder_candidate_seed(seed,
 * k)), each by dfq_autoencoder_train, and keeps the one that reconstructs the images best (the
 * lowest final_error; ties: the lower k). Whether fine-tuning unfolds the 2-D feature space
 * depends on the initial weights, and a folded or collapsed one reconstructs worse. *out gets
 * the kept net (NULL on failure); report (may be NULL) its errors and epochs, with the
 * seconds summed over all candidates; kept (may be NULL) its k. cfg->progress sees every candidate's training.
 * DFQ_ERR_INVALID, DFQ_ERR_EMPTY, DFQ_ERR_NOMEM and dfq_autoencoder_train's errors. */
int dfq_autoencoder_train_best(dfq_net **out, const char *topology, uint64_t seed, int candidates,
                               const float *images, size_t count, const dfq_autoencoder_config *cfg,
                               dfq_autoencoder_report *report, int *kept);

/* Reconstruction error per image: sum of squares of (reconstruction - target) over the
 * pixels, averaged over the images; targets NULL: the images themselves. */
int dfq_autoencoder_error(const dfq_net *autoencoder, const float *images, const float *targets,
                          size_t count, int threads, double *error_per_image);

#endif
