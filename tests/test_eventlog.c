/* test_eventlog.c: the corruption test of the logs that hold what a user recorded
 * (daemons/protocol/dfq_eventlog.h). A log like a run's transitions.lcmlog (185 transitions of
 * 30x30 images and an update_t after every 20th, as the trainer writes them: sealed) and the
 * same events as lcm-logger writes them (unsealed) are damaged in every way a disk or a
 * crash damages a file, and recovered:
 *   - one bit flipped at many offsets: sync words, event numbers, lengths, channel names,
 *     payloads and seals of a sample of the events, and a stride over the whole file;
 *   - the file cut at many offsets (a crash in the middle of a write);
 *   - a random file and an empty file.
 * After each: every record the damage did not touch is in the recovered log, byte for byte
 * and in order (checked by sequence number and bytes against the original); in the sealed
 * log no damaged record is ever kept and every flipped byte lies in a reported region (a
 * damaged seal too); the
 * quarantine file holds exactly the bytes of the reported regions; a file that is not a log
 * is refused and left as it was. The totals are printed for docs/reliability.md. */
#include "dfq_check.h"
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_channels.h"
#include "dfq_crc32.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_obslog.h"
#include "dfq_proto.h"
#include "dfq_rng.h"
#include "lcmtypes/dfq_log_seal_t.h"
#include "lcmtypes/dfq_transition_t.h"
#include "lcmtypes/dfq_update_t.h"

#define TRANSITIONS 185
#define SIDE 30
#define MAX_RECORDS 256

/* One event of the original log. */
typedef struct record {
    long offset;
    size_t bytes, event_bytes; /* with its seal; the event alone */
    char channel[32];
    uint8_t *data;
    size_t size;
    int64_t seq; /* transitions; 0 for updates */
} record;

typedef struct original {
    uint8_t *bytes;
    size_t n;
    record r[MAX_RECORDS];
    size_t count;
    int sealed;
} original;

static char dir[64];

static void path_in(char *out, size_t cap, const char *name)
{
    snprintf(out, cap, "%s/%s", dir, name);
}

static uint8_t *read_whole(const char *path, size_t *n)
{
    FILE *f = fopen(path, "rb");
    ck_assert_msg(f != NULL, "%s: %s", path, strerror(errno));
    fseek(f, 0, SEEK_END);
    long len = ftell(f);
    rewind(f);
    uint8_t *b = malloc(len > 0 ? (size_t)len : 1);
    ck_assert_ptr_nonnull(b);
    ck_assert_uint_eq(fread(b, 1, (size_t)len, f), (size_t)len);
    fclose(f);
    *n = (size_t)len;
    return b;
}

static void write_whole(const char *path, const uint8_t *b, size_t n)
{
    FILE *f = fopen(path, "wb");
    ck_assert_ptr_nonnull(f);
    ck_assert_uint_eq(fwrite(b, 1, n, f), n);
    ck_assert_int_eq(fclose(f), 0);
}

static int encode_transition(int64_t seq, dfq_rng *rng, uint8_t *buf, int cap)
{
    static uint8_t a[SIDE * SIDE], b[SIDE * SIDE];
    for (int i = 0; i < SIDE * SIDE; i++) {
        a[i] = (uint8_t)dfq_rng_below(rng, 256);
        b[i] = (uint8_t)dfq_rng_below(rng, 256);
    }
    dfq_transition_t t;
    memset(&t, 0, sizeof t);
    t.utime = 1000 + seq;
    t.seq = seq;
    t.observation.episode = t.next_observation.episode = 1 + (seq - 1) / 20;
    t.observation.step = (int32_t)((seq - 1) % 20);
    t.next_observation.step = t.observation.step + 1;
    t.observation.width = t.observation.height = SIDE;
    t.next_observation.width = t.next_observation.height = SIDE;
    t.observation.num_pixels = t.next_observation.num_pixels = SIDE * SIDE;
    t.observation.pixels = a;
    t.next_observation.pixels = b;
    t.action = (int8_t)(seq % 4);
    t.reward = t.next_observation.reward = -1.0;
    t.timeout = t.next_observation.timeout = seq % 20 == 0;
    return dfq_transition_t_encode(buf, 0, cap, &t);
}

