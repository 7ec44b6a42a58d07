/* dfq_eventlog.c: the scanner, recovery and sealed writer of LCM event logs
 * (dfq_eventlog.h). The scanner works on the whole file mapped into memory; it trusts no
 * byte of it. */
#include "dfq_eventlog.h"

#include <errno.h>
#include <limits.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_channels.h"
#include "dfq_crc32.h"
#include "dfq_error.h"
#include "lcmtypes/dfq_log_seal_t.h"

#define MAGIC 0xEDA1DA01u
#define HEADER_BYTES 28
#define SEAL_CHANNEL_BYTES (sizeof DFQ_CHANNEL_LOG_SEAL - 1)
#define SEAL_DATA_BYTES 16 /* fingerprint, event_crc, seal_crc */
#define SEAL_BYTES (HEADER_BYTES + SEAL_CHANNEL_BYTES + SEAL_DATA_BYTES)
#define MAX_DATA ((size_t)INT32_MAX)

static uint32_t get_be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static uint64_t get_be64(const uint8_t *p)
{
    return (uint64_t)get_be32(p) << 32 | get_be32(p + 4);
}

static void put_be32(uint8_t *p, uint32_t v)
{
    for (int i = 3; i >= 0; i--, v >>= 8)
        p[i] = (uint8_t)v;
}

static void put_be64(uint8_t *p, uint64_t v)
{
    put_be32(p, (uint32_t)(v >> 32));
    put_be32(p + 4, (uint32_t)v);
}

static void fill_header(uint8_t h[HEADER_BYTES], int64_t number, int64_t timestamp, size_t channel_len,
                        size_t data_len)
{
    put_be32(h, MAGIC);
    put_be64(h + 4, (uint64_t)number);
    put_be64(h + 12, (uint64_t)timestamp);
    put_be32(h + 20, (uint32_t)channel_len);
    put_be32(h + 24, (uint32_t)data_len);
}

/* The seal the writer puts after an event numbered number - 1 with this timestamp and CRC. */
static void make_seal(uint8_t seal[SEAL_BYTES], int64_t number, int64_t timestamp, uint32_t event_crc)
{
    fill_header(seal, number, timestamp, SEAL_CHANNEL_BYTES, SEAL_DATA_BYTES);
    memcpy(seal + HEADER_BYTES, DFQ_CHANNEL_LOG_SEAL, SEAL_CHANNEL_BYTES);
    uint8_t *d = seal + HEADER_BYTES + SEAL_CHANNEL_BYTES;
    put_be64(d, (uint64_t)__dfq_log_seal_t_get_hash());
    put_be32(d + 8, event_crc);
    put_be32(d + 12, dfq_crc32(0, seal, SEAL_BYTES - 4));
}

static int channel_char_ok(uint8_t c)
{
    return c > 0x20 && c < 0x7f;
}

/* An event's header as read at some offset of the buffer. */
typedef struct frame {
    size_t at, channel_len, data_len, end;
    int64_t number, timestamp;
} frame;

/* Reads a plausible event header at `at` (with the magic unless skip_magic): lengths that
 * fit the buffer, a printable channel name. Returns 1 and *f, else 0. */
static int frame_at(const uint8_t *b, size_t n, size_t at, int skip_magic, frame *f)
{
    if (at > n || n - at < HEADER_BYTES)
        return 0;
    const uint8_t *h = b + at;
    if (!skip_magic && get_be32(h) != MAGIC)
        return 0;
    int32_t cl = (int32_t)get_be32(h + 20), dl = (int32_t)get_be32(h + 24);
    if (cl < 1 || cl > DFQ_EVENTLOG_MAX_CHANNEL || dl < 0)
        return 0;
    size_t left = n - at - HEADER_BYTES;
    if ((size_t)cl > left || (size_t)dl > left - (size_t)cl)
        return 0;
    for (int32_t i = 0; i < cl; i++)
        if (!channel_char_ok(h[HEADER_BYTES + i]))
            return 0;
    f->at = at;
    f->channel_len = (size_t)cl;
    f->data_len = (size_t)dl;
    f->end = at + HEADER_BYTES + (size_t)cl + (size_t)dl;
    f->number = (int64_t)get_be64(h + 4);
    f->timestamp = (int64_t)get_be64(h + 12);
    return 1;
}

