/* dfq_loop.h: the DFQ learning loop of the paper's section III-C (steps A-F), with no I/O and
 * no LCM: the trainer daemon and the single-process experiment tool both drive it.
 *
 * A. Initialisation: an autoencoder with random weights (its encoder is the initial, random
 *    encoder ENC(.; W_0)), no Q-function (the agent's initial strategy is random), empty F_O.
 * B. The caller feeds the observed transitions (o_t, a_t, r_t+1, o_t+1) one by one. Each
 *    observation is stored once (8-bit pixels); a transition refers to its two observations,
 *    so 100,000 transitions of 30 x 30 images take about 90 MB.
 * C. dfq_loop_update trains an autoencoder on all stored observations when their number
 *    reaches `first_training` (100), and again whenever it reaches `growth` (2) times the
 *    number the last one was trained on: at 100, 200, 400, ... observations. Each training
 *    is a new generation; by default a fresh net from random weights (seed + generation),
 *    layer-wise pre-trained and fine-tuned; optionally warm-started from the previous one.
 *    Whether the candidate replaces the current feature space is the acceptance rule's call:
 *    - DFQ_LOOP_ACCEPT_RECONSTRUCTION (default): with keep_better (default), a candidate
 *      whose reconstruction error on the observations is not below the current net's is
 *      discarded, and the current feature space stays: a single badly converged training
 *      must not throw away a good encoder; without keep_better every candidate replaces it
 *      (the paper).
 *    - DFQ_LOOP_ACCEPT_RESIDUAL: what control needs, from the stored transitions only. A
 *      fixed fraction `holdout` of the transitions is drawn (dfq_rng from the seed and the
 *      generation); in the current and in the candidate's feature space a fresh
 *      approximator (its geometry from that space's codes of all observations, as a new
 *      generation gets) is fitted by FQI from Q_0 = 0 on the other transitions, and the
 *      mean squared Bellman residual (Q(z,a) - r - gamma max_a' Q(z',a'))^2 of the fitted Q
 *      on the held-out transitions is measured (dfq_loop_heldout_residual). The candidate
 *      replaces the current space only if its residual is lower. When the two residuals do
 *      not tell the spaces apart (equal to 1e-6, e.g. 0 and 0 before any transition reached
 *      the goal, when every Q-function is the constant -1 / (1 - gamma)), the reconstruction
 *      rule above decides.
 *    - DFQ_LOOP_ACCEPT_TRIAL: what the policy earns, from the stored transitions' rewards
 *      (the training episodes', never an evaluation's). A candidate that passes the
 *      reconstruction rule (keep_better) replaces the feature space provisionally: the
 *      previous autoencoder and approximator are kept alongside, and the candidate acts for
 *      the next trial_episodes complete training episodes (dfq_trial.h says what an episode
 *      is; it counts for the feature space current when its first transition is stored).
 *      At the first update after the last of them the mean undiscounted return of those
 *      episodes is compared with the mean of the last trial_episodes complete episodes
 *      the previous feature space acted in before the change (fewer if it acted in fewer):
 *      worse by more than trial_margin, and the trial reverts: the previous autoencoder,
 *      its codes and its approximator are reinstated (the generation counts back) and step
 *      E of that update re-fits its Q by FQI from Q_0 on every transition now stored, as
 *      every update within a generation does; the candidate is discarded. Otherwise the
 *      candidate becomes final. An update decides a trial or trains, never both, and no
 *      autoencoder is trained while a trial runs: one that falls due waits until the trial
 *      is decided (the next update after it). No trial (the candidate is final at once) for
 *      the first generation, or when the previous feature space acted in no complete
 *      episode. A run that ends inside a trial ends with the candidate (undecided,
 *      dfq_loop_trial_running).
 *    A discarded candidate leaves the generation, its encoder and its Q-function as they
 *    were; the schedule moves on all the same (after a revert too: the next candidate comes at
 *    growth x the observations the reverted one was trained on, from the same seed +
 *    generation, as after a discard).
 * D. Every stored observation is encoded with the current encoder (incrementally: only new
 *    observations, unless the encoder changed), giving F_Z.
 * E. FQI on F_Z from Q_0 = 0 (or, right after a new encoder with `transfer` on, from the Q
 *    transferred out of the previous feature space: section III-D; after a refit of the
 *    approximator's geometry, refit_growth below, from the Q carried into the new cells). Not before the first
 *    trained encoder: the random encoder maps every image to nearly the same code, and a
 *    Q-function on it would replace the random exploration strategy pi_0 by one constant
 *    action, so until the first training the strategy stays pi_0 (no Q-function).
 * F. The current encoder and Q-function are handed out (dfq_loop_model packs them into a
 *    model file for the agent); the caller derives the epsilon-greedy strategy from them.
 *
 * The approximator's geometry (dfq_geometry.h) is by default fixed for a generation: a
 * regular grid of grid_cells cells per dimension over the bounding box of the codes at the
 * generation's first FQI, widened by grid_margin of its extent on each side (later codes
 * outside fall into border cells); an irregular grid of irregular_centres k-means centres of
 * those codes; or a kernel averager whose bandwidth is kernel_bandwidth times the box's
 * largest extent. With refit_growth >= 1 the geometry follows the data within a generation,
 * with no new encoder: at the first update whose observations exceed refit_growth x those
 * the geometry was last fitted at (a new feature space's first FQI, or the last refit) it is
 * fitted again to the codes of every stored observation (with velocity: to the transitions'
 * start features): the irregular grid by k-means warm-started from its current centres
 * (dfq_kmeans_refine, at most DFQ_GEOMETRY_REFIT_ITERATIONS Lloyd steps, its random numbers
 * from dfq_geometry_refit_rng: the seed, the generation and the observations), the regular
 * grid and the kernel by the box of the current codes. Step E of that update then starts FQI
 * from the previous approximator's Q carried into the new cells by the transfer of section
 * III-D (dfq_fqi_transfer, old and new features the same codes; from Q_0 without transfer),
 * and the report says `refitted`. No refit in an update that reinstated a feature space (a
 * trial's revert); a reinstated space keeps the count its geometry was fitted at.
 *
 * Reproducibility: the same configuration, seed, thread count and transition sequence give
 * bit-identical autoencoders and Q-functions.
 */
