/* fuzz_obslog.c: libFuzzer target for the observation-log reader and the observation
 * decoder (daemons/common/dfq_obslog.h): the input is read as an LCM event log through a
 * temporary file (dfq_obslog_read), and decoded as one observation_t message
 * (dfq_obslog_decode), as it is and with the type's fingerprint written over its first
 * 8 bytes (so mutations reach the fields behind the fingerprint).
 *
 * Checks: 0 or a DFQ_ERR_* code; a log that reads has count >= 1 images of one positive
 * size, every pixel and state readable; a decoded observation holds num_pixels (>= 0, no more than
 * the bytes at hand) pixels; LeakSanitizer (libFuzzer's -detect_leaks) catches anything a
 * failed decode leaves behind.
 */

#include "dfq_channels.h"
#include "dfq_error.h"
#include "dfq_obslog.h"
#include "fuzz_common.h"

static void check_decode(const uint8_t *b, size_t len)
{
    dfq_observation_t m;
    int rc = dfq_obslog_decode(b, len, &m);
    FUZZ_CHECK(rc == 0 || rc == DFQ_ERR_MALFORMED);
    if (rc)
        return;
    FUZZ_CHECK(m.num_pixels >= 0 && (size_t)m.num_pixels <= len);
    FUZZ_CHECK(m.num_pixels == 0 || m.pixels != NULL);
    fuzz_touch(m.pixels, (size_t)m.num_pixels); /* ASan: the buffer is that long */
    dfq_observation_t_decode_cleanup(&m);
}

static void check_log(const uint8_t *b, size_t len)
{
    const char *path = fuzz_write_input("obslog", "lcmlog", b, len);
    if (!path)
        return;
    dfq_obslog log;
    int rc = dfq_obslog_read(path, NULL, &log);
    FUZZ_CHECK(rc == 0 || rc == DFQ_ERR_EMPTY || rc == DFQ_ERR_NOMEM || rc == DFQ_ERR_IO || rc == DFQ_ERR_NOT_A_LOG);
    if (rc == 0) {
        FUZZ_CHECK(log.count >= 1 && log.width >= 1 && log.height >= 1);
        FUZZ_CHECK(log.width <= DFQ_OBSERVATION_T_MAX_SIDE && log.height <= DFQ_OBSERVATION_T_MAX_SIDE);
        size_t px = (size_t)log.width * (size_t)log.height;
        fuzz_touch(log.pixels, log.count * px);
        size_t nan = 0; /* any double is allowed: read them all (ASan) */
        for (size_t i = 0; i < 2 * log.count; i++)
            nan += log.states[i] != log.states[i];
        FUZZ_CHECK(nan <= 2 * log.count);
    } else {
        FUZZ_CHECK(log.count == 0 && log.pixels == NULL && log.states == NULL);
    }
    dfq_obslog_free(&log);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    check_log(data, size);
    check_decode(data, size);
    if (size >= 8) {
        uint8_t *copy = fuzz_copy(data, size);
        if (copy) {
            uint64_t hash = (uint64_t)__dfq_observation_t_get_hash();
            for (int i = 0; i < 8; i++)
                copy[i] = (uint8_t)(hash >> (56 - 8 * i));
            check_decode(copy, size);
        }
        free(copy);
    }
    return 0;
}