/* A frame that looks like a seal: on the seal channel, or of a seal's sizes with its
 * fingerprint (a seal whose channel name was damaged). Never an event of its own. */
static int seal_shaped(const uint8_t *b, const frame *f)
{
    const uint8_t *c = b + f->at + HEADER_BYTES;
    if (f->channel_len == SEAL_CHANNEL_BYTES && memcmp(c, DFQ_CHANNEL_LOG_SEAL, SEAL_CHANNEL_BYTES) == 0)
        return 1;
    return f->channel_len == SEAL_CHANNEL_BYTES && f->data_len == SEAL_DATA_BYTES &&
           get_be64(c + SEAL_CHANNEL_BYTES) == (uint64_t)__dfq_log_seal_t_get_hash();
}

/* A seal whose own CRC (over every byte of the seal before it: header, channel, fingerprint
 * and event CRC) holds; *event_crc gets what it says of the event before it. */
static int is_seal(const uint8_t *b, const frame *f, uint32_t *event_crc)
{
    if (f->channel_len != SEAL_CHANNEL_BYTES || f->data_len != SEAL_DATA_BYTES ||
        memcmp(b + f->at + HEADER_BYTES, DFQ_CHANNEL_LOG_SEAL, SEAL_CHANNEL_BYTES) != 0)
        return 0;
    const uint8_t *d = b + f->at + HEADER_BYTES + SEAL_CHANNEL_BYTES;
    if (get_be64(d) != (uint64_t)__dfq_log_seal_t_get_hash() ||
        get_be32(d + 12) != dfq_crc32(0, b + f->at, SEAL_BYTES - 4))
        return 0;
    *event_crc = get_be32(d + 8);
    return 1;
}

static int magic_at(const uint8_t *b, size_t n, size_t at)
{
    return at <= n && n - at >= 4 && get_be32(b + at) == MAGIC;
}

/* 1 if the bytes from `at` to the end are a prefix of the magic (a torn header). */
static int magic_prefix(const uint8_t *b, size_t n, size_t at)
{
    static const uint8_t m[4] = {0xED, 0xA1, 0xDA, 0x01};
    return n - at < 4 && memcmp(b + at, m, n - at) == 0;
}

/* An event cut short by the end of the file at `at`: (a prefix of) the magic, and a header
 * that is incomplete or whose lengths reach past the end. */
static int cut_short(const uint8_t *b, size_t n, size_t at)
{
    frame f;
    if (magic_prefix(b, n, at))
        return 1;
    if (!magic_at(b, n, at) || frame_at(b, n, at, 0, &f))
        return 0;
    if (n - at < HEADER_BYTES)
        return 1;
    int32_t cl = (int32_t)get_be32(b + at + 20), dl = (int32_t)get_be32(b + at + 24);
    return cl >= 1 && cl <= DFQ_EVENTLOG_MAX_CHANNEL && dl >= 0;
}

enum verdict { NOT_AN_EVENT, DAMAGED_EVENT, INTACT };

/* Judges the event whose header e was read at e->at; *bytes gets the bytes it (and its
 * seal) spans, *sealed whether its seal confirmed it. */
static enum verdict judge(const uint8_t *b, size_t n, const frame *e, size_t *bytes, int *sealed)
{
    uint32_t said;
    frame s;
    *sealed = 0;
    if (seal_shaped(b, e))
        return NOT_AN_EVENT; /* a seal without its event, or a damaged seal */
    uint32_t crc = dfq_crc32(0, b + e->at, e->end - e->at);
    if (frame_at(b, n, e->end, 0, &s) && is_seal(b, &s, &said)) {
        *bytes = s.end - e->at;
        if (said != crc)
            return DAMAGED_EVENT;
        *sealed = 1;
        return INTACT;
    }
    /* no seal after it, or a damaged one (which becomes a damaged region of its own): judged
     * by its framing alone */
    *bytes = e->end - e->at;
    if (n - e->end < 4 || magic_at(b, n, e->end) || frame_at(b, n, e->end, 1, &s))
        return INTACT; /* the next event starts here (perhaps with a damaged sync word) */
    return NOT_AN_EVENT;
}