#ifndef DFQ_LOOP_H
#define DFQ_LOOP_H

#include <stddef.h>
#include <stdint.h>

#include "dfq_approx.h"
#include "dfq_autoencoder.h"
#include "dfq_fqi.h"
#include "dfq_net.h"

/* The rules that accept or discard a newly trained autoencoder (step C). */
typedef enum dfq_loop_accept {
    DFQ_LOOP_ACCEPT_RECONSTRUCTION = 0, /* the lower reconstruction error (with keep_better) */
    DFQ_LOOP_ACCEPT_RESIDUAL = 1,       /* the lower held-out Bellman residual of FQI */
    DFQ_LOOP_ACCEPT_TRIAL = 2           /* the candidate's training episodes' returns */
} dfq_loop_accept;

/* What an update did to a trial of DFQ_LOOP_ACCEPT_TRIAL (dfq_loop_report.trial). */
typedef enum dfq_loop_trial {
    DFQ_LOOP_TRIAL_NONE = 0,     /* nothing (every update of the other rules) */
    DFQ_LOOP_TRIAL_STARTED = 1,  /* a candidate was installed on trial */
    DFQ_LOOP_TRIAL_KEPT = 2,     /* a trial ended: the candidate is final */
    DFQ_LOOP_TRIAL_REVERTED = 3  /* a trial ended: the previous generation is back */
} dfq_loop_trial;

