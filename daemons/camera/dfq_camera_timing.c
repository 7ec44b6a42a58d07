/* dfq_camera_timing.c: dfq-camera's timing records and their summary (dfq_camera_timing.h). */
#include "dfq_camera_timing.h"

#include <inttypes.h>
#include <math.h>
#include <stdlib.h>

#include "dfq_alloc.h"

void dfq_camera_timing_add(dfq_camera_timing *t, const dfq_camera_record *r)
{
    if (dfq_grow((void **)&t->rec, &t->caprec, t->nrec + 1, 4096, sizeof *t->rec))
        return; /* statistics are best effort */
    t->rec[t->nrec++] = *r;
}

static int cmp_i64(const void *a, const void *b)
{
    int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
    return (x > y) - (x < y);
}

static int64_t field_of(const dfq_camera_record *r, dfq_camera_timing_field field)
{
    return field == DFQ_TIMING_PAIR ? r->pair_us : field == DFQ_TIMING_LATENCY ? r->latency_us : r->cycle_us;
}

size_t dfq_camera_timing_percentiles(const dfq_camera_timing *t, dfq_camera_timing_field field, int want,
                                     double *median_ms, double *p99_ms, double *mean_ms)
{
    *median_ms = *p99_ms = *mean_ms = NAN;
    int64_t *v = malloc((t->nrec ? t->nrec : 1) * sizeof *v);
    size_t n = 0;
    double sum = 0;
    if (!v)
        return 0;
    for (size_t i = 0; i < t->nrec; i++) {
        const dfq_camera_record *r = &t->rec[i];
        int64_t x = field_of(r, field);
        if (x < 0 || (want != -2 && r->busy != want))
            continue;
        v[n++] = x;
        sum += (double)x;
    }
    if (n) {
        qsort(v, n, sizeof *v, cmp_i64);
        *median_ms = v[(n - 1) / 2] / 1000.0;
        size_t k = (size_t)ceil(0.99 * (double)n);
        *p99_ms = v[(k ? k : 1) - 1] / 1000.0;
        *mean_ms = sum / (double)n / 1000.0;
    }
    free(v);
    return n;
}

void dfq_camera_timing_write_summary(const dfq_camera_timing *t, FILE *f)
{
    static const char *names[3] = {"pairing (drawn signal -> frame)", "frame-to-action (capture -> action published)",
                                   "cycle (capture -> next step's capture)"};
    static const struct {
        int want;
        const char *label;
    } parts[3] = {{-2, "all"}, {1, "trainer training"}, {0, "trainer idle"}};
    for (int field = 0; field < 3; field++)
        for (int k = 0; k < 3; k++) {
            double med, p99, mean;
            size_t n = dfq_camera_timing_percentiles(t, (dfq_camera_timing_field)field, parts[k].want, &med, &p99,
                                                     &mean);
            if (!n)
                continue;
            fprintf(f, "%s, %s: n %zu, median %.2f ms, p99 %.2f ms, mean %.2f ms", names[field], parts[k].label, n,
                    med, p99, mean);
            if (field == DFQ_TIMING_CYCLE)
                fprintf(f, " -> %.1f images/s end to end", 1000.0 / mean);
            fputc('\n', f);
        }
}

int dfq_camera_timing_write_csv(const dfq_camera_timing *t, const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f)
        return -1;
    fprintf(f, "capture_utime,episode,step,pair_us,latency_us,cycle_us,trainer_busy\n");
    for (size_t i = 0; i < t->nrec; i++) {
        const dfq_camera_record *r = &t->rec[i];
        fprintf(f, "%" PRId64 ",%" PRId64 ",%d,%" PRId64 ",", r->utime, r->episode, r->step, r->pair_us);
        if (r->latency_us >= 0)
            fprintf(f, "%" PRId64, r->latency_us);
        fputc(',', f);
        if (r->cycle_us >= 0)
            fprintf(f, "%" PRId64, r->cycle_us);
        fprintf(f, ",%d\n", r->busy);
    }
    return fclose(f) == 0 ? 0 : -1;
}

void dfq_camera_timing_free(dfq_camera_timing *t)
{
    dfq_free(t->rec);
    t->rec = NULL;
    t->nrec = t->caprec = 0;
}
