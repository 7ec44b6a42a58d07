/* dfq_obslog.c: reading and writing LCM event logs of dfq_observation_t (dfq_obslog.h). */
#include "dfq_obslog.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/eventlog.h>

#include "dfq_alloc.h"
#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"

struct dfq_obslog_writer {
    lcm_eventlog_t *log;
    int failed; /* 0 or the DFQ_ERR_* code of the first failed write */
};

/* Byte offset of num_pixels in an encoded observation_t: fingerprint 8, utime 8, episode 8,
 * step 4, last_action 1, reward 8, terminal 1, timeout 1, width 4, height 4. test_obslog
 * checks it against the generated encoder. */
#define NUM_PIXELS_OFFSET 47

int dfq_obslog_decode(const void *data, size_t size, dfq_observation_t *msg)
{
    memset(msg, 0, sizeof *msg);
    if (size < NUM_PIXELS_OFFSET + 4 || size > (size_t)INT32_MAX)
        return DFQ_ERR_MALFORMED;
    const uint8_t *b = data;
    int32_t n = (int32_t)((uint32_t)b[NUM_PIXELS_OFFSET] << 24 | (uint32_t)b[NUM_PIXELS_OFFSET + 1] << 16 |
                          (uint32_t)b[NUM_PIXELS_OFFSET + 2] << 8 | (uint32_t)b[NUM_PIXELS_OFFSET + 3]);
    /* n == 0 too: no image has no pixels, and the generated decoder would memcpy(NULL, .., 0) */
    if (n < 1 || n > DFQ_OBSERVATION_T_MAX_PIXELS || (size_t)n > size - (NUM_PIXELS_OFFSET + 4))
        return DFQ_ERR_MALFORMED;
    if (dfq_observation_t_decode(data, 0, (int)size, msg) < 0) {
        free(msg->pixels); /* the generated decoder leaks it when a later field is cut off */
        memset(msg, 0, sizeof *msg);
        return DFQ_ERR_MALFORMED;
    }
    return 0;
}

/* Room for one more observation in out's pixels and states (*cap of each, dfq_grow_arrays). */
static int grow(dfq_obslog *out, size_t *cap, size_t image_bytes)
{
    const dfq_grow_array arrays[] = {{(void **)&out->pixels, image_bytes},
                                     {(void **)&out->states, 2 * sizeof *out->states}};
    return dfq_grow_arrays(arrays, 2, cap, out->count + 1, 256);
}

typedef struct reader {
    dfq_obslog *out;
    const char *channel;
    size_t cap, image_bytes;
} reader;

/* Scanner callback: keeps every decodable observation on the channel of the first one's size. */
static int read_event(void *user, const dfq_eventlog_event *ev)
{
    reader *r = user;
    dfq_obslog *out = r->out;
    if (strcmp(ev->channel, r->channel) != 0)
        return 0;
    dfq_observation_t msg;
    if (dfq_obslog_decode(ev->data, ev->size, &msg) != 0) {
        out->malformed++;
        return 0;
    }
    int ok = msg.width > 0 && msg.height > 0 && msg.width <= DFQ_OBSERVATION_T_MAX_SIDE &&
             msg.height <= DFQ_OBSERVATION_T_MAX_SIDE && (int64_t)msg.width * msg.height == msg.num_pixels;
    if (ok && out->count == 0) {
        out->width = msg.width;
        out->height = msg.height;
        r->image_bytes = (size_t)msg.num_pixels;
    }
    ok = ok && msg.width == out->width && msg.height == out->height;
    int rc = 0;
    if (!ok) {
        out->malformed++;
    } else {
        rc = grow(out, &r->cap, r->image_bytes);
        if (rc == 0) {
            memcpy(out->pixels + out->count * r->image_bytes, msg.pixels, r->image_bytes);
            out->states[2 * out->count] = msg.has_true_state ? msg.true_x : NAN;
            out->states[2 * out->count + 1] = msg.has_true_state ? msg.true_y : NAN;
            out->count++;
        }
    }
    dfq_observation_t_decode_cleanup(&msg);
    return rc;
}

