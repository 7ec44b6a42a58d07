/* dfq_trial.c: the episode returns and the verdict of the trial acceptance rule
 * (dfq_trial.h). */
#include "dfq_trial.h"

#include <math.h>
#include <string.h>

#include "dfq_alloc.h"
#include "dfq_error.h"

void dfq_trial_ledger_init(dfq_trial_ledger *l)
{
    memset(l, 0, sizeof *l);
}

void dfq_trial_ledger_free(dfq_trial_ledger *l)
{
    if (l)
        dfq_free(l->v);
    if (l)
        dfq_trial_ledger_init(l);
}

int dfq_trial_ledger_add(dfq_trial_ledger *l, size_t t, int continues, double reward, int ends,
                         uint32_t stamp)
{
    if (ends) { /* room first: a failure leaves the ledger as it was */
        int rc = dfq_grow((void **)&l->v, &l->cap, l->n + 1, 64, sizeof *l->v);
        if (rc)
            return rc;
    }
    if (!continues || !l->is_open) {
        l->open = (dfq_trial_episode){t, 0.0, stamp};
        l->is_open = 1;
    }
    l->open.ret += reward;
    if (ends) {
        l->v[l->n++] = l->open;
        l->is_open = 0;
    }
    return DFQ_OK;
}

size_t dfq_trial_ledger_count(const dfq_trial_ledger *l, uint32_t stamp)
{
    size_t n = 0;
    for (size_t i = 0; i < l->n; i++)
        n += l->v[i].stamp == stamp;
    return n;
}

double dfq_trial_ledger_mean(const dfq_trial_ledger *l, uint32_t stamp, size_t count, int from_end,
                             size_t *n)
{
    double sum = 0.0;
    size_t k = 0;
    for (size_t i = 0; i < l->n && k < count; i++) {
        const dfq_trial_episode *e = &l->v[from_end ? l->n - 1 - i : i];
        if (e->stamp == stamp) {
            sum += e->ret;
            k++;
        }
    }
    if (n)
        *n = k;
    return k ? sum / (double)k : NAN;
}

void dfq_trial_ledger_restamp(dfq_trial_ledger *l, size_t first, uint32_t stamp)
{
    for (size_t i = 0; i < l->n; i++)
        if (l->v[i].first >= first)
            l->v[i].stamp = stamp;
    if (l->is_open && l->open.first >= first)
        l->open.stamp = stamp;
}

int dfq_trial_verdict(double mean_before, double mean_trial, double margin)
{
    return mean_before - mean_trial > margin; /* false for a NaN */
}