static int encode_update(int64_t k, uint8_t *buf, int cap)
{
    dfq_update_t u;
    memset(&u, 0, sizeof u);
    u.utime = 5000 + k;
    u.update = k;
    u.seq = 20 * k;
    u.model_id = k;
    u.generation = 1;
    return dfq_update_t_encode(buf, 0, cap, &u);
}

static int note_record(void *user, const dfq_eventlog_event *ev)
{
    original *o = user;
    ck_assert_uint_lt(o->count, MAX_RECORDS);
    record *r = &o->r[o->count++];
    r->offset = ev->offset;
    r->bytes = ev->bytes;
    r->event_bytes = 28 + strlen(ev->channel) + ev->size;
    snprintf(r->channel, sizeof r->channel, "%s", ev->channel);
    r->data = malloc(ev->size);
    ck_assert_ptr_nonnull(r->data);
    memcpy(r->data, ev->data, ev->size);
    r->size = ev->size;
    dfq_proto_transition t;
    r->seq = !strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) && !dfq_proto_parse_transition(ev->data, ev->size, &t)
                 ? t.seq
                 : 0;
    return 0;
}

/* Writes the run's log, sealed (as the trainer does) or unsealed (as lcm-logger does). */
static void make_original(original *o, int sealed)
{
    memset(o, 0, sizeof *o);
    o->sealed = sealed;
    char path[128];
    path_in(path, sizeof path, sealed ? "sealed.lcmlog" : "unsealed.lcmlog");
    unlink(path);
    dfq_eventlog *log = NULL;
    dfq_obslog_writer *w = NULL;
    if (sealed)
        ck_assert_int_eq(dfq_eventlog_open(path, &log, NULL, NULL, 0), 0);
    else
        ck_assert_int_eq(dfq_obslog_writer_open(path, &w), 0);
    dfq_rng rng;
    dfq_rng_seed(&rng, 2010);
    static uint8_t buf[4096];
    for (int64_t seq = 1; seq <= TRANSITIONS; seq++) {
        int n = encode_transition(seq, &rng, buf, sizeof buf);
        ck_assert_int_gt(n, 0);
        if (sealed)
            ck_assert_int_eq(dfq_eventlog_append(log, DFQ_CHANNEL_TRANSITION, 1000 + seq, buf, (size_t)n), 0);
        else
            ck_assert_int_eq(dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_TRANSITION, 1000 + seq, buf, n), 0);
        if (seq % 20 == 0) {
            n = encode_update(seq / 20, buf, sizeof buf);
            if (sealed)
                ck_assert_int_eq(dfq_eventlog_append(log, DFQ_CHANNEL_UPDATE, 5000 + seq, buf, (size_t)n), 0);
            else
                ck_assert_int_eq(dfq_obslog_writer_write_raw(w, DFQ_CHANNEL_UPDATE, 5000 + seq, buf, n), 0);
        }
    }
    ck_assert_int_eq(sealed ? dfq_eventlog_close(log) : dfq_obslog_writer_close(w), 0);
    o->bytes = read_whole(path, &o->n);
    dfq_eventlog_report rep;
    ck_assert_int_eq(dfq_eventlog_scan_buffer(o->bytes, o->n, note_record, o, &rep), 0);
    ck_assert_int_eq(rep.damaged, 0);
    ck_assert_uint_eq(o->count, TRANSITIONS + TRANSITIONS / 20);
    ck_assert_int_eq(rep.sealed, sealed ? (long)o->count : 0);
}

static void free_original(original *o)
{
    for (size_t i = 0; i < o->count; i++)
        free(o->r[i].data);
    free(o->bytes);
}

/* What the recovered log holds. */
typedef struct recovered {
    const original *o;
    size_t next;       /* the next original record expected (matching in order) */
    int matched[MAX_RECORDS];
    long foreign;      /* events on our channels that are no original record */
} recovered;

static int match_record(void *user, const dfq_eventlog_event *ev)
{
    recovered *rv = user;
    const original *o = rv->o;
    for (size_t i = rv->next; i < o->count; i++) {
        const record *r = &o->r[i];
        if (!strcmp(r->channel, ev->channel) && r->size == ev->size && !memcmp(r->data, ev->data, ev->size)) {
            rv->matched[i] = 1;
            rv->next = i + 1;
            return 0;
        }
    }
    if (!strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) || !strcmp(ev->channel, DFQ_CHANNEL_UPDATE))
        rv->foreign++;
    return 0;
}