int dfq_obslog_read(const char *path, const char *channel, dfq_obslog *out)
{
    memset(out, 0, sizeof *out);
    reader r = {out, channel ? channel : DFQ_CHANNEL_OBSERVATION, 0, 0};
    dfq_eventlog_report rep;
    int rc = dfq_eventlog_scan(path, read_event, &r, &rep);
    if (rc == DFQ_ERR_IO)
        rc = dfq_error_from_errno(errno); /* the scanner leaves the reason in errno */
    out->damaged_regions = (size_t)rep.damaged;
    out->damaged_bytes = (size_t)rep.damaged_bytes;
    if (rc == 0 && out->count == 0)
        rc = DFQ_ERR_EMPTY;
    if (rc) {
        dfq_obslog kept = *out;
        dfq_obslog_free(out);
        out->malformed = kept.malformed;
        out->damaged_regions = kept.damaged_regions;
        out->damaged_bytes = kept.damaged_bytes;
    }
    return rc;
}

int dfq_obslog_read_whole(const char *program, const char *path, const char *channel, dfq_obslog *out)
{
    int rc = dfq_obslog_read(path, channel, out);
    if (rc) {
        fprintf(stderr, "%s: cannot read observations from %s: %s\n", program, path, dfq_strerror(rc));
        return 1;
    }
    if (out->damaged_bytes) {
        fprintf(stderr, "%s: %s is damaged: %zu bytes in %zu region%s are no whole LCM event "
                        "(a truncated or corrupt log; %zu whole observations besides them)\n",
                program, path, out->damaged_bytes, out->damaged_regions, out->damaged_regions == 1 ? "" : "s",
                out->count);
        dfq_obslog_free(out);
        return 1;
    }
    return 0;
}

void dfq_obslog_free(dfq_obslog *log)
{
    if (!log)
        return;
    dfq_free(log->pixels);
    dfq_free(log->states);
    memset(log, 0, sizeof *log);
}

int dfq_obslog_writer_open(const char *path, dfq_obslog_writer **out)
{
    *out = NULL;
    dfq_obslog_writer *w = calloc(1, sizeof *w);
    if (!w)
        return DFQ_ERR_NOMEM;
    w->log = lcm_eventlog_create(path, "w");
    if (!w->log) {
        int rc = dfq_error_from_errno(errno);
        free(w);
        return rc;
    }
    *out = w;
    return 0;
}

int dfq_obslog_writer_write_raw(dfq_obslog_writer *w, const char *channel, int64_t timestamp,
                                const void *data, int32_t size)
{
    lcm_eventlog_event_t ev;
    memset(&ev, 0, sizeof ev);
    ev.timestamp = timestamp;
    ev.channel = (char *)channel;
    ev.channellen = (int32_t)strlen(channel);
    ev.data = (void *)data;
    ev.datalen = size;
    if (lcm_eventlog_write_event(w->log, &ev) != 0) {
        if (!w->failed)
            w->failed = dfq_error_from_errno(errno);
        return w->failed;
    }
    return 0;
}

int dfq_obslog_writer_write(dfq_obslog_writer *w, const char *channel,
                            const dfq_observation_t *msg)
{
    if (!channel)
        channel = DFQ_CHANNEL_OBSERVATION;
    int size = dfq_observation_t_encoded_size(msg);
    if (size <= 0)
        return DFQ_ERR_MALFORMED;
    void *buf = malloc((size_t)size);
    if (!buf)
        return DFQ_ERR_NOMEM;
    int rc = 0;
    if (dfq_observation_t_encode(buf, 0, size, msg) != size)
        rc = DFQ_ERR_MALFORMED;
    else
        rc = dfq_obslog_writer_write_raw(w, channel, msg->utime, buf, size);
    free(buf);
    return rc;
}

int dfq_obslog_writer_close(dfq_obslog_writer *w)
{
    if (!w)
        return 0;
    int rc = w->failed;
    if ((fflush(w->log->f) != 0 || ferror(w->log->f)) && !rc)
        rc = dfq_error_from_errno(errno);
    lcm_eventlog_destroy(w->log);
    free(w);
    return rc;
}