typedef struct dfq_loop_config {
    char topology[512];          /* autoencoder topology (default "lange2010") */
    size_t first_training;       /* observations before the first autoencoder (100) */
    double growth;               /* re-train at growth x the last training's count (2.0) */
    int warm_start;              /* 1: each training after the first fine-tunes the previous
                                    autoencoder (no new pre-training) */
    dfq_autoencoder_config autoencoder; /* epochs, RProp, threads, progress callback */
    dfq_approx_kind approximator;       /* DFQ_APPROX_GRID (default), _IRREGULAR, _KERNEL */
    size_t grid_cells;           /* per dimension (20) */
    double grid_margin;          /* fraction of the code range added on each side (0.05) */
    size_t irregular_centres;    /* k-means centres (400) */
    double kernel_bandwidth;     /* fraction of the code range (0.02) */
    dfq_fqi_config fqi;          /* gamma, tolerance, iteration cap */
    int transfer;                /* 1: transfer Q into each new feature space (default 1) */
    dfq_approx_unhit unhit;      /* what (cell, action) pairs without data hold: the nearest
                                    hit cell's value (DFQ_UNHIT_NEAREST, default) or Q_0 = 0,
                                    the paper's (DFQ_UNHIT_ZERO, optimistic); see
                                    dfq_approx.h */
    size_t candidates;           /* autoencoders trained per generation from different initial
                                    weights, the best reconstruction kept
                                    (dfq_autoencoder_train_best; default 1; not with
                                    warm_start) */
    int keep_better;             /* 1: a new autoencoder that reconstructs the current
                                    observations worse than the current one is discarded and
                                    the feature space kept (default 1) */
    dfq_loop_accept accept;      /* which rule accepts a new feature space (above; default
                                    DFQ_LOOP_ACCEPT_RECONSTRUCTION) */
    double holdout;              /* DFQ_LOOP_ACCEPT_RESIDUAL: the fraction of transitions
                                    held out of the fit, in (0, 1) (default 0.2) */
    size_t trial_episodes;       /* DFQ_LOOP_ACCEPT_TRIAL: the candidate's complete training
                                    episodes, and at most as many before it, compared
                                    (default 20) */
    double trial_margin;         /* DFQ_LOOP_ACCEPT_TRIAL: the trial reverts if its mean
                                    return is below the one before by more than this
                                    (return units; default 1.0, one step of the maze) */
    int velocity;                /* 1: FQI's state features are (z_t, z_t - z_{t-1}), the codes
                                    and their change since the episode's previous observation
                                    (0 at an episode's first step): the paper's proposal for
                                    tasks whose velocity matters; the Q-function then has twice
                                    the code's dimensions (default 0) */
    size_t frames;               /* the autoencoder's input: 1 (default) the current image;
                                    2 the pair (previous, current) of the episode's
                                    consecutive images stacked vertically (dfq_frames.h: an
                                    episode's first image paired with itself), so the code
                                    itself can carry the motion; the topology then takes
                                    2 x the image's pixels (a W x H sensor: W x 2H). The
                                    observations are still stored once, single images: each
                                    pair is built, when the autoencoder is trained or
                                    encodes, from the observation and its predecessor, the
                                    `from` of the stored transition that led to it (the
                                    observation itself if none did: an episode's start).
                                    Acting builds the same pairs (dfq_act, dfq_eval, the
                                    agent daemon); not yet measured */
    double refit_growth;         /* 0 (default): the approximator's geometry is fixed for a
                                    generation; F >= 1: refitted to the current codes whenever
                                    the observations exceed F x those at its last fit (above) */
    size_t actions;              /* 4 */
    uint64_t seed;               /* autoencoder weights, k-means */
} dfq_loop_config;

/* The defaults above; FQI with dfq_fqi_config_default; the autoencoder with
 * dfq_autoencoder_config_default. */
void dfq_loop_config_default(dfq_loop_config *cfg);