typedef struct totals {
    long trials, kept, damaged_records, regions, quarantined;
} totals;

/* Checks that the quarantine file holds the bytes of the regions its index lists. */
static void check_quarantine(const char *q, const uint8_t *damaged, long expect_bytes)
{
    size_t n = 0;
    uint8_t *bytes = read_whole(q, &n);
    ck_assert_int_eq((long)n, expect_bytes);
    char index[256];
    snprintf(index, sizeof index, "%s.txt", q);
    FILE *f = fopen(index, "r");
    ck_assert_ptr_nonnull(f);
    char line[512];
    size_t at = 0;
    while (fgets(line, sizeof line, f)) {
        long off, len;
        char kind[32];
        if (line[0] == '#')
            continue;
        ck_assert_int_eq(sscanf(line, "%ld %ld %31s", &off, &len, kind), 3);
        ck_assert_uint_le(at + (size_t)len, n);
        ck_assert_msg(!memcmp(bytes + at, damaged + off, (size_t)len), "quarantined bytes at %ld differ", off);
        at += (size_t)len;
    }
    ck_assert_uint_eq(at, n);
    fclose(f);
    free(bytes);
    unlink(q);
    unlink(index);
}

/* Recovers the damaged copy; `touched(i)` says whether record i was damaged. */
static void recover_and_check(const original *o, const uint8_t *damaged, size_t n, const int *touched,
                              long flip_at, totals *t)
{
    char path[128], q[4200];
    path_in(path, sizeof path, "trial.lcmlog");
    write_whole(path, damaged, n);
    dfq_eventlog_report rep;
    int rc = dfq_eventlog_recover(path, &rep, q, sizeof q);
    ck_assert_msg(rc == 0, "recovery failed: %s (flip at %ld)", dfq_strerror(rc), flip_at);
    recovered rv = {o, 0, {0}, 0};
    dfq_eventlog_report after;
    ck_assert_int_eq(dfq_eventlog_scan(path, match_record, &rv, &after), 0);
    ck_assert_int_eq(after.damaged, 0);
    long lost_damaged = 0;
    for (size_t i = 0; i < o->count; i++) {
        ck_assert_msg(rv.matched[i] || touched[i], "%s log, damage at %ld: intact record %zu (seq %lld) lost",
                      o->sealed ? "sealed" : "unsealed", flip_at, i, (long long)o->r[i].seq);
        t->kept += rv.matched[i];
        lost_damaged += !rv.matched[i];
    }
    if (o->sealed) {
        ck_assert_msg(rv.foreign == 0, "sealed log, damage at %ld: a damaged record was kept", flip_at);
        ck_assert_msg(lost_damaged == 0 || rep.damaged > 0, "damage at %ld not reported", flip_at);
    }
    if (o->sealed && flip_at >= 0) { /* sealed: every flip is seen, in a region that covers it */
        int covered = 0;
        for (size_t k = 0; k < rep.listed; k++)
            covered |= rep.region[k].offset <= flip_at && flip_at < rep.region[k].offset + rep.region[k].length;
        ck_assert_msg(covered || (size_t)rep.damaged > rep.listed, "flip at %ld: no region covers it", flip_at);
    }
    if (rep.damaged)
        check_quarantine(q, damaged, rep.damaged_bytes);
    else
        ck_assert_str_eq(q, "");
    t->trials++;
    t->damaged_records += lost_damaged;
    t->regions += rep.damaged;
    t->quarantined += rep.damaged_bytes;
}

/* Flips bit `bit` of byte `at` and recovers. */
static void flip_trial(const original *o, long at, int bit, totals *t)
{
    uint8_t *b = malloc(o->n);
    ck_assert_ptr_nonnull(b);
    memcpy(b, o->bytes, o->n);
    b[at] ^= (uint8_t)(1u << bit);
    int touched[MAX_RECORDS] = {0};
    for (size_t i = 0; i < o->count; i++) /* the record and its seal */
        touched[i] = o->r[i].offset <= at && at < o->r[i].offset + (long)o->r[i].bytes;
    recover_and_check(o, b, o->n, touched, at, t);
    free(b);
}

/* Offsets inside record i to damage: its sync word, event number, timestamp, both lengths,
 * channel name, payload (start, middle, end) and, sealed, its seal's sync word, lengths,
 * channel and CRCs. */