typedef int (*damage_fn)(void *user, long offset, long length, int torn);

typedef struct walker {
    const uint8_t *b;
    size_t n;
    dfq_eventlog_fn on_event;
    damage_fn on_damage;
    void *user;
    dfq_eventlog_report *rep;
    size_t last;    /* the last plausible header (n: none), once known */
    int last_known;
} walker;

/* Records the damaged region [start, end); torn: it is the last append, cut short (also
 * known when it starts as an event cut short and runs to the end). */
static int close_region(walker *w, size_t start, size_t end, int torn)
{
    dfq_eventlog_report *r = w->rep;
    torn = torn || (end == w->n && cut_short(w->b, w->n, start));
    if (r->listed < DFQ_EVENTLOG_LISTED)
        r->region[r->listed++] = (dfq_eventlog_region){(long)start, (long)(end - start), torn};
    r->damaged++;
    r->damaged_bytes += (long)(end - start);
    if (torn)
        r->torn_bytes = (long)(end - start);
    return w->on_damage ? w->on_damage(w->user, (long)start, (long)(end - start), torn) : 0;
}

static int emit(walker *w, const frame *e, size_t bytes, int sealed)
{
    char channel[DFQ_EVENTLOG_MAX_CHANNEL + 1];
    memcpy(channel, w->b + e->at + HEADER_BYTES, e->channel_len);
    channel[e->channel_len] = '\0';
    dfq_eventlog_report *r = w->rep;
    r->events++;
    r->sealed += sealed;
    r->good_end = (long)(e->at + bytes);
    if (e->number >= r->next_number) /* saturating: the number is untrusted */
        r->next_number = e->number > INT64_MAX - 2 ? INT64_MAX : e->number + 1 + (sealed ? 1 : 0);
    if (!w->on_event)
        return 0;
    dfq_eventlog_event ev = {channel, e->number, e->timestamp, w->b + e->at + HEADER_BYTES + e->channel_len,
                             e->data_len, (long)e->at, bytes, sealed};
    return w->on_event(w->user, &ev);
}

/* The next offset after `from` where a plausible header, or an event cut short by the end
 * of the file, starts (n if none). */
static size_t resync(const uint8_t *b, size_t n, size_t from)
{
    frame f;
    for (size_t at = from + 1; at < n; at++) {
        const uint8_t *p = memchr(b + at, 0xED, n - at);
        if (!p)
            break;
        at = (size_t)(p - b);
        if (frame_at(b, n, at, 0, &f) || cut_short(b, n, at))
            return at;
    }
    return n;
}

/* The offset of the last plausible header in the buffer, or n if there is none (one pass). */
static size_t last_header(const uint8_t *b, size_t n)
{
    frame f;
    size_t last = n;
    for (size_t k = frame_at(b, n, 0, 0, &f) || cut_short(b, n, 0) ? 0 : resync(b, n, 0); k < n; k = resync(b, n, k))
        if (frame_at(b, n, k, 0, &f))
            last = k;
    return last;
}

/* A torn tail starts at `at`: an event cut short there, and no plausible header after it. */
static int torn_tail_at(walker *w, size_t at)
{
    if (!cut_short(w->b, w->n, at))
        return 0;
    if (!w->last_known) {
        w->last = last_header(w->b, w->n);
        w->last_known = 1;
    }
    return w->last == w->n || w->last < at;
}

/* 1 if what follows the event e to the end of the file is its seal cut short: a prefix of
 * the very seal the writer puts after it (in a log whose events so far are unsealed, at least
 * up to the seal's channel name), or nothing at all in a log whose other events are sealed. */