typedef struct dfq_loop_report {
    int trained;              /* 1 if this update trained a new autoencoder
                                 (dfq_loop_update_given: installed the given one) */
    int kept_previous;        /* 1 if it was discarded (the acceptance rule): the generation
                                 stays */
    double previous_error;    /* the current net's error per image on the same data (NaN
                                 when not measured) */
    double residual_current;  /* DFQ_LOOP_ACCEPT_RESIDUAL: the held-out Bellman residual in
                                 the current feature space and in the candidate's (NaN when
                                 not measured) */
    double residual_candidate;
    dfq_loop_trial trial;     /* DFQ_LOOP_ACCEPT_TRIAL: what this update did to a trial */
    double trial_before;      /* the mean return of the episodes before the change and of */
    double trial_after;       /* the trial's so far (NaN when none); when a trial started */
    size_t trial_n_before;    /* or ended, and how many episodes each mean is of */
    size_t trial_n_after;
    int generation;           /* generation after the update (0: the random encoder) */
    size_t observations, transitions;
    dfq_autoencoder_report autoencoder; /* when trained */
    int candidate;            /* the kept candidate (0-based) of that training */
    dfq_fqi_stats fqi;
    int fqi_converged;
    int transferred;          /* 1 if FQI started from a transferred Q */
    int refitted;             /* 1 if the approximator's geometry was refitted within the
                                 generation (refit_growth) before this update's FQI */
    double seconds_train, seconds_encode, seconds_fqi;
} dfq_loop_report;

typedef struct dfq_loop dfq_loop;

int dfq_loop_create(dfq_loop **out, const dfq_loop_config *cfg);
void dfq_loop_destroy(dfq_loop *loop);

/* Stores an observation (dfq_loop_pixels: the image, dfq_net_inputs(autoencoder) / frames
 * pixels) and gives its id. */
int dfq_loop_add_observation(dfq_loop *loop, const uint8_t *pixels, size_t *id);
/* Stores the transition between two stored observations; flags DFQ_FQI_TERMINAL/_TIMEOUT. */
int dfq_loop_add_transition(dfq_loop *loop, size_t from, int action, double reward, size_t to,
                            unsigned flags);
/* Stores a transition given by its two images; `from` is not stored again if it equals the
 * last stored observation (the previous step's successor; with frames 2 only while the
 * episode goes on, the last transition neither terminal nor a timeout: an episode's start
 * is paired with itself). flags: DFQ_FQI_TERMINAL/_TIMEOUT, and DFQ_LOOP_EPISODE_START if
 * the caller knows that `from` starts an episode (the last one may have been given up
 * without an end): then it never continues the last transition. *seq (may be NULL) gets the
 * transition's index. */
#define DFQ_LOOP_EPISODE_START 4u
int dfq_loop_add_transition_images(dfq_loop *loop, const uint8_t *from, int action,
                                   double reward, const uint8_t *to, unsigned flags, size_t *seq);

/* 1 if the next dfq_loop_update will train an autoencoder (never while a trial runs). */
int dfq_loop_training_due(const dfq_loop *loop);
/* Steps C (if due), D and E. report may be NULL. E runs once an encoder was trained and
 * transitions are stored. */
int dfq_loop_update(dfq_loop *loop, dfq_loop_report *report);

/* The changes of feature space an update of dfq_loop_update_given makes in step C instead of
 * training: another run's, replayed (dfq-experiment --encoders-from). */
typedef enum dfq_loop_change {
    DFQ_LOOP_CHANGE_NONE = 0,  /* the feature space stays */
    DFQ_LOOP_CHANGE_FINAL = 1, /* the given autoencoder replaces it (the next generation), as an
                                  accepted candidate: final at once */
    DFQ_LOOP_CHANGE_TRIAL = 2, /* the same on trial: the previous one is kept alongside */
    DFQ_LOOP_CHANGE_KEEP = 3,  /* the trial ends: the candidate is final */
    DFQ_LOOP_CHANGE_REVERT = 4 /* the trial ends in a revert: the previous feature space is
                                  back, as in DFQ_LOOP_ACCEPT_TRIAL's */
} dfq_loop_change;

/* An update whose step C is `change` (ae: the autoencoder of FINAL and TRIAL, same topology,
 * copied; else ignored) instead of the schedule's training and the acceptance rule's
 * decision: each change does to the codes, the approximator (kept for the transfer, or
 * reinstated) and the generation exactly what the same change does in dfq_loop_update, then
 * steps D and E as there (refit_growth, transfer, unhit ... from the config). From the first
 * call on the loop trains no autoencoder of its own (dfq_loop_training_due is 0,
 * dfq_loop_next_training SIZE_MAX): drive it with this function alone. The report marks
 * FINAL and TRIAL as trained (trial DFQ_LOOP_TRIAL_STARTED for TRIAL; the trial means NaN),
 * KEEP and REVERT as the trial's end. DFQ_ERR_INVALID for a bad change or autoencoder,
 * DFQ_ERR_STATE for FINAL or TRIAL while a trial runs or KEEP or REVERT while none does. */