static void record_offsets(const original *o, size_t i, long *off, int *n)
{
    const record *r = &o->r[i];
    long e = r->offset, cl = (long)strlen(r->channel), d = e + 28 + cl, s = e + (long)r->event_bytes;
    long list[] = {e, e + 3, e + 7, e + 15, e + 23, e + 27, e + 28, e + 28 + cl / 2, d, d + (long)r->size / 2,
                   d + (long)r->size - 1, s, s + 2, s + 23, s + 27, s + 30, s + 40, s + 48, s + 55};
    *n = 0;
    for (size_t k = 0; k < sizeof list / sizeof list[0]; k++)
        if (list[k] < e + (long)r->bytes)
            off[(*n)++] = list[k];
}

static void flip_sweep(int sealed, totals *t)
{
    original o;
    make_original(&o, sealed);
    for (size_t i = 0; i < o.count; i += 7) {
        long off[32];
        int n;
        record_offsets(&o, i, off, &n);
        for (int k = 0; k < n; k++)
            flip_trial(&o, off[k], k % 8, t);
    }
    for (long at = 5; at < (long)o.n; at += 1009) /* anywhere */
        flip_trial(&o, at, (int)(at % 8), t);
    /* two records damaged far apart: both skipped, all between them kept */
    uint8_t *b = malloc(o.n);
    memcpy(b, o.bytes, o.n);
    int touched[MAX_RECORDS] = {0};
    size_t hit[2] = {30, 150};
    for (int k = 0; k < 2; k++) {
        b[o.r[hit[k]].offset + 40] ^= 0x10;
        touched[hit[k]] = 1;
    }
    recover_and_check(&o, b, o.n, touched, -1, t);
    free(b);
    free_original(&o);
}

/* Cut at `at`: the records that end at or before it are kept, and nothing else (sealed: with
 * their seals; an event whose seal was cut short was never synced, so never acknowledged). */
static void cut_trial(const original *o, long at, totals *t)
{
    int touched[MAX_RECORDS] = {0};
    /* sealed: an append is whole with its seal; but the very first event of a log, its seal
     * cut within its first 40 bytes (header and channel name), cannot be told from an
     * unsealed log's event and is kept */
    for (size_t i = 0; i < o->count; i++) {
        long event_end = o->r[i].offset + (long)o->r[i].event_bytes;
        int first_kept = i == 0 && at >= event_end && at < event_end + 40;
        touched[i] = o->r[i].offset + (long)(o->sealed && !first_kept ? o->r[i].bytes : o->r[i].event_bytes) > at;
    }
    char path[128], q[4200];
    path_in(path, sizeof path, "trial.lcmlog");
    write_whole(path, o->bytes, (size_t)at);
    dfq_eventlog_report rep;
    ck_assert_int_eq(dfq_eventlog_recover(path, &rep, q, sizeof q), 0);
    recovered rv = {o, 0, {0}, 0};
    ck_assert_int_eq(dfq_eventlog_scan(path, match_record, &rv, NULL), 0);
    for (size_t i = 0; i < o->count; i++) {
        ck_assert_msg(rv.matched[i] == !touched[i], "cut at %ld: record %zu %s", at, i,
                      touched[i] ? "cut short but kept" : "complete but lost");
        t->kept += rv.matched[i];
    }
    ck_assert(rep.damaged <= 1);
    if (rep.damaged) {
        ck_assert(rep.region[0].torn);
        check_quarantine(q, o->bytes, rep.damaged_bytes);
    }
    t->trials++;
    t->regions += rep.damaged;
    t->quarantined += rep.damaged_bytes;
}

static void cut_sweep(int sealed, totals *t)
{
    original o;
    make_original(&o, sealed);
    for (long at = 1; at < (long)o.n; at += 1013)
        cut_trial(&o, at, t);
    for (size_t i = 1; i < o.count; i += 23) /* 0 to 3 bytes of the next header; inside a seal */
        for (long d = 0; d <= 3; d++) {
            cut_trial(&o, o.r[i].offset + d, t);
            if (sealed)
                cut_trial(&o, o.r[i].offset + (long)o.r[i].event_bytes + 1 + d, t);
        }
    cut_trial(&o, (long)o.n, t);
    free_original(&o);
}

