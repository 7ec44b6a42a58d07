/* fuzz_translog.c: libFuzzer target for the trainer's transition log (daemons/protocol/
 * dfq_proto.h): the input is a log file after a crash. It is scanned the way the trainer
 * replays it at start-up (every transition through dfq_proto_parse_transition and
 * dfq_proto_transition_check, every update through the generated decoder), reopened for
 * appending (dfq_translog_open cuts an incomplete last event), one transition appended,
 * synced and closed, and scanned again.
 *
 * Checks: the scan's good end lies within the file; open cuts exactly the bytes after it;
 * the log then reads back every event it held plus the appended one, and ends exactly at
 * the file's end: recovery never leaves a log that hides, or half-holds, an event.
 */
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_proto.h"
#include "fuzz_common.h"
#include "lcmtypes/dfq_transition_t.h"
#include "lcmtypes/dfq_update_t.h"

typedef struct scan_state {
    long events, transitions, updates;
    int64_t last_seq;
} scan_state;

static int on_event(void *user, const char *channel, int64_t timestamp, const uint8_t *data, size_t size)
{
    scan_state *s = user;
    s->events++;
    (void)timestamp;
    fuzz_touch(data, size);
    if (strcmp(channel, DFQ_CHANNEL_TRANSITION) == 0) {
        dfq_proto_transition t;
        if (dfq_proto_parse_transition(data, size, &t) == 0 && !dfq_proto_transition_check(&t, 4)) {
            s->transitions++;
            s->last_seq = t.seq;
        }
    } else if (strcmp(channel, DFQ_CHANNEL_UPDATE) == 0) {
        dfq_update_t u;
        if (size <= INT32_MAX && dfq_update_t_decode(data, 0, (int)size, &u) >= 0)
            s->updates++;
    }
    return 0;
}

static long file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (long)st.st_size : -1;
}

/* A valid 2 x 2 transition, encoded. */
static int encode_transition(uint8_t *buf, int cap)
{
    static uint8_t px[4] = {1, 2, 3, 4};
    dfq_transition_t t;
    memset(&t, 0, sizeof t);
    t.seq = 1000;
    t.observation.width = t.observation.height = 2;
    t.observation.num_pixels = 4;
    t.observation.pixels = px;
    t.next_observation = t.observation;
    t.next_observation.step = 1;
    t.action = 2;
    t.reward = -1.0;
    return dfq_transition_t_encode(buf, 0, cap, &t);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    static char path[64];
    if (!path[0])
        snprintf(path, sizeof path, "/tmp/dfq-fuzz-translog-%ld.lcmlog", (long)getpid());
    FILE *f = fopen(path, "wb");
    if (!f)
        return 0;
    size_t w = size ? fwrite(data, 1, size, f) : 0;
    if (fclose(f) != 0 || w != size)
        return 0;

    scan_state before = {0, 0, 0, 0};
    long good = -1;
    int rc = dfq_translog_scan(path, on_event, &before, &good);
    FUZZ_CHECK(rc == 0);
    FUZZ_CHECK(good >= 0 && good <= (long)size);

    dfq_translog *log = NULL;
    long torn = -1;
    rc = dfq_translog_open(path, &log, &torn);
    FUZZ_CHECK(rc == 0 || rc == DFQ_ERR_IO || rc == DFQ_ERR_NOMEM);
    if (rc) {
        FUZZ_CHECK(log == NULL);
        return 0;
    }
    FUZZ_CHECK(torn == (long)size - good);
    FUZZ_CHECK(file_size(path) == good);
    uint8_t msg[256];
    int n = encode_transition(msg, sizeof msg);
    FUZZ_CHECK(n > 0);
    FUZZ_CHECK(dfq_translog_append(log, DFQ_CHANNEL_TRANSITION, 7, msg, (size_t)n) == 0);
    FUZZ_CHECK(dfq_translog_close(log) == 0);

    scan_state after = {0, 0, 0, 0};
    long good2 = -1;
    FUZZ_CHECK(dfq_translog_scan(path, on_event, &after, &good2) == 0);
    FUZZ_CHECK(after.events == before.events + 1);
    FUZZ_CHECK(after.transitions == before.transitions + 1 && after.last_seq == 1000);
    FUZZ_CHECK(good2 == file_size(path));
    unlink(path);
    return 0;
}