static int seal_cut_short(walker *w, const frame *e, int sealed_log)
{
    size_t left = w->n - e->end;
    if (left == 0)
        return sealed_log;
    /* a short prefix (magic, numbers) could be any next event's: only in a sealed log, or
     * with the seal's channel name in it, is it a seal */
    if (left >= SEAL_BYTES || (!sealed_log && left < HEADER_BYTES + SEAL_CHANNEL_BYTES))
        return 0;
    uint8_t seal[SEAL_BYTES];
    make_seal(seal, e->number + 1, e->timestamp, dfq_crc32(0, w->b + e->at, e->end - e->at));
    return memcmp(w->b + e->end, seal, left) == 0;
}

static int walk(walker *w)
{
    const uint8_t *b = w->b;
    size_t n = w->n, pos = 0, damage = (size_t)-1;
    int rc = 0;
    while (!rc && pos < n) {
        frame e;
        size_t bytes = 0;
        int sealed = 0;
        enum verdict v = frame_at(b, n, pos, 0, &e) ? judge(b, n, &e, &bytes, &sealed) : NOT_AN_EVENT;
        /* in a sealed log, an unsealed event with nothing but a seal cut short after it is the
         * last append, cut short by a crash before it was synced (so never acknowledged) */
        int unsealed_last = v == INTACT && !sealed && seal_cut_short(w, &e, w->rep->sealed > 0);
        if (unsealed_last) {
            if (damage != (size_t)-1)
                rc = close_region(w, damage, pos, 0);
            if (!rc)
                rc = close_region(w, pos, n, 1);
            return rc;
        }
        if (v == INTACT) {
            if (damage != (size_t)-1)
                rc = close_region(w, damage, pos, 0);
            damage = (size_t)-1;
            if (!rc)
                rc = emit(w, &e, bytes, sealed);
            pos += bytes;
            continue;
        }
        if (v == NOT_AN_EVENT && torn_tail_at(w, pos)) {
            if (damage != (size_t)-1)
                rc = close_region(w, damage, pos, 0);
            damage = pos;
            break; /* the rest is the torn tail */
        }
        if (damage == (size_t)-1)
            damage = pos;
        pos = v == DAMAGED_EVENT ? pos + bytes : resync(b, n, pos);
    }
    if (!rc && damage != (size_t)-1)
        rc = close_region(w, damage, n, 0);
    return rc;
}

int dfq_eventlog_scan_buffer(const uint8_t *bytes, size_t n, dfq_eventlog_fn fn, void *user,
                             dfq_eventlog_report *rep)
{
    dfq_eventlog_report local;
    if (!rep)
        rep = &local;
    memset(rep, 0, sizeof *rep);
    rep->size = (long)n;
    walker w = {bytes, n, fn, NULL, user, rep, 0, 0};
    int rc = walk(&w);
    if (rc)
        return rc;
    int one_torn_event = rep->damaged == 1 && rep->region[0].offset == 0 && rep->region[0].torn;
    return n > 0 && rep->events == 0 && !one_torn_event ? DFQ_ERR_NOT_A_LOG : 0;
}

/* The whole file, mapped read-only (n == 0: nothing mapped). */
typedef struct mapped {
    const uint8_t *b;
    size_t n;
} mapped;