static void print_totals(const char *what, const totals *t)
{
    printf("eventlog: %-28s %5ld trials, %7ld intact records kept, %4ld damaged records skipped, "
           "%5ld regions (%ld bytes) quarantined\n",
           what, t->trials, t->kept, t->damaged_records, t->regions, t->quarantined);
}

START_TEST(bit_flips_cost_the_damaged_records_only)
{
    for (int sealed = 1; sealed >= 0; sealed--) {
        totals t = {0};
        flip_sweep(sealed, &t);
        print_totals(sealed ? "one bit flipped, sealed:" : "one bit flipped, unsealed:", &t);
        ck_assert_int_gt(t.trials, 300);
    }
}
END_TEST

START_TEST(a_cut_keeps_every_complete_record)
{
    for (int sealed = 1; sealed >= 0; sealed--) {
        totals t = {0};
        cut_sweep(sealed, &t);
        print_totals(sealed ? "cut short, sealed:" : "cut short, unsealed:", &t);
        ck_assert_int_gt(t.trials, 300);
    }
}
END_TEST

START_TEST(a_file_that_is_not_a_log_is_refused_untouched)
{
    char path[128], q[4200];
    path_in(path, sizeof path, "random.lcmlog");
    uint8_t junk[4096];
    dfq_rng rng;
    dfq_rng_seed(&rng, 7);
    for (size_t i = 0; i < sizeof junk; i++)
        junk[i] = (uint8_t)dfq_rng_below(&rng, 256);
    write_whole(path, junk, sizeof junk);
    dfq_eventlog_report rep;
    ck_assert_int_eq(dfq_eventlog_recover(path, &rep, q, sizeof q), DFQ_ERR_NOT_A_LOG);
    dfq_eventlog *log = NULL;
    ck_assert_int_eq(dfq_eventlog_open(path, &log, &rep, q, sizeof q), DFQ_ERR_NOT_A_LOG);
    ck_assert_ptr_null(log);
    size_t n = 0;
    uint8_t *after = read_whole(path, &n);
    ck_assert_uint_eq(n, sizeof junk);
    ck_assert(!memcmp(after, junk, n));
    free(after);
    char quarantine[200];
    snprintf(quarantine, sizeof quarantine, "%s.damaged-1", path);
    ck_assert_int_eq(access(quarantine, F_OK), -1);
    /* text that happens to start like nothing at all */
    write_whole(path, (const uint8_t *)"hello", 5);
    ck_assert_int_eq(dfq_eventlog_scan(path, NULL, NULL, &rep), DFQ_ERR_NOT_A_LOG);
    /* an empty file is an empty log; a missing one a new log */
    write_whole(path, junk, 0);
    ck_assert_int_eq(dfq_eventlog_scan(path, NULL, NULL, &rep), 0);
    ck_assert_int_eq(rep.events, 0);
    unlink(path);
    ck_assert_int_eq(dfq_eventlog_recover(path, &rep, q, sizeof q), 0);
    ck_assert_int_eq(dfq_eventlog_scan(path, NULL, NULL, NULL), DFQ_ERR_IO);
    /* a folder */
    ck_assert_int_eq(dfq_eventlog_scan(dir, NULL, NULL, NULL), DFQ_ERR_IO);
    ck_assert_int_eq(errno, EISDIR);
}
END_TEST

START_TEST(the_seal_matches_the_generated_type)
{
    char path[128];
    path_in(path, sizeof path, "one.lcmlog");
    unlink(path);
    dfq_eventlog *log = NULL;
    ck_assert_int_eq(dfq_eventlog_open(path, &log, NULL, NULL, 0), 0);
    ck_assert_int_eq(dfq_eventlog_append(log, "X", 1, "abc", 3), 0);
    ck_assert_int_eq(dfq_eventlog_append(log, "", 1, "abc", 3), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_eventlog_append(log, "A B", 1, "abc", 3), DFQ_ERR_INVALID);
    ck_assert_int_eq(dfq_eventlog_close(log), 0);
    size_t n = 0;
    uint8_t *b = read_whole(path, &n);
    ck_assert_uint_eq(n, 28 + 1 + 3 + 28 + 12 + 16);
    const uint8_t *seal = b + 32 + 28 + 12;
    ck_assert(!memcmp(b + 32 + 28, DFQ_CHANNEL_LOG_SEAL, 12));
    dfq_log_seal_t s;
    ck_assert_int_eq(dfq_log_seal_t_decode(seal, 0, 16, &s), 16);
    ck_assert_uint_eq((uint32_t)s.event_crc, dfq_crc32(0, b, 32));
    ck_assert_uint_eq((uint32_t)s.seal_crc, dfq_crc32(0, b + 32, 28 + 12 + 12)); /* the seal up to it */
    free(b);
    unlink(path);
}
END_TEST

