/* fuzz_common.h: helpers shared by the libFuzzer targets in fuzz/.
 *
 * Every target defines LLVMFuzzerTestOneInput(data, size). Built with -DDFQ_FUZZ=ON and
 * clang, each links libFuzzer; in every other build fuzz_replay.c supplies main() and runs
 * the committed corpus through the same function, so seeds and crash regressions are ctest
 * tests in every build (sanitizer builds included).
 *
 * The model file and the serialised Q-function carry CRC-32s, which random mutations almost
 * never get right; a target therefore tries each input twice: as it is (so the checks in
 * front of the CRC are fuzzed too) and "resealed": the length fields and CRCs rewritten so
 * that the parser gets past them and the fuzzer explores the fields behind them.
 *
 * FUZZ_CHECK(cond) aborts, which libFuzzer reports as a crash: a target asserts the
 * library's promises (a failed load returns a DFQ_ERR_* code and leaves nothing allocated).
 */
#ifndef DFQ_FUZZ_COMMON_H
#define DFQ_FUZZ_COMMON_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "dfq_crc32.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define FUZZ_CHECK(cond)                                                                     \
    do {                                                                                     \
        if (!(cond)) {                                                                       \
            fprintf(stderr, "%s:%d: fuzz check failed: %s\n", __FILE__, __LINE__, #cond);    \
            abort();                                                                         \
        }                                                                                    \
    } while (0)

static inline void fuzz_put_u32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static inline void fuzz_put_u64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++)
        p[i] = (uint8_t)(v >> (8 * i));
}

static inline uint32_t fuzz_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

static inline uint64_t fuzz_get_u64(const uint8_t *p)
{
    return (uint64_t)fuzz_get_u32(p) | (uint64_t)fuzz_get_u32(p + 4) << 32;
}

/* A serialised Q-function (dfq_approx.h) of len bytes: total size := len, CRC rewritten.
 * Returns 1 if it changed anything. */
static inline int fuzz_reseal_approx(uint8_t *b, size_t len)
{
    if (len < 36)
        return 0;
    uint8_t before[12];
    memcpy(before, b + 8, 8);
    memcpy(before + 8, b + len - 4, 4);
    fuzz_put_u64(b + 8, (uint64_t)len);
    fuzz_put_u32(b + len - 4, dfq_crc32(0, b, len - 4));
    return memcmp(before, b + 8, 8) != 0 || memcmp(before + 8, b + len - 4, 4) != 0;
}

/* A model file (dfq_model.h) of len bytes: every Q-function section that starts with the
 * DFQA magic resealed as above, the total length := len, the file CRC rewritten. Section
 * sizes are left alone (they are structure, for the fuzzer to mutate). */
static inline int fuzz_reseal_model(uint8_t *b, size_t len)
{
    if (len < 28)
        return 0;
    int changed = 0;
    size_t body = len - 4, at = 24;
    uint32_t count = fuzz_get_u32(b + 12);
    for (uint32_t i = 0; i < count && i < 16 && body - at >= 16; i++) {
        uint64_t sz = fuzz_get_u64(b + at + 8);
        if (sz > body - at - 16)
            break;
        if (fuzz_get_u32(b + at) == 2 && sz >= 4 && memcmp(b + at + 16, "DFQA", 4) == 0)
            changed |= fuzz_reseal_approx(b + at + 16, (size_t)sz);
        at += 16 + (size_t)sz;
    }
    uint8_t before[12];
    memcpy(before, b + 16, 8);
    memcpy(before + 8, b + body, 4);
    fuzz_put_u64(b + 16, (uint64_t)len);
    fuzz_put_u32(b + body, dfq_crc32(0, b, body));
    return changed || memcmp(before, b + 16, 8) != 0 || memcmp(before + 8, b + body, 4) != 0;
}

/* Reads n bytes at p (ASan reports it if they are not all there). */
static volatile unsigned fuzz_sink;
static inline void fuzz_touch(const uint8_t *p, size_t n)
{
    unsigned sum = 0;
    for (size_t i = 0; i < n; i++)
        sum += p[i];
    fuzz_sink = fuzz_sink + sum;
}

/* A private copy of the input (NULL if out of memory), so a target can modify it. */
static inline uint8_t *fuzz_copy(const uint8_t *data, size_t size)
{
    uint8_t *c = malloc(size ? size : 1);
    if (c && size)
        memcpy(c, data, size);
    return c;
}

/* Runs check on the input as it is, then on a resealed copy (reseal: fuzz_reseal_approx or
 * fuzz_reseal_model) if resealing changed anything. */
static inline void fuzz_check_as_is_and_resealed(const uint8_t *data, size_t size,
                                                 void (*check)(const uint8_t *, size_t),
                                                 int (*reseal)(uint8_t *, size_t))
{
    check(data, size);
    uint8_t *copy = fuzz_copy(data, size);
    if (copy && reseal(copy, size))
        check(copy, size);
    free(copy);
}

/* Writes the input to the file /tmp/dfq-fuzz-NAME-PID.EXT (one file per target and process,
 * rewritten for every input), for the loaders that read files. Its path, or NULL if it could
 * not be written. */
static inline const char *fuzz_write_input(const char *name, const char *ext, const uint8_t *data, size_t size)
{
    static char path[96];
    snprintf(path, sizeof path, "/tmp/dfq-fuzz-%s-%ld.%s", name, (long)getpid(), ext);
    FILE *f = fopen(path, "wb");
    if (!f)
        return NULL;
    size_t written = size ? fwrite(data, 1, size, f) : 0;
    if (fclose(f) != 0 || written != size)
        return NULL;
    return path;
}

#endif