static int map_file(const char *path, mapped *m)
{
    m->b = NULL;
    m->n = 0;
    int fd = open(path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return DFQ_ERR_IO;
    struct stat st;
    int e = fstat(fd, &st) != 0 ? errno : S_ISDIR(st.st_mode) ? EISDIR : !S_ISREG(st.st_mode) ? EINVAL : 0;
    if (!e && ((uintmax_t)st.st_size > SIZE_MAX || (uintmax_t)st.st_size > LONG_MAX))
        e = EFBIG; /* a 32-bit process cannot map it whole: never judge (or cut) a part */
    if (e) {
        close(fd);
        errno = e;
        return DFQ_ERR_IO;
    }
    if (st.st_size > 0) {
        void *p = mmap(NULL, (size_t)st.st_size, PROT_READ, MAP_PRIVATE, fd, 0);
        if (p == MAP_FAILED) {
            int why = errno;
            close(fd);
            errno = why;
            return why == ENOMEM ? DFQ_ERR_NOMEM : DFQ_ERR_IO;
        }
        m->b = p;
        m->n = (size_t)st.st_size;
    }
    close(fd);
    return 0;
}

static void unmap_file(mapped *m)
{
    if (m->n)
        munmap((void *)m->b, m->n);
    m->b = NULL;
    m->n = 0;
}

int dfq_eventlog_scan(const char *path, dfq_eventlog_fn fn, void *user, dfq_eventlog_report *rep)
{
    mapped m;
    int rc = map_file(path, &m);
    if (rc) {
        if (rep)
            memset(rep, 0, sizeof *rep);
        return rc;
    }
    rc = dfq_eventlog_scan_buffer(m.b, m.n, fn, user, rep);
    unmap_file(&m);
    return rc;
}

/* ---- recovery --------------------------------------------------------------------------- */

/* Writes all n bytes or fails (errno kept). */
static int write_all(int fd, const void *p, size_t n)
{
    const uint8_t *q = p;
    while (n > 0) {
        ssize_t k = write(fd, q, n);
        if (k < 0 && errno == EINTR)
            continue;
        if (k <= 0)
            return DFQ_ERR_IO;
        q += k;
        n -= (size_t)k;
    }
    return 0;
}

static int close_synced(int fd)
{
    int rc = fsync(fd) == 0 ? 0 : DFQ_ERR_IO;
    int e = errno;
    if (close(fd) != 0 && !rc)
        return DFQ_ERR_IO;
    errno = e;
    return rc;
}

/* fsync of the folder holding path, so that a rename or a new file survives a crash. */
static int sync_dir_of(const char *path)
{
    char dir[4096];
    const char *slash = strrchr(path, '/');
    size_t len = slash ? (size_t)(slash - path) : 1;
    if (len >= sizeof dir)
        return DFQ_ERR_INVALID;
    memcpy(dir, slash ? path : ".", len);
    dir[slash && len == 0 ? 1 : len] = '\0';
    if (slash && len == 0)
        dir[0] = '/';
    int fd = open(dir, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd < 0)
        return DFQ_ERR_IO;
    int rc = fsync(fd) == 0 ? 0 : DFQ_ERR_IO;
    close(fd);
    return rc;
}

typedef struct quarantine {
    const uint8_t *b;
    int fd_bytes;
    FILE *index;
    int rc;
} quarantine;

static int quarantine_region(void *user, long offset, long length, int torn)
{
    quarantine *q = user;
    if (!q->rc)
        q->rc = write_all(q->fd_bytes, q->b + offset, (size_t)length);
    if (!q->rc && fprintf(q->index, "%ld %ld %s\n", offset, length, torn ? "torn-tail" : "damaged") < 0)
        q->rc = DFQ_ERR_IO;
    return q->rc;
}

/* Creates LOG.damaged-N (the first N not taken) and its index LOG.damaged-N.txt. */
static int quarantine_open(const char *path, quarantine *q, char *name, size_t cap)
{
    for (int k = 1; k < 10000; k++) {
        char bytes[4096], index[4096];
        if ((size_t)snprintf(bytes, sizeof bytes, "%s.damaged-%d", path, k) >= sizeof bytes ||
            (size_t)snprintf(index, sizeof index, "%s.txt", bytes) >= sizeof index)
            return DFQ_ERR_INVALID;
        int fd = open(bytes, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
        if (fd < 0 && errno == EEXIST)
            continue;
        if (fd < 0)
            return DFQ_ERR_IO;
        int fdi = open(index, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
        FILE *f = fdi >= 0 ? fdopen(fdi, "w") : NULL;
        if (!f) {
            int e = errno;
            if (fdi >= 0)
                close(fdi);
            close(fd);
            unlink(bytes);
            errno = e;
            return DFQ_ERR_IO;
        }
        if (fprintf(f, "# damaged regions of %s: offset length kind; their bytes, in this order, are in %s\n",
                    path, bytes) < 0) {
            int e = errno;
            fclose(f);
            close(fd);
            unlink(bytes);
            unlink(index);
            errno = e;
            return DFQ_ERR_IO;
        }
        q->fd_bytes = fd;
        q->index = f;
        if (name && cap)
            snprintf(name, cap, "%s", bytes);
        return 0;
    }
    errno = EEXIST;
    return DFQ_ERR_IO;
}

static int quarantine_close(quarantine *q)
{
    int rc = q->rc;
    if (fflush(q->index) != 0 || fsync(fileno(q->index)) != 0)
        rc = rc ? rc : DFQ_ERR_IO;
    if (fclose(q->index) != 0)
        rc = rc ? rc : DFQ_ERR_IO;
    int r2 = close_synced(q->fd_bytes);
    return rc ? rc : r2;
}

typedef struct copier {
    const uint8_t *b;
    int fd;
} copier;

static int copy_event(void *user, const dfq_eventlog_event *ev)
{
    copier *c = user;
    return write_all(c->fd, c->b + ev->offset, ev->bytes);
}

/* Writes the intact events of m to path.recovering and renames it over path. */
static int rewrite_intact(const char *path, const mapped *m)
{
    char tmp[4096];
    if ((size_t)snprintf(tmp, sizeof tmp, "%s.recovering", path) >= sizeof tmp)
        return DFQ_ERR_INVALID;
    int fd = open(tmp, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0)
        return DFQ_ERR_IO;
    copier c = {m->b, fd};
    dfq_eventlog_report r;
    int rc = dfq_eventlog_scan_buffer(m->b, m->n, copy_event, &c, &r);
    int rc2 = close_synced(fd);
    rc = rc ? rc : rc2;
    if (!rc && rename(tmp, path) != 0)
        rc = DFQ_ERR_IO;
    if (rc) {
        int e = errno;
        unlink(tmp);
        errno = e;
    }
    return rc;
}

/* Cuts the file at path to `size` bytes and syncs it. */
static int truncate_synced(const char *path, long size)
{
    int fd = open(path, O_WRONLY | O_CLOEXEC);
    if (fd < 0)
        return DFQ_ERR_IO;
    if (ftruncate(fd, (off_t)size) != 0) {
        int e = errno;
        close(fd);
        errno = e;
        return DFQ_ERR_IO;
    }
    return close_synced(fd);
}

/* dfq_eventlog_recover, handing every intact event of the scan to fn (may be NULL). */
static int recover_scan(const char *path, dfq_eventlog_fn fn, void *user, dfq_eventlog_report *rep, char *qname,
                        size_t cap)
{
    dfq_eventlog_report local;
    if (!rep)
        rep = &local;
    memset(rep, 0, sizeof *rep);
    if (qname && cap)
        qname[0] = '\0';
    mapped m;
    int rc = map_file(path, &m);
    if (rc == DFQ_ERR_IO && errno == ENOENT)
        return 0;
    if (rc)
        return rc;
    rc = dfq_eventlog_scan_buffer(m.b, m.n, fn, user, rep);
    if (!rc && rep->damaged > 0) {
        quarantine q = {m.b, -1, NULL, 0};
        rc = quarantine_open(path, &q, qname, cap);
        if (!rc) {
            walker w = {m.b, m.n, NULL, quarantine_region, &q, &(dfq_eventlog_report){0}, 0, 0};
            rc = walk(&w);
            int rc2 = quarantine_close(&q);
            rc = rc ? rc : rc2;
        }
        if (!rc)
            rc = sync_dir_of(path);
        int tail_only = rep->damaged == 1 && rep->torn_bytes > 0;
        if (!rc && tail_only)
            rc = truncate_synced(path, rep->good_end);
        if (!rc && !tail_only)
            rc = rewrite_intact(path, &m);
        if (!rc)
            rc = sync_dir_of(path);
    }
    unmap_file(&m);
    return rc;
}

int dfq_eventlog_recover(const char *path, dfq_eventlog_report *rep, char *qname, size_t cap)
{
    return recover_scan(path, NULL, NULL, rep, qname, cap);
}

void dfq_eventlog_describe(FILE *f, const char *program, const char *path, const dfq_eventlog_report *r,
                           const char *kept_in)
{
    if (r->damaged == 0)
        return;
    int kept = kept_in && *kept_in;
    fprintf(f, "%s: %s: %ld damaged region%s (%ld bytes) among %ld intact events%s%s\n", program, path, r->damaged,
            r->damaged == 1 ? "" : "s", r->damaged_bytes, r->events, kept ? "; the damaged bytes are kept in " : "",
            kept ? kept_in : "");
    for (size_t i = 0; i < r->listed; i++)
        fprintf(f, "%s:   offset %ld, %ld bytes: %s\n", program, r->region[i].offset, r->region[i].length,
                r->region[i].torn ? "torn last event (an interrupted write)" : "damaged, skipped");
    if ((size_t)r->damaged > r->listed)
        fprintf(f, "%s:   ... and %ld more damaged regions\n", program, r->damaged - (long)r->listed);
}

/* ---- the sealed writer ------------------------------------------------------------------ */

struct dfq_eventlog {
    FILE *f;
    int64_t next_number;
};

int dfq_eventlog_open(const char *path, dfq_eventlog **out, dfq_eventlog_report *rep, char *qname, size_t cap)
{
    return dfq_eventlog_open_scan(path, NULL, NULL, out, rep, qname, cap);
}

int dfq_eventlog_open_scan(const char *path, dfq_eventlog_fn fn, void *user, dfq_eventlog **out,
                           dfq_eventlog_report *rep, char *qname, size_t cap)
{
    *out = NULL;
    dfq_eventlog_report local;
    if (!rep)
        rep = &local;
    int rc = recover_scan(path, fn, user, rep, qname, cap);
    if (rc)
        return rc;
    dfq_eventlog *log = calloc(1, sizeof *log);
    if (!log)
        return DFQ_ERR_NOMEM;
    if (!(log->f = fopen(path, "ab"))) {
        int e = errno;
        free(log);
        errno = e;
        return DFQ_ERR_IO;
    }
    log->next_number = rep->next_number;
    *out = log;
    return 0;
}

int dfq_eventlog_append(dfq_eventlog *log, const char *channel, int64_t timestamp, const void *data,
                        size_t size)
{
    if (!log || !channel || (!data && size) || size > MAX_DATA)
        return DFQ_ERR_INVALID;
    size_t cl = strlen(channel);
    if (cl < 1 || cl > DFQ_EVENTLOG_MAX_CHANNEL)
        return DFQ_ERR_INVALID;
    for (size_t i = 0; i < cl; i++)
        if (!channel_char_ok((uint8_t)channel[i]))
            return DFQ_ERR_INVALID;
    uint8_t h[HEADER_BYTES];
    fill_header(h, log->next_number, timestamp, cl, size);
    uint32_t crc = dfq_crc32(dfq_crc32(dfq_crc32(0, h, sizeof h), channel, cl), data, size);
    uint8_t seal[SEAL_BYTES];
    make_seal(seal, log->next_number + 1, timestamp, crc);
    if (fwrite(h, 1, sizeof h, log->f) != sizeof h || fwrite(channel, 1, cl, log->f) != cl ||
        (size && fwrite(data, 1, size, log->f) != size) || fwrite(seal, 1, sizeof seal, log->f) != sizeof seal)
        return DFQ_ERR_IO;
    log->next_number += 2;
    return 0;
}

int dfq_eventlog_sync(dfq_eventlog *log)
{
    if (!log)
        return DFQ_ERR_INVALID;
    if (fflush(log->f) != 0 || fdatasync(fileno(log->f)) != 0)
        return DFQ_ERR_IO;
    return 0;
}

int dfq_eventlog_close(dfq_eventlog *log)
{
    if (!log)
        return 0;
    int rc = dfq_eventlog_sync(log);
    int e = errno;
    if (fclose(log->f) != 0 && !rc)
        rc = DFQ_ERR_IO;
    else
        errno = e;
    free(log);
    return rc;
}