/* The events a scan hands over, by their bytes' CRC (an open_scan callback). */
typedef struct seen {
    uint32_t crc[MAX_RECORDS];
    size_t n;
    size_t fail_at; /* return DFQ_ERR_NOMEM at this event (0: never) */
} seen;

static int note_seen(void *user, const dfq_eventlog_event *ev)
{
    seen *s = user;
    if (s->fail_at && s->n + 1 == s->fail_at)
        return DFQ_ERR_NOMEM;
    ck_assert_uint_lt(s->n, MAX_RECORDS);
    s->crc[s->n++] = dfq_crc32(dfq_crc32(0, ev->channel, strlen(ev->channel)), ev->data, ev->size);
    return 0;
}

/* dfq_eventlog_open_scan hands over, in the recovery's one pass, exactly the events that the
 * recovered log holds; a callback's error stops it before the file is changed. */
START_TEST(opening_hands_over_the_events_the_recovered_log_keeps)
{
    original o;
    make_original(&o, 1);
    char path[128], q[4200];
    path_in(path, sizeof path, "open-scan.lcmlog");
    uint8_t *b = malloc(o.n);
    ck_assert_ptr_nonnull(b);
    memcpy(b, o.bytes, o.n);
    b[o.r[o.count / 2].offset] ^= 0x10; /* the sync word of a middle record */
    write_whole(path, b, o.n);
    dfq_eventlog *log = NULL;
    seen failing = {{0}, 0, 5};
    ck_assert_int_eq(dfq_eventlog_open_scan(path, note_seen, &failing, &log, NULL, q, sizeof q), DFQ_ERR_NOMEM);
    ck_assert_ptr_null(log);
    size_t n = 0;
    uint8_t *now = read_whole(path, &n);
    ck_assert_msg(n == o.n && !memcmp(now, b, n), "a failed open changed the log");
    free(now);
    seen opened = {{0}, 0, 0}, after = {{0}, 0, 0};
    dfq_eventlog_report rep;
    ck_assert_int_eq(dfq_eventlog_open_scan(path, note_seen, &opened, &log, &rep, q, sizeof q), 0);
    ck_assert_int_eq(rep.damaged, 1);
    ck_assert_int_eq(dfq_eventlog_close(log), 0);
    ck_assert_int_eq(dfq_eventlog_scan(path, note_seen, &after, NULL), 0);
    ck_assert_uint_eq(opened.n, o.count - 1);
    ck_assert_uint_eq(opened.n, after.n);
    ck_assert_int_eq(memcmp(opened.crc, after.crc, opened.n * sizeof opened.crc[0]), 0);
    free(b);
    free_original(&o);
}
END_TEST

static void setup(void)
{
    /* in memory where the machine has it: the recoveries sync every file they write, and on
     * a disk a thousand trials' syncs take a minute */
    snprintf(dir, sizeof dir, "/dev/shm/dfq_test_eventlog_%ld", (long)getpid());
    if (mkdir(dir, 0755) != 0) {
        snprintf(dir, sizeof dir, "/tmp/dfq_test_eventlog_%ld", (long)getpid());
        ck_assert_int_eq(mkdir(dir, 0755), 0);
    }
}

static void teardown(void)
{
    char cmd[128];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    ck_assert_int_eq(system(cmd), 0);
}

Suite *dfq_test_suite(void)
{
    Suite *s = suite_create("eventlog");
    TCase *tc = tcase_create("corruption");
    tcase_add_checked_fixture(tc, setup, teardown);
    tcase_set_timeout(tc, 240);
    tcase_add_test(tc, bit_flips_cost_the_damaged_records_only);
    tcase_add_test(tc, a_cut_keeps_every_complete_record);
    tcase_add_test(tc, a_file_that_is_not_a_log_is_refused_untouched);
    tcase_add_test(tc, the_seal_matches_the_generated_type);
    tcase_add_test(tc, opening_hands_over_the_events_the_recovered_log_keeps);
    suite_add_tcase(s, tc);
    return s;
}
