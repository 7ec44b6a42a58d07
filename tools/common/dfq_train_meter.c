/* dfq_train_meter.c: the progress lines of a long training (dfq_train_meter.h). */
#include "dfq_train_meter.h"

#include <stdio.h>

void dfq_train_meter_init(dfq_train_meter *m, double interval, int stage_ends)
{
    *m = (dfq_train_meter){.interval = interval, .stage_ends = stage_ends};
}

int dfq_train_meter_line(dfq_train_meter *m, const dfq_train_progress *p, int force, char *buf,
                         size_t size)
{
    if (m->stage && (p->elapsed < m->prev_elapsed || (p->stage == m->stage && p->epoch <= m->prev_epoch)))
        dfq_train_meter_init(m, m->interval, m->stage_ends); /* a new training */
    m->prev_elapsed = p->elapsed;
    m->prev_epoch = p->epoch;
    if (m->stage != p->stage) {
        m->stage = p->stage;
        m->stage_start = p->elapsed;
        m->stage_epoch = p->epoch;
    }
    int due = force || p->elapsed - m->last_line >= m->interval ||
              (m->stage_ends && p->epoch == p->epochs);
    if (!due)
        return 0;
    /* seconds an epoch since the stage was first seen (after its epoch stage_epoch) */
    long epochs_seen = p->epoch - m->stage_epoch;
    double per_epoch = epochs_seen > 0 ? (p->elapsed - m->stage_start) / (double)epochs_seen : 0.0;
    snprintf(buf, size, "[%s %d/%d] epoch %ld/%ld  error %.4f  elapsed %.1f s  stage eta %.1f s",
             p->stage_name, p->stage, p->stages, p->epoch, p->epochs, p->error, p->elapsed,
             per_epoch * (double)(p->epochs - p->epoch));
    m->last_line = p->elapsed;
    return 1;
}