int dfq_loop_update_given(dfq_loop *loop, dfq_loop_change change, const dfq_net *ae, dfq_loop_report *report);

int dfq_loop_generation(const dfq_loop *loop);
/* DFQ_LOOP_ACCEPT_TRIAL: 1 while the current generation is on trial (the previous one kept
 * alongside); *episodes (may be NULL) gets its complete episodes so far. */
int dfq_loop_trial_running(const dfq_loop *loop, size_t *episodes);
size_t dfq_loop_observations(const dfq_loop *loop);
/* The pixels of one stored observation, and the frames per autoencoder input (config). */
size_t dfq_loop_pixels(const dfq_loop *loop);
size_t dfq_loop_frames(const dfq_loop *loop);
size_t dfq_loop_transitions(const dfq_loop *loop);
/* Observations the next autoencoder will be trained at. */
size_t dfq_loop_next_training(const dfq_loop *loop);
const uint8_t *dfq_loop_observation(const dfq_loop *loop, size_t id);
/* The current autoencoder (generation 0: random weights) and its encoder half. */
const dfq_net *dfq_loop_autoencoder(const dfq_loop *loop);
const dfq_net *dfq_loop_encoder(const dfq_loop *loop);
/* The current Q-function, or NULL before the first FQI. */
const dfq_approx *dfq_loop_qfunction(const dfq_loop *loop);
/* Codes of the observations [observations][code size] under the current encoder, valid up
 * to the last update (observations added since are not yet encoded). */
const float *dfq_loop_codes(const dfq_loop *loop, size_t *encoded);

/* The state features of stored transition t (0 <= t < dfq_loop_transitions) under the
 * current encoder, as FQI sees them: from and to [feature size] (the code size, twice that
 * with velocity). Valid for the observations encoded by the last update. 0 or
 * DFQ_ERR_INVALID. */
int dfq_loop_transition_features(const dfq_loop *loop, size_t t, float *from, float *to);
/* FQI's state features per observation: the code size, or twice it with velocity. */
size_t dfq_loop_feature_size(const dfq_loop *loop);

/* The measure of DFQ_LOOP_ACCEPT_RESIDUAL for the feature space given by codes
 * [dfq_loop_observations][code size] (one per stored observation, e.g. dfq_loop_codes after
 * an update): the mean squared Bellman residual, on the held-out fraction cfg.holdout of the
 * stored transitions (drawn from the seed and the current generation: the same transitions
 * for every codes), of the Q-function FQI fits from Q_0 = 0 on the others with a fresh
 * approximator of the configured kind whose geometry is fitted to these codes. Held-out
 * transitions whose action no fitted transition took are left out. *held (may be NULL) gets
 * the number of held-out transitions measured. *residual is NaN when none is, or when no
 * transition is left to fit. 0 or a DFQ_ERR_*. */
int dfq_loop_heldout_residual(const dfq_loop *loop, const float *codes, double *residual, size_t *held);

/* A model file for the agent: a DFQ_MODEL_NET section with the encoder, a
 * DFQ_MODEL_QFUNCTION section with the Q-function (absent before the first FQI) and a
 * DFQ_MODEL_META section with the generation, observations and transitions
 * (dfq_model_meta_format). */
int dfq_loop_model(const dfq_loop *loop, uint8_t **out, size_t *out_len);

/* Resume: installs ae (same topology; copied) as generation `generation`, trained at
 * `trained_at` observations, so the next training happens at growth x trained_at. Call
 * after re-adding the stored transitions and before dfq_loop_update. A trial is not
 * resumed: the generation is final, and the episodes that start at or after observation
 * trained_at count as the ones it acted in. */
int dfq_loop_restore(dfq_loop *loop, const dfq_net *ae, int generation, size_t trained_at);

#endif
