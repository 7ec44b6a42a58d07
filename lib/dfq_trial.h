/* dfq_trial.h: the bookkeeping of the DFQ loop's trial acceptance rule
 * (DFQ_LOOP_ACCEPT_TRIAL, lib/dfq_loop.h): the undiscounted return of every complete training
 * episode in the stored transitions, stamped with the feature space that acted in it, and the
 * verdict that compares a candidate's trial episodes with the episodes before it.
 *
 * An episode is a run of stored transitions each continuing the one before (its `from` is the
 * previous one's successor, which did not end the episode); it is complete when a transition
 * ends it (terminal or timeout). A run cut before its end (the next transition starts another
 * episode) is not counted. Its stamp is the one given with its first transition.
 */
#ifndef DFQ_TRIAL_H
#define DFQ_TRIAL_H

#include <stddef.h>
#include <stdint.h>

/* One complete episode. */
typedef struct dfq_trial_episode {
    size_t first;   /* index of its first transition */
    double ret;     /* the sum of its rewards */
    uint32_t stamp; /* the feature space that acted (given with its first transition) */
} dfq_trial_episode;

typedef struct dfq_trial_ledger {
    dfq_trial_episode *v; /* complete episodes in the order they ended */
    size_t n, cap;
    dfq_trial_episode open; /* the episode under way, if is_open */
    int is_open;
} dfq_trial_ledger;

/* An empty ledger (no allocation). */
void dfq_trial_ledger_init(dfq_trial_ledger *l);
void dfq_trial_ledger_free(dfq_trial_ledger *l);
/* Stored transition t: `continues` the open episode (else it starts one, stamped `stamp`, and
 * an open one is dropped), its reward, whether it `ends` the episode. 0, or DFQ_ERR_NOMEM with
 * the ledger unchanged. */
int dfq_trial_ledger_add(dfq_trial_ledger *l, size_t t, int continues, double reward, int ends,
                         uint32_t stamp);
/* The complete episodes stamped `stamp`. */
size_t dfq_trial_ledger_count(const dfq_trial_ledger *l, uint32_t stamp);
/* The mean return of the first (from_end 0) or the last (from_end 1) `count` complete
 * episodes stamped `stamp`, or of all of them if there are fewer; *n (may be NULL) gets how
 * many were averaged. NaN when none. */
double dfq_trial_ledger_mean(const dfq_trial_ledger *l, uint32_t stamp, size_t count, int from_end,
                             size_t *n);
/* Gives every complete episode whose first transition is at or after `first` (and the open
 * one) the stamp `stamp`. */
void dfq_trial_ledger_restamp(dfq_trial_ledger *l, size_t first, uint32_t stamp);

/* The verdict on a trial: 1 (revert) if the trial's mean return is below the mean before it
 * by more than margin, else 0 (keep). NaN means (no episodes on a side) keep. */
int dfq_trial_verdict(double mean_before, double mean_trial, double margin);

#endif
