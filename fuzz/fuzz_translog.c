/* fuzz_translog.c: libFuzzer target for the event logs that hold what a user recorded
 * (daemons/protocol/dfq_eventlog.h: the trainer's transitions.lcmlog, the agent's spool):
 * the input is a log file after a crash or damage. It is scanned the way the trainer reads
 * it at start-up (every transition through dfq_proto_parse_transition and
 * dfq_proto_transition_check, every update through the generated decoder), recovered and
 * reopened for appending, one transition appended, synced and closed, and scanned again.
 *
 * Checks: every byte of the input is in exactly one intact event or one damaged region;
 * a file that is not a log is refused and left as it was; recovery keeps exactly the intact
 * events, byte for byte, and quarantines exactly the damaged bytes; the recovered log
 * reads back clean with every event it held plus the appended one.
 */
#include <stdio.h>
#include <sys/stat.h>
#include <unistd.h>

#include "dfq_channels.h"
#include "dfq_crc32.h"
#include "dfq_error.h"
#include "dfq_eventlog.h"
#include "dfq_proto.h"
#include "fuzz_common.h"
#include "lcmtypes/dfq_transition_t.h"
#include "lcmtypes/dfq_update_t.h"

typedef struct scan_state {
    long events, transitions, updates;
    size_t bytes;  /* of the intact events, seals included */
    uint32_t crc;  /* over the intact events' channels and data, in order */
    int64_t last_seq;
} scan_state;

static int on_event(void *user, const dfq_eventlog_event *ev)
{
    scan_state *s = user;
    s->events++;
    s->bytes += ev->bytes;
    s->crc = dfq_crc32(dfq_crc32(s->crc, ev->channel, strlen(ev->channel)), ev->data, ev->size);
    fuzz_touch(ev->data, ev->size);
    if (strcmp(ev->channel, DFQ_CHANNEL_TRANSITION) == 0) {
        dfq_proto_transition t;
        if (dfq_proto_parse_transition(ev->data, ev->size, &t) == 0 && !dfq_proto_transition_check(&t, 4)) {
            s->transitions++;
            s->last_seq = t.seq;
        }
    } else if (strcmp(ev->channel, DFQ_CHANNEL_UPDATE) == 0) {
        dfq_update_t u;
        if (ev->size <= INT32_MAX && dfq_update_t_decode(ev->data, 0, (int)ev->size, &u) >= 0)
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

static void remove_quarantine(const char *q)
{
    if (!*q)
        return;
    char index[4300];
    snprintf(index, sizeof index, "%s.txt", q);
    unlink(q);
    unlink(index);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_write_input("translog", "lcmlog", data, size);
    if (!path)
        return 0;

    scan_state before = {0};
    dfq_eventlog_report r;
    int rc = dfq_eventlog_scan_buffer(data, size, on_event, &before, &r);
    FUZZ_CHECK(rc == 0 || rc == DFQ_ERR_NOT_A_LOG);
    FUZZ_CHECK(r.events == before.events && r.size == (long)size);
    FUZZ_CHECK(before.bytes + (size_t)r.damaged_bytes == size); /* every byte judged once */
    FUZZ_CHECK(r.good_end >= 0 && r.good_end <= (long)size && r.torn_bytes <= r.damaged_bytes);

    dfq_eventlog *log = NULL;
    char q[4200];
    dfq_eventlog_report rec;
    rc = dfq_eventlog_open(path, &log, &rec, q, sizeof q);
    FUZZ_CHECK(rc == 0 || rc == DFQ_ERR_NOT_A_LOG || rc == DFQ_ERR_NOMEM);
    if (rc) {
        FUZZ_CHECK(log == NULL);
        FUZZ_CHECK(rc != DFQ_ERR_NOT_A_LOG || file_size(path) == (long)size); /* refused, untouched */
        return 0;
    }
    FUZZ_CHECK(rec.damaged == r.damaged && rec.events == r.events);
    FUZZ_CHECK(file_size(path) == (long)before.bytes);
    FUZZ_CHECK(file_size(q) == (r.damaged ? r.damaged_bytes : -1));
    remove_quarantine(q);
    /* the recovered log holds the intact events of the input, in order, byte for byte */
    scan_state kept = {0};
    FUZZ_CHECK(dfq_eventlog_scan(path, on_event, &kept, &r) == 0 || before.events == 0);
    FUZZ_CHECK(kept.events == before.events && kept.crc == before.crc && r.damaged == 0);
    uint8_t msg[256];
    int n = encode_transition(msg, sizeof msg);
    FUZZ_CHECK(n > 0);
    FUZZ_CHECK(dfq_eventlog_append(log, DFQ_CHANNEL_TRANSITION, 7, msg, (size_t)n) == 0);
    FUZZ_CHECK(dfq_eventlog_close(log) == 0);

    scan_state after = {0};
    FUZZ_CHECK(dfq_eventlog_scan(path, on_event, &after, &r) == 0);
    FUZZ_CHECK(r.damaged == 0 && after.events == before.events + 1);
    FUZZ_CHECK(after.transitions == before.transitions + 1 && after.last_seq == 1000);
    FUZZ_CHECK(r.good_end == file_size(path));
    return 0;
}
